//! The closed chain's dynamics, from the tree's and the closure's: inverse dynamics
//! τ_c = Wᵀ τ(q, q̇, q̈) + f_o (eq. 7; τ with the joints' drive terms, f_o the actuators'
//! offsets), the mass matrix D_c = Wᵀ (D + I_a) W, and forward dynamics in the
//! actuated coordinates, D_c q̈_a = τ_c − h_c with h_c = Wᵀ (D Ẇq̇_a + C + G + friction +
//! I_a Ẇq̇_a) + f_o, the closed chain's torques at q̈_a = 0 (the closure supplies Ẇq̇_a as the passive accelerations then).

use std::fmt;

use nalgebra::DMatrix;

use crate::closure::{Assembly, AssemblyError, ClosureError, ClosureWorkspace, Guess, solve};
use crate::dynamics::{ARMATURE, OFFSET, Workspace, add_drive_torques, crba, rnea_at_poses};
use crate::kinematics::place_from_joints;
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, symmetric_eigenvalues};
use crate::model::Model;
use crate::scalar::Scalar;

/// D_c is treated as singular below this ratio of its smallest to largest eigenvalue.
pub(crate) const SINGULAR_RATIO: f64 = 1e-10;

/// A model with its assembly and everything one sample writes: the closure's results, the
/// tree's workspace, τ of the virtual open tree and τ_c.
#[derive(Clone, Debug)]
pub(crate) struct ClosedChain<S: Scalar = f64> {
    pub model: Model<S>,
    pub assembly: Assembly,
    pub ws: Workspace<S>,
    pub cws: ClosureWorkspace<S>,
    /// The virtual open tree's torques (every tree joint, tree order).
    pub tau_tree: Vec<S>,
    /// τ_c of the actuated joints (URDF order).
    pub tau_c: Vec<S>,
}

impl ClosedChain<f64> {
    /// Checks the model's loops once ([`Assembly::check`]).
    pub fn check(model: Model) -> Result<Self, AssemblyError> {
        let assembly = Assembly::check(&model)?;
        Ok(Self::new(model, assembly))
    }
}

impl<S: Scalar> ClosedChain<S> {
    pub fn new(model: Model<S>, assembly: Assembly) -> Self {
        ClosedChain {
            ws: Workspace::new(&model),
            cws: ClosureWorkspace::new(&model),
            tau_tree: vec![S::zero(); model.n()],
            tau_c: vec![S::zero(); model.n_actuated()],
            model,
            assembly,
        }
    }

    /// The closure alone at actuated (q_a, q̇_a, q̈_a): every joint's q, q̇, q̈, W and the poses
    /// (of the links off the loops, only their joints' turns: [`ClosedChain::place_every_link`]).
    pub fn close(
        &mut self,
        (qa, qda, qdda): (&[S], &[S], &[S]),
        guess: Guess,
    ) -> Result<(), ClosureError> {
        solve(
            &self.model,
            &self.assembly,
            &mut self.cws,
            &mut self.ws.poses,
            (qa, qda, qdda),
            guess,
        )
    }

    /// Every link's world pose at the state solved last (the closure places only its loops'
    /// links; the regressor reads them all).
    pub fn place_every_link(&mut self) {
        if self.ws.poses.world_pending {
            place_from_joints(&self.model, &mut self.ws.poses, &self.cws.rest);
        }
    }

    /// The closed chain's inverse dynamics at actuated (q_a, q̇_a, q̈_a): the closure, the
    /// tree's torques by RNEA on the solved joints (at the closure's poses), τ_c = Wᵀ τ_tree.
    pub fn inverse_dynamics(
        &mut self,
        x: (&[S], &[S], &[S]),
        guess: Guess,
    ) -> Result<(), ClosureError> {
        self.close(x, guess)?;
        rnea_at_poses(
            &self.model,
            &mut self.ws,
            &self.cws.qd,
            &self.cws.qdd,
            &self.model.gravity,
            &mut self.tau_tree,
        );
        add_drive_torques(&self.model, &self.cws.qd, &self.cws.qdd, &mut self.tau_tree);
        self.cws.project(&self.tau_tree, &mut self.tau_c);
        if self.model.has_drive {
            for (t, &j) in self.tau_c.iter_mut().zip(&self.model.actuated) {
                *t += self.model.drive[j][OFFSET];
            }
        }
        Ok(())
    }
}

