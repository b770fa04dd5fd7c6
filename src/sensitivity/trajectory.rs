//! Trajectory sensitivity σ = ∂q_a/∂p (eq. 13) in actuated coordinates: along a nominal motion
//! driven by fixed torques, a change of p changes the motion by σ, which obeys the linear ODE
//!
//!   D_c σ̈ + (∂τ_c/∂q̇_a) σ̇ + (∂τ_c/∂q_a) σ = −η,   σ(0) = σ̇(0) = 0,
//!
//! all evaluated on the nominal (q_a, q̇_a, q̈_a) ([`super::derivatives`], [`super::torque`]).
//!
//! One evaluation of the coefficients (D_c, ∂τ_c/∂q_a, ∂τ_c/∂q̇_a, η at one time) is the whole
//! cost; the two [`Integration`]s differ in how many they take:
//!
//! * [`Integration::Adaptive`] (offline: [`crate::pipeline::Pipeline::trajectory_sensitivity`],
//!   `solve --trajectory-sensitivity`): Dormand–Prince 5(4) to tolerances, six evaluations a
//!   step, the step chosen by its error estimate.
//! * [`Integration::FixedStep`] (the node's live σ, `loopdyn bag`): the two-stage
//!   Gauss–Legendre collocation (order 4, A-stable) in equal steps. The ODE is linear, so its
//!   implicit stages are one 2n_a × 2n_a linear solve for all parameters at once, and its two
//!   evaluations a step (at the Gauss nodes) are all it needs: one step per sample at 1 kHz.
//!   A-stable, it stays stable however fast friction makes σ̇ decay against the step (a
//!   Coulomb term's slope near a velocity reversal), where classical Runge–Kutta 4, of the
//!   same cost here (its two midpoint stages share one evaluation, its end is the next start),
//!   is stable only while the step times that rate stays below 2.8; the measured error of the
//!   two at 1 kHz was about 2e-12 and 1e-11 of the largest |σ|, against the adaptive scheme at
//!   rtol 1e-12 (tests/trajectory.rs); it grows as h⁴ with the step.

use nalgebra::DMatrix;

use super::derivatives::ClosedChainDerivatives;
use super::torque::{TorqueSensitivity, UnusableParameter};
use crate::closed_chain::{ClosedChain, ForwardError, ForwardWorkspace, IntegrationError};
use crate::closure::{Assembly, Guess};
use crate::linalg::{
    SingularMatrix, cholesky_solve_in_place, lu_in_place, lu_solve_transposed_in_place,
};
use crate::model::{Model, ParamId};
use crate::ode::{Dopri5, OdeError, Tolerances};

/// The nominal motion: `nominal(t, q_a, q̇_a, q̈_a)` fills the state at `t`.
pub type Nominal<'a> = dyn FnMut(f64, &mut [f64], &mut [f64], &mut [f64]) + 'a;

/// How σ is integrated from one time to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integration {
    /// Dormand–Prince 5(4), its steps chosen for these tolerances.
    Adaptive(Tolerances),
    /// Two-stage Gauss–Legendre in equal steps of at most `max_step` seconds (one step when
    /// the interval is shorter, or when `max_step` is not positive).
    FixedStep { max_step: f64 },
}

impl Integration {
    /// Offline σ: relative 1e-10, absolute 1e-12.
    pub const OFFLINE: Integration = Integration::Adaptive(Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
        h_min: 1e-10,
    });
    /// Live σ: one step per sample down to 500 Hz, so that a 1 kHz stream's jitter never
    /// doubles the work (measured error in tests/trajectory.rs).
    pub const LIVE: Integration = Integration::FixedStep { max_step: 2e-3 };
}

/// What one evaluation of the coefficients needs: its own closed chain (the stages visit times
/// between a stream's samples), η, the closed chain's derivatives and D_c.
struct Evaluator {
    chain: ClosedChain,
    eta: TorqueSensitivity,
    derivatives: ClosedChainDerivatives,
    fws: ForwardWorkspace,
    /// The nominal (q_a, q̇_a, q̈_a) at the time evaluated.
    nominal: [Vec<f64>; 3],
}

