//! Trajectory sensitivity σ = ∂q_a/∂p (eq. 13) in actuated coordinates: along a nominal motion
//! driven by fixed torques, a change of p changes the motion by σ, which obeys the linear ODE
//!
//!   D_c σ̈ + (∂τ_c/∂q̇_a) σ̇ + (∂τ_c/∂q_a) σ = −η,   σ(0) = σ̇(0) = 0,
//!
//! all evaluated on the nominal (q_a, q̇_a, q̈_a). ∂τ_c/∂q_a and ∂τ_c/∂q̇_a are total
//! derivatives through the closure (the passive joints and W move with q_a), taken exactly by
//! dual numbers.

use std::fmt;

use nalgebra::DMatrix;

use super::dual_chain::DualChain;
use crate::closure::ClosureError;
use crate::dynamics::{ForwardError, ForwardWorkspace, closed_mass_matrix};
use crate::linalg::cholesky_solve_in_place;
use crate::model::{Description, Model, ModelError};
use crate::ode::{Dopri5, OdeError, Tolerances};
use crate::pipeline::Pipeline;
use crate::scalar::Dual;

/// ∂τ_c/∂q_a and ∂τ_c/∂q̇_a of the closed chain.
pub struct ClosedChainDerivatives {
    chain: DualChain,
    /// n_a × n_a; column k is ∂τ_c/∂q_a[k].
    pub dtau_dqa: DMatrix<f64>,
    pub dtau_dqda: DMatrix<f64>,
}

impl ClosedChainDerivatives {
    pub fn new(d: &Description, model: &Model) -> Result<Self, ModelError> {
        let na = model.closure.n_actuated();
        Ok(ClosedChainDerivatives {
            chain: DualChain::new(d, model, None)?,
            dtau_dqa: DMatrix::zeros(na, na),
            dtau_dqda: DMatrix::zeros(na, na),
        })
    }

