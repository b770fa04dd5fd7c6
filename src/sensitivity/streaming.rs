//! Trajectory sensitivity along a stream of samples (t, q_a, q̇_a, q̈_a), as the CLI reads them
//! from a CSV and the node from `/joint_states`: σ(t) = 0 at a stream's first sample; between
//! two samples the nominal motion is the quintic Hermite interpolant of their (q, q̇, q̈), which
//! matches both exactly. Whatever the [`Integration`], the times it evaluates the coefficients
//! at lie on that interpolant: the fixed-step scheme's two a step (its Gauss nodes) and the
//! adaptive scheme's six see the same nominal motion.

use nalgebra::DMatrix;

use super::torque::UnusableParameter;
use super::trajectory::{Integration, TrajectorySensitivity};
use crate::closed_chain::IntegrationError;
use crate::closure::Assembly;
use crate::interpolation::hermite5;
use crate::model::{Model, ParamId};

pub struct StreamingTrajectory {
    ts: TrajectorySensitivity,
    /// The previous sample's time, unless the stream (re)starts at the next one.
    prev: Option<f64>,
    /// (q, q̇, q̈) of every actuated joint at the previous sample and at this one.
    there: Vec<[f64; 3]>,
    here: Vec<[f64; 3]>,
}

impl StreamingTrajectory {
    pub(crate) fn new(
        model: &Model,
        assembly: &Assembly,
        params: &[ParamId],
        integration: Integration,
    ) -> Result<Self, UnusableParameter> {
        let ts = TrajectorySensitivity::new(model, assembly, params, integration)?;
        let na = model.n_actuated();
        Ok(StreamingTrajectory {
            ts,
            prev: None,
            there: vec![[0.0; 3]; na],
            here: vec![[0.0; 3]; na],
        })
    }

    /// Advances σ to the sample at `t`. After an error the stream starts again, from σ = 0, at
    /// the next sample.
    pub fn push(
        &mut self,
        t: f64,
        (q, qd, qdd): (&[f64], &[f64], &[f64]),
    ) -> Result<(), IntegrationError> {
        for k in 0..q.len() {
            self.here[k] = [q[k], qd[k], qdd[k]];
        }
        let result = match self.prev.take() {
            None => {
                // σ(t0) = 0, if the configuration is regular enough to integrate from.
                self.ts.reset();
                self.ts
                    .check_state((q, qd, qdd))
                    .map_err(|error| IntegrationError::At { t, error })
            }
            Some(t0) if t <= t0 => Err(IntegrationError::TimeNotIncreasing { t, previous: t0 }),
            Some(t0) => {
                let (here, there) = (&self.here, &self.there);
                let mut nominal = |s: f64, qs: &mut [f64], vs: &mut [f64], as_: &mut [f64]| {
                    for k in 0..here.len() {
                        [qs[k], vs[k], as_[k]] = hermite5(t0, t, there[k], here[k], s);
                    }
                };
                self.ts.advance(&mut nominal, t0, t)
            }
        };
        if result.is_ok() {
            self.prev = Some(t);
            self.there.copy_from_slice(&self.here);
        }
        result
    }

    /// The next sample starts a new stream (σ = 0 there).
    pub fn restart(&mut self) {
        self.prev = None;
    }

    /// σ = ∂q_a/∂p at the last sample (n_a × parameters).
    pub fn sigma(&self) -> &DMatrix<f64> {
        self.ts.sigma()
    }

    /// σ̇ at the last sample.
    pub fn dsigma(&self) -> &DMatrix<f64> {
        self.ts.dsigma()
    }
}