impl Evaluator {
    /// The closed chain and D_c at the nominal state `x` (D_c's factor into `self.fws`).
    fn check(&mut self, x: (&[f64], &[f64], &[f64])) -> Result<(), ForwardError> {
        self.chain
            .inverse_dynamics(x, Guess::Stream)
            .map_err(ForwardError::Closure)?;
        self.chain.mass_matrix(&mut self.fws)
    }

    /// η, ∂τ_c/∂q_a, ∂τ_c/∂q̇_a and D_c's factor at the nominal at `t`.
    fn evaluate(&mut self, nominal: &mut Nominal<'_>, t: f64) -> Result<(), ForwardError> {
        let [qa, qda, qdda] = &mut self.nominal;
        nominal(t, qa, qda, qdda);
        let x = (&qa[..], &qda[..], &qdda[..]);
        let closure = ForwardError::Closure;
        if self.derivatives.is_affine() {
            // The tree's derivatives compute the motion η needs too: no RNEA (τ_c is not needed).
            self.chain.close(x, Guess::Stream).map_err(closure)?;
            self.derivatives
                .compute(&mut self.chain, x)
                .map_err(closure)?;
            self.eta
                .compute_after_derivatives(&self.chain, x)
                .map_err(closure)?;
        } else {
            self.chain
                .inverse_dynamics(x, Guess::Stream)
                .map_err(closure)?;
            // η reads the RNEA's motion in the workspace: before the dual passes and the CRBA
            // reuse it.
            self.eta.compute(&mut self.chain, x).map_err(closure)?;
            self.derivatives
                .compute(&mut self.chain, x)
                .map_err(closure)?;
        }
        // D_c from the tree's D the derivatives gave, or from a CRBA.
        match self.derivatives.tree_mass_matrix() {
            Some(d) => {
                self.fws.d.copy_from(d);
                self.chain.reduce_mass_matrix(&mut self.fws)
            }
            None => self.chain.mass_matrix(&mut self.fws),
        }
    }

    /// σ̈ = −D_c⁻¹ (η + (∂τ_c/∂q_a) σ + (∂τ_c/∂q̇_a) σ̇) for the stacked state `y` = [σ; σ̇]
    /// (parameter by parameter), after [`Evaluator::evaluate`]; `r` is n_a scratch.
    fn rhs(&self, y: &[f64], dy: &mut [f64], r: &mut [f64]) {
        let na = r.len();
        let np = self.eta.eta.ncols();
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
                r[i] = -v;
            }
            cholesky_solve_in_place(&self.fws.chol, r);
            dy[p * na..(p + 1) * na].copy_from_slice(sd);
            dy[half + p * na..half + (p + 1) * na].copy_from_slice(r);
        }
    }

    /// The last evaluation's coefficients, into `out`.
    fn coefficients(&self, out: &mut Coefficients) {
        out.dc.copy_from(self.fws.dc());
        out.dtau_dqa.copy_from(&self.derivatives.dtau_dqa);
        out.dtau_dqda.copy_from(&self.derivatives.dtau_dqda);
        out.eta.copy_from(&self.eta.eta);
    }
}

/// The σ ODE's coefficients at one time: D_c, ∂τ_c/∂q_a, ∂τ_c/∂q̇_a (n_a × n_a) and η
/// (n_a × parameters).
#[derive(Clone, Debug)]
struct Coefficients {
    dc: DMatrix<f64>,
    dtau_dqa: DMatrix<f64>,
    dtau_dqda: DMatrix<f64>,
    eta: DMatrix<f64>,
}

impl Coefficients {
    fn new(na: usize, np: usize) -> Self {
        Coefficients {
            dc: DMatrix::zeros(na, na),
            dtau_dqa: DMatrix::zeros(na, na),
            dtau_dqda: DMatrix::zeros(na, na),
            eta: DMatrix::zeros(na, np),
        }
    }
}

