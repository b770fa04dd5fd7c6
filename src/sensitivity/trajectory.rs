//! Trajectory sensitivity σ = ∂q_a/∂p (eq. 13) in actuated coordinates: along a nominal motion
//! driven by fixed torques, a change of p changes the motion by σ, which obeys the linear ODE
//!
//!   D_c σ̈ + (∂τ_c/∂q̇_a) σ̇ + (∂τ_c/∂q_a) σ = −η,   σ(0) = σ̇(0) = 0,
//!
//! all evaluated on the nominal (q_a, q̇_a, q̈_a) ([`super::derivatives`], [`super::torque`]).

use nalgebra::DMatrix;

use super::derivatives::ClosedChainDerivatives;
use super::torque::{TorqueSensitivity, UnusableParameter};
use crate::closed_chain::{ClosedChain, ForwardError, ForwardWorkspace, IntegrationError};
use crate::closure::{Assembly, Guess};
use crate::linalg::cholesky_solve_in_place;
use crate::model::{Model, ParamId};
use crate::ode::{Dopri5, OdeError, Tolerances};

/// The nominal motion: `nominal(t, q_a, q̇_a, q̈_a)` fills the state at `t`.
pub type Nominal<'a> = dyn FnMut(f64, &mut [f64], &mut [f64], &mut [f64]) + 'a;

/// σ and σ̇ for a list of parameters, integrated along a nominal motion. It has its own closed
/// chain: the integrator's stages visit times between a stream's samples.
pub struct TrajectorySensitivity {
    chain: ClosedChain,
    eta: TorqueSensitivity,
    derivatives: ClosedChainDerivatives,
    fws: ForwardWorkspace,
    /// n_a × parameters.
    sigma: DMatrix<f64>,
    dsigma: DMatrix<f64>,
    y: Vec<f64>,
    h: f64,
    tolerances: Tolerances,
    ode: Dopri5,
    /// The nominal (q_a, q̇_a, q̈_a) at a stage, and one right-hand side of D_c σ̈ = r.
    nominal: [Vec<f64>; 3],
    r: Vec<f64>,
}

/// Tolerances of the offline integration.
const TOLERANCES: Tolerances = Tolerances {
    rtol: 1e-10,
    atol: 1e-12,
    h_min: 1e-10,
};

impl TrajectorySensitivity {
    pub(crate) fn new(
        model: &Model,
        assembly: &Assembly,
        params: &[ParamId],
    ) -> Result<Self, UnusableParameter> {
        let (na, np) = (model.n_actuated(), params.len());
        Ok(TrajectorySensitivity {
            eta: TorqueSensitivity::new(model, assembly, params)?,
            derivatives: ClosedChainDerivatives::new(model, assembly),
            fws: ForwardWorkspace::new(model),
            chain: ClosedChain::new(model.clone(), assembly.clone()),
            sigma: DMatrix::zeros(na, np),
            dsigma: DMatrix::zeros(na, np),
            y: vec![0.0; 2 * na * np],
            h: 1e-3,
            ode: Dopri5::new(2 * na * np),
            nominal: [vec![0.0; na], vec![0.0; na], vec![0.0; na]],
            r: vec![0.0; na],
            tolerances: TOLERANCES,
        })
    }

    /// σ = ∂q_a/∂p (n_a × parameters), at the end of the last [`TrajectorySensitivity::advance`].
    pub fn sigma(&self) -> &DMatrix<f64> {
        &self.sigma
    }

    /// σ̇ (n_a × parameters).
    pub fn dsigma(&self) -> &DMatrix<f64> {
        &self.dsigma
    }

    pub(crate) fn set_tolerances(&mut self, tolerances: Tolerances) {
        self.tolerances = tolerances;
    }

    /// Back to σ = σ̇ = 0; the next sample starts a new stream.
    pub fn reset(&mut self) {
        self.ode.forget();
        self.y.fill(0.0);
        self.sigma.fill(0.0);
        self.dsigma.fill(0.0);
        self.chain.cws.reset();
    }

    /// The closed chain and D_c at the nominal state `x` (D_c's factor into `self.fws`).
    fn nominal_at(&mut self, x: (&[f64], &[f64], &[f64])) -> Result<(), ForwardError> {
        self.chain
            .inverse_dynamics(x, Guess::Stream)
            .map_err(ForwardError::Closure)?;
        self.chain.mass_matrix(&mut self.fws)
    }