impl ClosedChain<f64> {
    /// D_c = Wᵀ D W at the closure state solved last, checked for singularity, its Cholesky
    /// factor in `fws.chol`.
    pub fn mass_matrix(&mut self, fws: &mut ForwardWorkspace) -> Result<(), ForwardError> {
        crba(&self.model, &mut self.ws, &self.cws.q, &mut fws.d);
        self.reduce_mass_matrix(fws)
    }

    /// D_c = Wᵀ (D + I_a) W from the tree's D already in `fws` (`fws.d`; the joints' armatures
    /// I_a are added here), checked and factored as by [`ClosedChain::mass_matrix`].
    pub(crate) fn reduce_mass_matrix(
        &self,
        fws: &mut ForwardWorkspace,
    ) -> Result<(), ForwardError> {
        if self.model.has_drive {
            for i in 1..=self.model.n() {
                fws.d[(i - 1, i - 1)] += self.model.drive[i][ARMATURE];
            }
        }
        self.cws.project_matrix(&fws.d, &mut fws.dw, &mut fws.dc);
        fws.chol.copy_from(&fws.dc);
        let factored = cholesky_in_place(&mut fws.chol).is_ok();
        // λ_min ≥ 1/‖L⁻¹‖_F² and λ_max ≤ trace: a ratio that bound clears is clear of the test
        // below, which costs an eigen-decomposition and is needed only within a factor n_a² of
        // it (the decision is the eigenvalues' either way).
        if factored && ratio_lower_bound(&fws.chol, &fws.dc, &mut fws.eig_work) >= SINGULAR_RATIO {
            return Ok(());
        }
        let ratio = fws.eigenvalue_ratio();
        if !factored || ratio < SINGULAR_RATIO {
            return Err(ForwardError::Singular { ratio });
        }
        Ok(())
    }

    /// Forward dynamics: q̈_a from q_a, q̇_a and the actuated torques τ_c (a stream's next
    /// sample: warm-started from the last).
    pub fn forward_dynamics(
        &mut self,
        fws: &mut ForwardWorkspace,
        (qa, qda): (&[f64], &[f64]),
        tau_c: &[f64],
        qdda: &mut [f64],
    ) -> Result<(), ForwardError> {
        self.inverse_dynamics((qa, qda, &fws.zeros), Guess::Stream)
            .map_err(ForwardError::Closure)?;
        fws.h_c.copy_from_slice(&self.tau_c);
        self.mass_matrix(fws)?;
        for ((x, t), h) in qdda.iter_mut().zip(tau_c).zip(&fws.h_c) {
            *x = t - h;
        }
        cholesky_solve_in_place(&fws.chol, qdda);
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ForwardError {
    Closure(ClosureError),
    /// D_c lost rank (e.g. every mass on a joint's axis): q̈_a is not determined.
    Singular {
        ratio: f64,
    },
}

impl fmt::Display for ForwardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ForwardError::Closure(e) => write!(f, "{e}"),
            ForwardError::Singular { ratio } => write!(
                f,
                "the closed chain's mass matrix D_c = WᵀDW is singular (eigenvalue ratio {ratio:.2e}): some actuated joint moves no inertia here, so its acceleration is undetermined"
            ),
        }
    }
}

impl std::error::Error for ForwardError {}