    /// At the state `(qa, qda, qdda)` whose closure `q` (every tree joint) is already solved.
    pub fn compute(
        &mut self,
        q: &[f64],
        qa: &[f64],
        qda: &[f64],
        qdda: &[f64],
    ) -> Result<(), ClosureError> {
        let na = qa.len();
        for k in 0..na {
            for by_velocity in [false, true] {
                let c = &mut self.chain;
                for i in 0..na {
                    let seed = |on: bool| if on && i == k { 1.0 } else { 0.0 };
                    c.qa[i] = Dual::new(qa[i], seed(!by_velocity));
                    c.qda[i] = Dual::new(qda[i], seed(by_velocity));
                    c.qdda[i] = Dual::new(qdda[i], 0.0);
                }
                if by_velocity {
                    c.torques_at_positions(q)?;
                } else {
                    c.torques(q)?;
                }
                let out = if by_velocity {
                    &mut self.dtau_dqda
                } else {
                    &mut self.dtau_dqa
                };
                for i in 0..na {
                    out[(i, k)] = self.chain.tau_c[i].eps;
                }
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum TrajectoryError {
    Dynamics(ForwardError),
    Integration(String),
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajectoryError::Dynamics(e) => write!(f, "{e}"),
            TrajectoryError::Integration(e) => write!(f, "{e}"),
        }
    }
}

impl From<ClosureError> for TrajectoryError {
    fn from(e: ClosureError) -> Self {
        TrajectoryError::Dynamics(ForwardError::Closure(e))
    }
}

/// The nominal motion: `nominal(t, q_a, q̇_a, q̈_a)` fills the state at `t`.
pub type Nominal<'a> = dyn FnMut(f64, &mut [f64], &mut [f64], &mut [f64]) + 'a;

/// σ and σ̇ for every parameter of `pipeline.sensitivity`, integrated along a nominal motion.
pub struct TrajectorySensitivity {
    derivatives: ClosedChainDerivatives,
    fws: ForwardWorkspace,
    /// n_a × parameters.
    pub sigma: DMatrix<f64>,
    pub dsigma: DMatrix<f64>,
    y: Vec<f64>,
    h: f64,
    pub tolerances: Tolerances,
    ode: Dopri5,
    /// The nominal (q_a, q̇_a, q̈_a) at a stage, and one right-hand side of D_c σ̈ = r.
    nominal: [Vec<f64>; 3],
    r: Vec<f64>,
}

impl TrajectorySensitivity {
    pub fn new(pipeline: &Pipeline) -> Result<Self, ModelError> {
        let (na, np) = (
            pipeline.model.closure.n_actuated(),
            pipeline.sensitivity.params.len(),
        );
        Ok(TrajectorySensitivity {
            derivatives: ClosedChainDerivatives::new(&pipeline.description, &pipeline.model)?,
            fws: ForwardWorkspace::new(&pipeline.model),
            sigma: DMatrix::zeros(na, np),
            dsigma: DMatrix::zeros(na, np),
            y: vec![0.0; 2 * na * np],
            h: 1e-3,
            ode: Dopri5::new(2 * na * np),
            nominal: [vec![0.0; na], vec![0.0; na], vec![0.0; na]],
            r: vec![0.0; na],
            tolerances: Tolerances {
                rtol: 1e-10,
                atol: 1e-12,
                h_min: 1e-10,
            },
        })
    }

    /// Back to σ = σ̇ = 0.
    pub fn reset(&mut self) {
        self.ode.forget();
        self.y.fill(0.0);
        self.sigma.fill(0.0);
        self.dsigma.fill(0.0);
    }

    /// σ̈ at the nominal state (qa, qda, qdda) for the stacked state `y` = [σ; σ̇].
    fn rhs(
        &mut self,
        pipeline: &mut Pipeline,
        qa: &[f64],
        qda: &[f64],
        qdda: &[f64],
        y: &[f64],
        dy: &mut [f64],
    ) -> Result<(), TrajectoryError> {
        pipeline.step(qa, qda, qdda)?;
        self.derivatives.compute(&pipeline.cws.q, qa, qda, qdda)?;
        closed_mass_matrix(
            &pipeline.model,
            &mut pipeline.ws,
            &pipeline.cws,
            &mut self.fws,
        )
        .map_err(TrajectoryError::Dynamics)?;
        let na = qa.len();
        let np = pipeline.sensitivity.params.len();
        let half = na * np;
        let (dq, dqd, eta) = (
            &self.derivatives.dtau_dqa,
            &self.derivatives.dtau_dqda,
            &pipeline.sensitivity.eta,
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
        pipeline: &mut Pipeline,
        nominal: &mut Nominal<'_>,
        t0: f64,
        t1: f64,
    ) -> Result<(), TrajectoryError> {
        let na = pipeline.model.closure.n_actuated();
        // Moved out (no allocation) so that the right-hand side can borrow `self`.
        let mut y = std::mem::take(&mut self.y);
        let mut ode = std::mem::take(&mut self.ode);
        let [mut qa, mut qda, mut qdda] = std::mem::take(&mut self.nominal);
        let mut h = self.h;
        let tol = self.tolerances;
        let result = {
            let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), TrajectoryError> {
                nominal(t, &mut qa, &mut qda, &mut qdda);
                self.rhs(pipeline, &qa, &qda, &qdda, y, dy)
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
            Err(OdeError::Rhs {
                t,
                error: TrajectoryError::Dynamics(d),
            }) => Err(TrajectoryError::Integration(format!("at t = {t:.6}: {d}"))),
            Err(OdeError::StepTooSmall { t, h }) => {
                // Say why: near a singular D_c, σ̈ grows without bound.
                nominal(t, &mut qa, &mut qda, &mut qdda);
                let why = match pipeline.step(&qa, &qda, &qdda) {
                    Err(e) => e.to_string(),
                    Ok(()) => match closed_mass_matrix(
                        &pipeline.model,
                        &mut pipeline.ws,
                        &pipeline.cws,
                        &mut self.fws,
                    ) {
                        Err(e) => e.to_string(),
                        Ok(()) => format!(
                            "the closed chain is close to a singular configuration (D_c eigenvalue ratio {:.2e})",
                            self.fws.ratio
                        ),
                    },
                };
                Err(TrajectoryError::Integration(format!(
                    "at t = {t:.6}: integration stopped (step {h:.1e}): {why}"
                )))
            }
            Err(e) => Err(TrajectoryError::Integration(e.to_string())),
        };
        self.nominal = [qa, qda, qdda];
        out
    }
}

/// Quintic Hermite interpolation between (t0, q0, v0, a0) and (t1, q1, v1, a1): matches
/// position, velocity and acceleration at both ends.
pub fn hermite5(t0: f64, t1: f64, p0: [f64; 3], p1: [f64; 3], t: f64) -> [f64; 3] {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let (q0, v0, a0) = (p0[0], p0[1] * h, p0[2] * h * h);
    let (q1, v1, a1) = (p1[0], p1[1] * h, p1[2] * h * h);
    // Coefficients of q(s) = c0 + c1 s + ... + c5 s^5 on s ∈ [0, 1].
    let c0 = q0;
    let c1 = v0;
    let c2 = a0 / 2.0;
    let c3 = 10.0 * (q1 - q0) - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    let c4 = -15.0 * (q1 - q0) + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    let c5 = 6.0 * (q1 - q0) - 3.0 * (v0 + v1) - 0.5 * a0 + 0.5 * a1;
    let q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
    let dq = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
    let ddq = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
    [q, dq / h, ddq / (h * h)]
}

#[cfg(test)]
mod tests {
    use super::hermite5;

    #[test]
    fn hermite5_reproduces_a_quintic() {
        let f = |t: f64| {
            [
                1.0 + t - 2.0 * t * t + 0.5 * t.powi(5),
                1.0 - 4.0 * t + 2.5 * t.powi(4),
                -4.0 + 10.0 * t.powi(3),
            ]
        };
        let (t0, t1) = (0.3, 0.7);
        for t in [0.3, 0.41, 0.5, 0.69, 0.7] {
            let got = hermite5(t0, t1, f(t0), f(t1), t);
            for k in 0..3 {
                assert!(
                    (got[k] - f(t)[k]).abs() < 1e-12,
                    "{k} at {t}: {got:?} vs {:?}",
                    f(t)
                );
            }
        }
    }
}