    /// Whether σ can start (or go on) at the nominal state `x`: the closure closes there and
    /// D_c is regular.
    pub(crate) fn check_state(&mut self, x: (&[f64], &[f64], &[f64])) -> Result<(), ForwardError> {
        self.nominal_at(x)
    }

    /// σ̈ at the nominal state `x` for the stacked state `y` = [σ; σ̇].
    fn rhs(
        &mut self,
        x: (&[f64], &[f64], &[f64]),
        y: &[f64],
        dy: &mut [f64],
    ) -> Result<(), ForwardError> {
        self.chain
            .inverse_dynamics(x, Guess::Stream)
            .map_err(ForwardError::Closure)?;
        // η reads the RNEA's motion in the workspace: before the CRBA reuses it.
        self.eta
            .compute(&self.chain, x)
            .map_err(ForwardError::Closure)?;
        self.derivatives
            .compute(&mut self.chain, x)
            .map_err(ForwardError::Closure)?;
        // D_c from the tree's D the derivatives gave, or from a CRBA.
        match self.derivatives.tree_mass_matrix() {
            Some(d) => {
                self.fws.d.copy_from(d);
                self.chain.reduce_mass_matrix(&mut self.fws)?;
            }
            None => self.chain.mass_matrix(&mut self.fws)?,
        }
        let na = x.0.len();
        let np = self.sigma.ncols();
        let half = na * np;
        let (dq, dqd, eta) = (
            &self.derivatives.dtau_dqa,
            &self.derivatives.dtau_dqda,
            &self.eta.eta,
        );
        for p in 0..np {
            let s = &y[p * na..(p + 1) * na];
            let sd = &y[half + p * na..half + (p + 1) * na];
            for i in 0..na {
                let mut v = eta[(i, p)];
                for k in 0..na {
                    v += dq[(i, k)] * s[k] + dqd[(i, k)] * sd[k];
                }
                self.r[i] = -v;
            }
            cholesky_solve_in_place(&self.fws.chol, &mut self.r);
            dy[p * na..(p + 1) * na].copy_from_slice(sd);
            dy[half + p * na..half + (p + 1) * na].copy_from_slice(&self.r);
        }
        Ok(())
    }

    /// Integrates from `t0` to `t1` along `nominal(t) → (q_a, q̇_a, q̈_a)`.
    pub fn advance(
        &mut self,
        nominal: &mut Nominal<'_>,
        t0: f64,
        t1: f64,
    ) -> Result<(), IntegrationError> {
        let na = self.chain.model.n_actuated();
        // Moved out (no allocation) so that the right-hand side can borrow `self`.
        let mut y = std::mem::take(&mut self.y);
        let mut ode = std::mem::take(&mut self.ode);
        let [mut qa, mut qda, mut qdda] = std::mem::take(&mut self.nominal);
        let mut h = self.h;
        let tol = self.tolerances;
        let result = {
            let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ForwardError> {
                nominal(t, &mut qa, &mut qda, &mut qdda);
                self.rhs((&qa, &qda, &qdda), y, dy)
            };
            ode.integrate(&mut f, t0, t1, &mut y, &mut h, &tol)
        };
        self.ode = ode;
        self.h = h;
        let np = self.sigma.ncols();
        for p in 0..np {
            for a in 0..na {
                self.sigma[(a, p)] = y[p * na + a];
                self.dsigma[(a, p)] = y[na * np + p * na + a];
            }
        }
        self.y = y;
        let out = match result {
            Ok(()) => Ok(()),
            Err(OdeError::Rhs { t, error }) => Err(IntegrationError::At { t, error }),
            Err(OdeError::StepTooSmall { t, h }) => {
                // Say why: near a singular D_c, σ̈ grows without bound.
                nominal(t, &mut qa, &mut qda, &mut qdda);
                let there = self
                    .nominal_at((&qa, &qda, &qdda))
                    .map(|()| self.fws.eigenvalue_ratio());
                Err(IntegrationError::StepTooSmall { t, h, there })
            }
        };
        self.nominal = [qa, qda, qdda];
        out
    }
}