/// A lower bound of the ratio of the smallest to the largest eigenvalue of the positive definite
/// `dc` from its Cholesky factor `l` (`work`: n_a × n_a scratch, overwritten by L⁻¹).
fn ratio_lower_bound(l: &DMatrix<f64>, dc: &DMatrix<f64>, work: &mut DMatrix<f64>) -> f64 {
    let n = l.nrows();
    let mut inverse_norm2 = 0.0;
    // Column j of L⁻¹ by forward substitution of e_j (zero above row j).
    for j in 0..n {
        for i in j..n {
            let mut s = if i == j { 1.0 } else { 0.0 };
            for k in j..i {
                s -= l[(i, k)] * work[(k, j)];
            }
            let x = s / l[(i, i)];
            work[(i, j)] = x;
            inverse_norm2 += x * x;
        }
    }
    let trace: f64 = (0..n).map(|i| dc[(i, i)]).sum();
    1.0 / (inverse_norm2 * trace)
}

/// Scratch of [`ClosedChain::mass_matrix`] and [`ClosedChain::forward_dynamics`].
#[derive(Clone, Debug)]
pub(crate) struct ForwardWorkspace {
    /// The tree's D (n × n).
    pub d: DMatrix<f64>,
    dw: DMatrix<f64>,
    dc: DMatrix<f64>,
    /// D_c's Cholesky factor (lower triangle) after the last call that succeeded.
    pub chol: DMatrix<f64>,
    eig_work: DMatrix<f64>,
    eigenvalues: Vec<f64>,
    h_c: Vec<f64>,
    zeros: Vec<f64>,
}

impl ForwardWorkspace {
    pub fn new(model: &Model) -> Self {
        let (n, na) = (model.n(), model.n_actuated());
        ForwardWorkspace {
            d: DMatrix::zeros(n, n),
            dw: DMatrix::zeros(n, na),
            dc: DMatrix::zeros(na, na),
            chol: DMatrix::zeros(na, na),
            eig_work: DMatrix::zeros(na, na),
            eigenvalues: vec![0.0; na],
            h_c: vec![0.0; na],
            zeros: vec![0.0; na],
        }
    }

    /// D_c at the last [`ClosedChain::mass_matrix`].
    pub fn dc(&self) -> &DMatrix<f64> {
        &self.dc
    }

    /// The ratio of D_c's smallest to largest eigenvalue at the last
    /// [`ClosedChain::mass_matrix`] (0 when D_c is zero), for saying how singular it is.
    pub fn eigenvalue_ratio(&mut self) -> f64 {
        symmetric_eigenvalues(&self.dc, &mut self.eig_work, &mut self.eigenvalues);
        let (lo, hi) = self
            .eigenvalues
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
                (lo.min(e), hi.max(e.abs()))
            });
        if hi > 0.0 { lo / hi } else { 0.0 }
    }
}

/// Why an integration of the closed chain's motion (a simulation, a trajectory sensitivity)
/// stopped, and when.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrationError {
    /// A sample's time `t` is not after the previous one's.
    TimeNotIncreasing { t: f64, previous: f64 },
    /// The closed chain could not be evaluated at `t` (a loop that does not close, a singular
    /// D_c).
    At { t: f64, error: ForwardError },
    /// The step size fell to `h` at `t`; `there` is D_c's eigenvalue ratio at `t`, or why it
    /// could not be formed.
    StepTooSmall {
        t: f64,
        h: f64,
        there: Result<f64, ForwardError>,
    },
    /// The fixed-step scheme's stage equations, for the step of `h` from `t`, are singular.
    StageSystemSingular { t: f64, h: f64 },
}

impl fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrationError::TimeNotIncreasing { t, previous } => write!(
                f,
                "at t = {t}: the time does not increase (the previous sample was at t = {previous})"
            ),
            IntegrationError::At { t, error } => write!(f, "at t = {t:.6}: {error}"),
            IntegrationError::StageSystemSingular { t, h } => write!(
                f,
                "at t = {t:.6}: the implicit step of {h:.1e} s is singular (the linearized motion has a rate of about 1/{h:.1e} s here)"
            ),
            IntegrationError::StepTooSmall { t, h, there } => {
                write!(f, "at t = {t:.6}: the step size fell to {h:.1e}: ")?;
                match there {
                    Err(e) => write!(f, "{e}"),
                    Ok(ratio) => write!(
                        f,
                        "the closed chain is close to a singular configuration (D_c eigenvalue ratio {ratio:.2e})"
                    ),
                }
            }
        }
    }
}