/// The Gauss–Legendre nodes c and matrix a of two stages (weights ½, ½).
const SQRT3_6: f64 = 0.288_675_134_594_812_9;
const GAUSS_C: [f64; 2] = [0.5 - SQRT3_6, 0.5 + SQRT3_6];
const GAUSS_A: [[f64; 2]; 2] = [[0.25, 0.25 - SQRT3_6], [0.25 + SQRT3_6, 0.25]];

/// The fixed-step scheme's coefficients at the two nodes, its stage system and its solution.
struct FixedStep {
    nodes: [Coefficients; 2],
    /// The stages' σ̈ solve M U = R (2n_a × 2n_a, LU in place), U and R transposed
    /// (parameters × 2n_a).
    m: DMatrix<f64>,
    perm: Vec<usize>,
    u: DMatrix<f64>,
    /// σ₀ + h c_i σ̇₀ and σ̇₀, transposed (parameters × n_a).
    transposed: [DMatrix<f64>; 2],
}

/// σ and σ̇ for a list of parameters, integrated along a nominal motion.
pub struct TrajectorySensitivity {
    eval: Evaluator,
    /// n_a × parameters.
    sigma: DMatrix<f64>,
    dsigma: DMatrix<f64>,
    integration: Integration,
    // The adaptive scheme's state [σ; σ̇], step and stages, and one right-hand side of
    // D_c σ̈ = r.
    y: Vec<f64>,
    h: f64,
    ode: Dopri5,
    r: Vec<f64>,
    gauss: FixedStep,
}

