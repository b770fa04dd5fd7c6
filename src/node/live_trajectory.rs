//! Trajectory sensitivity σ integrated along the incoming stream (eq. 13, live).

use std::sync::Arc;

use super::messages::{Header, JointState};
use crate::dynamics::{ForwardWorkspace, closed_mass_matrix};
use crate::model::ModelError;
use crate::ode::Tolerances;
use crate::pipeline::Pipeline;
use crate::sensitivity::TrajectorySensitivity;
use crate::sensitivity::trajectory::hermite5;

/// Tolerances of the live integration (one sample interval at a time).
pub const LIVE_TOLERANCES: Tolerances = Tolerances {
    rtol: 1e-8,
    atol: 1e-10,
    h_min: 1e-9,
};

pub struct LiveTrajectory {
    /// Its own pipeline: the integrator's stages visit times between samples.
    pipeline: Pipeline,
    ts: TrajectorySensitivity,
    fws: ForwardWorkspace,
    /// The previous sample's time, and (q, q̇, q̈) of every actuated joint there and here.
    prev: Option<f64>,
    there: Vec<[f64; 3]>,
    here: Vec<[f64; 3]>,
    /// One message per parameter: `position` = σ, `velocity` = σ̇ (behind an `Arc`, as the
    /// processor's outputs).
    pub messages: Vec<Arc<JointState>>,
    /// Why σ is not being integrated now (a singular D_c), if so.
    pub suspended: Option<String>,
    /// Samples for which nothing was published because of a suspension.
    pub suspended_samples: u64,
}

impl LiveTrajectory {
    pub fn new(p: &Pipeline, actuated: &[String]) -> Result<Self, ModelError> {
        let pipeline = Pipeline::new(
            p.description.clone(),
            [p.model.gravity.x, p.model.gravity.y, p.model.gravity.z],
            &p.sensitivity.params,
        )?;
        let mut ts = TrajectorySensitivity::new(&pipeline)?;
        ts.tolerances = LIVE_TOLERANCES;
        let na = actuated.len();
        let template = JointState {
            name: actuated.to_vec(),
            position: vec![0.0; na],
            velocity: vec![0.0; na],
            ..Default::default()
        };
        Ok(LiveTrajectory {
            fws: ForwardWorkspace::new(&pipeline.model),
            pipeline,
            ts,
            prev: None,
            there: vec![[0.0; 3]; na],
            here: vec![[0.0; 3]; na],
            messages: (0..p.sensitivity.params.len())
                .map(|_| Arc::new(template.clone()))
                .collect(),
            suspended: None,
            suspended_samples: 0,
        })
    }

    /// The stream restarted: σ starts again from zero at the next sample.
    pub fn restart(&mut self) {
        self.prev = None;
        self.pipeline.cws.reset();
    }

    /// Advances σ to the sample at `t`; true when `messages` hold σ for it.
    pub fn step(&mut self, header: &Header, q: &[f64], qd: &[f64], qdd: &[f64]) -> bool {
        let t = header.stamp.seconds();
        for k in 0..q.len() {
            self.here[k] = [q[k], qd[k], qdd[k]];
        }
        let result = match self.prev.take() {
            None => {
                // σ(t0) = 0, if the configuration is regular enough to integrate from.
                self.ts.reset();
                self.pipeline
                    .step(q, qd, qdd)
                    .map_err(|e| e.to_string())
                    .and_then(|()| {
                        closed_mass_matrix(
                            &self.pipeline.model,
                            &mut self.pipeline.ws,
                            &self.pipeline.cws,
                            &mut self.fws,
                        )
                        .map_err(|e| format!("at t = {t:.6}: {e}"))
                    })
            }
            Some(t0) => {
                let (here, there) = (&self.here, &self.there);
                let mut nominal = |s: f64, qs: &mut [f64], vs: &mut [f64], as_: &mut [f64]| {
                    for k in 0..here.len() {
                        let [x, dx, ddx] = hermite5(t0, t, there[k], here[k], s);
                        (qs[k], vs[k], as_[k]) = (x, dx, ddx);
                    }
                };
                self.ts
                    .advance(&mut self.pipeline, &mut nominal, t0, t)
                    .map_err(|e| e.to_string())
            }
        };
        match result {
            Ok(()) => {
                self.suspended = None;
                self.prev = Some(t);
                self.there.copy_from_slice(&self.here);
                for (k, m) in self.messages.iter_mut().enumerate() {
                    let m = Arc::make_mut(m);
                    m.header.stamp = header.stamp;
                    m.header.frame_id.clone_from(&header.frame_id);
                    for a in 0..m.position.len() {
                        m.position[a] = self.ts.sigma[(a, k)];
                        m.velocity[a] = self.ts.dsigma[(a, k)];
                    }
                }
                self.messages
                    .iter()
                    .all(|m| m.position.iter().chain(&m.velocity).all(|v| v.is_finite()))
            }
            Err(e) => {
                self.suspended = Some(e);
                self.suspended_samples += 1;
                self.pipeline.cws.reset();
                false
            }
        }
    }
}