impl std::error::Error for IntegrationError {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Poses, forward_kinematics};

    #[test]
    fn the_links_placed_when_asked_are_where_forward_kinematics_puts_them() {
        // (file, whether the affine shortcut is kept): the palletizer's flange and the parallel
        // chain's upper links are off their loops, placed after the affine solution and after
        // Newton's method.
        let cases = [
            ("urdf/five_link.urdf", true),
            ("urdf/four_bar.urdf", true),
            ("urdf/palletizer.urdf", true),
            ("urdf/palletizer.urdf", false),
            (
                "tests/urdfplus/parallel_chain_depth10_loop_size5.urdf",
                true,
            ),
        ];
        let mut pending_after_newton = 0;
        for (file, affine) in cases {
            let path = format!("{}/{file}", env!("CARGO_MANIFEST_DIR"));
            let checked = ClosedChain::check(Model::from_urdf_file(path).unwrap()).unwrap();
            let mut chain = if affine {
                checked
            } else {
                ClosedChain::new(checked.model, checked.assembly.without_affine())
            };
            let q0: Vec<f64> = chain
                .model
                .actuated
                .iter()
                .map(|&j| chain.assembly.reference_q[j - 1])
                .collect();
            let mut poses = Poses::new(&chain.model);
            for k in 0..20 {
                let t = k as f64 * 1e-3;
                let qa: Vec<f64> = (q0.iter().enumerate())
                    .map(|(j, q)| q + 0.2 * ((1.0 + j as f64) * t).sin())
                    .collect();
                let qda: Vec<f64> = (0..qa.len()).map(|j| 0.3 - 0.1 * j as f64).collect();
                chain
                    .inverse_dynamics((&qa, &qda, &qda), Guess::Stream)
                    .unwrap();
                let pending = chain.ws.poses.world_pending;
                assert_eq!(pending, !chain.cws.rest.is_empty(), "{file}");
                if pending && !chain.assembly.is_affine() {
                    pending_after_newton += 1;
                }
                chain.place_every_link();
                assert!(!chain.ws.poses.world_pending);
                forward_kinematics(&chain.model, &mut poses, &chain.cws.q);
                for i in 1..=chain.model.n() {
                    let (a, b) = (&chain.ws.poses.x_world[i], &poses.x_world[i]);
                    let d = (a.rot - b.rot).amax().max((a.pos - b.pos).amax());
                    assert!(d <= 1e-15, "{file}, sample {k}, link {i}: {d:e}");
                    assert_eq!(chain.ws.poses.joint[i], poses.joint[i], "{file} {k} {i}");
                }
            }
        }
        assert_eq!(pending_after_newton, 40);
    }

    #[test]
    fn the_cholesky_bound_is_below_the_eigenvalue_ratio_and_near_it() {
        let n = 4;
        for (k, spread) in [1.0f64, 1e-3, 1e-6, 1e-9, 1e-12].into_iter().enumerate() {
            // Q diag(λ) Qᵀ with Q from a QR of a fixed matrix: a known eigenvalue ratio.
            let b = DMatrix::from_fn(n, n, |i, j| ((3 * i + 7 * j + k) as f64 * 0.37).sin());
            let q = b.qr().q();
            let lambda = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| {
                2.0 * spread.powf(i as f64 / (n - 1) as f64)
            }));
            let dc = &q * lambda * q.transpose();
            let mut l = dc.clone();
            cholesky_in_place(&mut l).unwrap();
            let bound = ratio_lower_bound(&l, &dc, &mut DMatrix::zeros(n, n));
            assert!(
                bound <= spread * (1.0 + 1e-6) && bound >= spread / (n * n) as f64 * 0.999,
                "ratio {spread:e}: bound {bound:e}"
            );
        }
    }
}