impl TrajectorySensitivity {
    pub(crate) fn new(
        model: &Model,
        assembly: &Assembly,
        params: &[ParamId],
        integration: Integration,
    ) -> Result<Self, UnusableParameter> {
        let (na, np) = (model.n_actuated(), params.len());
        let m = || DMatrix::zeros(na, np);
        Ok(TrajectorySensitivity {
            eval: Evaluator {
                eta: TorqueSensitivity::new(model, assembly, params)?,
                derivatives: ClosedChainDerivatives::new(model, assembly),
                fws: ForwardWorkspace::new(model),
                chain: ClosedChain::new(model.clone(), assembly.clone()),
                nominal: [vec![0.0; na], vec![0.0; na], vec![0.0; na]],
            },
            sigma: m(),
            dsigma: m(),
            integration,
            y: vec![0.0; 2 * na * np],
            h: 1e-3,
            ode: Dopri5::new(2 * na * np),
            r: vec![0.0; na],
            gauss: FixedStep {
                nodes: [Coefficients::new(na, np), Coefficients::new(na, np)],
                m: DMatrix::zeros(2 * na, 2 * na),
                perm: vec![0; 2 * na],
                u: DMatrix::zeros(np, 2 * na),
                transposed: [DMatrix::zeros(np, na), DMatrix::zeros(np, na)],
            },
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

    /// Back to σ = σ̇ = 0; the next sample starts a new stream.
    pub fn reset(&mut self) {
        self.ode.forget();
        self.y.fill(0.0);
        self.sigma.fill(0.0);
        self.dsigma.fill(0.0);
        self.eval.chain.cws.reset();
    }

    /// Whether σ can start (or go on) at the nominal state `x`: the closure closes there and
    /// D_c is regular.
    pub(crate) fn check_state(&mut self, x: (&[f64], &[f64], &[f64])) -> Result<(), ForwardError> {
        self.eval.check(x)
    }

    /// Integrates from `t0` to `t1` along `nominal(t) → (q_a, q̇_a, q̈_a)`.
    pub fn advance(
        &mut self,
        nominal: &mut Nominal<'_>,
        t0: f64,
        t1: f64,
    ) -> Result<(), IntegrationError> {
        match self.integration {
            Integration::Adaptive(tol) => self.advance_adaptive(nominal, t0, t1, &tol),
            Integration::FixedStep { max_step } => self.advance_fixed(nominal, t0, t1, max_step),
        }
    }

    fn advance_adaptive(
        &mut self,
        nominal: &mut Nominal<'_>,
        t0: f64,
        t1: f64,
        tol: &Tolerances,
    ) -> Result<(), IntegrationError> {
        let na = self.eval.chain.model.n_actuated();
        // Moved out (no allocation) so that the right-hand side can borrow `self`.
        let mut y = std::mem::take(&mut self.y);
        let mut ode = std::mem::take(&mut self.ode);
        let mut h = self.h;
        let result = {
            let (eval, r) = (&mut self.eval, &mut self.r);
            let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ForwardError> {
                eval.evaluate(nominal, t)?;
                eval.rhs(y, dy, r);
                Ok(())
            };
            ode.integrate(&mut f, t0, t1, &mut y, &mut h, tol)
        };
        self.ode = ode;
        self.h = h;
        let np = self.sigma.ncols();
        self.sigma.as_mut_slice().copy_from_slice(&y[..na * np]);
        self.dsigma.as_mut_slice().copy_from_slice(&y[na * np..]);
        self.y = y;
        match result {
            Ok(()) => Ok(()),
            Err(OdeError::Rhs { t, error }) => Err(IntegrationError::At { t, error }),
            Err(OdeError::StepTooSmall { t, h }) => {
                // Say why: near a singular D_c, σ̈ grows without bound.
                let [mut qa, mut qda, mut qdda] = std::mem::take(&mut self.eval.nominal);
                nominal(t, &mut qa, &mut qda, &mut qdda);
                let there = self
                    .eval
                    .check((&qa, &qda, &qdda))
                    .map(|()| self.eval.fws.eigenvalue_ratio());
                self.eval.nominal = [qa, qda, qdda];
                Err(IntegrationError::StepTooSmall { t, h, there })
            }
        }
    }

    fn advance_fixed(
        &mut self,
        nominal: &mut Nominal<'_>,
        t0: f64,
        t1: f64,
        max_step: f64,
    ) -> Result<(), IntegrationError> {
        let span = t1 - t0;
        if span == 0.0 {
            return Ok(());
        }
        // A step a rounding longer than `max_step` is still one step.
        let steps = if max_step > 0.0 {
            ((span.abs() / max_step) * (1.0 - 1e-9)).ceil().max(1.0) as usize
        } else {
            1
        };
        let h = span / steps as f64;
        for j in 0..steps {
            let ta = t0 + j as f64 * h;
            for (c, node) in GAUSS_C.iter().zip(&mut self.gauss.nodes) {
                let t = ta + c * h;
                self.eval
                    .evaluate(nominal, t)
                    .map_err(|error| IntegrationError::At { t, error })?;
                self.eval.coefficients(node);
            }
            gauss_step(&mut self.gauss, &mut self.sigma, &mut self.dsigma, h)
                .map_err(|_| IntegrationError::StageSystemSingular { t: ta, h })?;
        }
        Ok(())
    }
}

/// One two-stage Gauss–Legendre step of (σ, σ̇) by `h`, the coefficients at the nodes in `g`.
///
/// With the stages' σ̈ U_i as unknowns, their σ̇ is V_i = σ̇₀ + h Σ_k a_ik U_k and their σ is
/// S_i = σ₀ + h c_i σ̇₀ + h² Σ_k (a²)_ik U_k, so that each stage's equation
/// D_c,i U_i + (∂τ_c/∂q̇_a)_i V_i + (∂τ_c/∂q_a)_i S_i = −η_i is linear in U:
/// Σ_k [δ_ik D_c,i + h a_ik (∂τ_c/∂q̇_a)_i + h² (a²)_ik (∂τ_c/∂q_a)_i] U_k
///   = −η_i − (∂τ_c/∂q_a)_i (σ₀ + h c_i σ̇₀) − (∂τ_c/∂q̇_a)_i σ̇₀.
/// Then σ₁ = σ₀ + h (V_1 + V_2)/2 and σ̇₁ = σ̇₀ + h (U_1 + U_2)/2.
fn gauss_step(
    g: &mut FixedStep,
    s0: &mut DMatrix<f64>,
    v0: &mut DMatrix<f64>,
    h: f64,
) -> Result<(), SingularMatrix> {
    let (na, np) = s0.shape();
    let a = GAUSS_A;
    let a2 = [
        [
            a[0][0] * a[0][0] + a[0][1] * a[1][0],
            a[0][0] * a[0][1] + a[0][1] * a[1][1],
        ],
        [
            a[1][0] * a[0][0] + a[1][1] * a[1][0],
            a[1][0] * a[0][1] + a[1][1] * a[1][1],
        ],
    ];
    // Column-major slices throughout, the stages' σ̈ transposed (one row per parameter), so
    // that the inner loops over parameters are contiguous.
    let n2 = 2 * na;
    let (s0s, v0s) = (s0.as_mut_slice(), v0.as_mut_slice());
    let (m, u) = (g.m.as_mut_slice(), g.u.as_mut_slice());
    let [st, vt] = &mut g.transposed;
    let (st, vt) = (st.as_mut_slice(), vt.as_mut_slice());
    for c in 0..na {
        for p in 0..np {
            vt[c * np + p] = v0s[p * na + c];
        }
    }
    for (i, node) in g.nodes.iter().enumerate() {
        let (dc, dq, dqd) = (
            node.dc.as_slice(),
            node.dtau_dqa.as_slice(),
            node.dtau_dqda.as_slice(),
        );
        for k in 0..2 {
            let (by_v, by_s) = (h * a[i][k], h * h * a2[i][k]);
            let diagonal = if i == k { 1.0 } else { 0.0 };
            for c in 0..na {
                let column = &mut m[(k * na + c) * n2 + i * na..][..na];
                let at = c * na..(c + 1) * na;
                for (((x, d), v), s) in column
                    .iter_mut()
                    .zip(&dc[at.clone()])
                    .zip(&dqd[at.clone()])
                    .zip(&dq[at])
                {
                    *x = diagonal * d + by_v * v + by_s * s;
                }
            }
        }
        // σ₀ + h c_i σ̇₀, transposed.
        let ahead = h * GAUSS_C[i];
        for c in 0..na {
            for p in 0..np {
                st[c * np + p] = s0s[p * na + c] + ahead * v0s[p * na + c];
            }
        }
        let eta = node.eta.as_slice();
        for r in 0..na {
            let out = &mut u[(i * na + r) * np..][..np];
            for (p, o) in out.iter_mut().enumerate() {
                *o = -eta[p * na + r];
            }
            for c in 0..na {
                let (kq, kv) = (dq[c * na + r], dqd[c * na + r]);
                let (sc, vc) = (&st[c * np..(c + 1) * np], &vt[c * np..(c + 1) * np]);
                for ((o, s), v) in out.iter_mut().zip(sc).zip(vc) {
                    *o -= kq * s + kv * v;
                }
            }
        }
    }
    lu_in_place(&mut g.m, &mut g.perm)?;
    lu_solve_transposed_in_place(&g.m, &g.perm, &mut g.u);
    // σ₁ = σ₀ + h σ̇₀ + h²/2 Σ_k (a_1k + a_2k) U_k, since V_1 + V_2 = 2σ̇₀ + h Σ_k (a_1k + a_2k) U_k.
    let (w1, w2) = (a[0][0] + a[1][0], a[0][1] + a[1][1]);
    let u = g.u.as_slice();
    for p in 0..np {
        for r in 0..na {
            let (u1, u2) = (u[r * np + p], u[(na + r) * np + p]);
            let (s, v) = (&mut s0s[p * na + r], &mut v0s[p * na + r]);
            *s += h * *v + 0.5 * h * h * (w1 * u1 + w2 * u2);
            *v += 0.5 * h * (u1 + u2);
        }
    }
    Ok(())
}
