//! The tree algorithms' scratch (Pinocchio's `Data`), and the outward pass of velocities and
//! accelerations that RNEA and the regressor share.

use crate::kinematics::{Poses, forward_kinematics};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion, V3};

/// Scratch space for every per-sample tree algorithm: sized once for a model, then reused, so
/// that no sample allocates.
#[derive(Clone, Debug)]
pub struct Workspace<S: Scalar = f64> {
    /// Every link's pose (written by forward kinematics, or by the closure for its solution:
    /// there, the links off the loops once `ClosedChain::place_every_link` has run).
    pub(crate) poses: Poses<S>,
    pub(crate) v: Vec<Motion<S>>,
    pub(crate) a: Vec<Motion<S>>,
    pub(crate) f: Vec<Force<S>>,
    /// Composite inertias (CRBA).
    pub(crate) ic: Vec<Inertia<S>>,
    /// (sin q_i, cos q_i) of revolute joints (CRBA).
    pub(crate) sin_cos: Vec<(S, S)>,
    /// Joint `i`'s unit motion in base coordinates (regressor, CRBA, derivatives).
    pub(crate) s_world: Vec<Motion<S>>,
    /// Base-frame terms of the RNEA derivatives (see `derivatives.rs`): ṡ_i, u_i, w_i, and the
    /// composites İ^C and H^C.
    pub(crate) s_dot: Vec<Motion<S>>,
    pub(crate) u: Vec<Motion<S>>,
    pub(crate) w: Vec<Motion<S>>,
    pub(crate) i_dot: Vec<Inertia<S>>,
    pub(crate) h: Vec<Force<S>>,
}

impl<S: Scalar> Workspace<S> {
    pub fn new(model: &Model<S>) -> Self {
        let k = model.n() + 1;
        Workspace {
            poses: Poses::new(model),
            v: vec![Motion::zero(); k],
            a: vec![Motion::zero(); k],
            f: vec![Force::zero(); k],
            ic: vec![Inertia::zero(); k],
            sin_cos: vec![(S::zero(), S::one()); k],
            s_world: vec![Motion::zero(); k],
            s_dot: vec![Motion::zero(); k],
            u: vec![Motion::zero(); k],
            w: vec![Motion::zero(); k],
            i_dot: vec![Inertia::zero(); k],
            h: vec![Force::zero(); k],
        }
    }

    /// The base at rest, with gravity `g` entering as an upward acceleration of it.
    pub(crate) fn set_base_motion(&mut self, g: &V3<S>) {
        self.v[0] = Motion::zero();
        self.a[0] = Motion {
            w: V3::zeros(),
            v: -g,
        };
    }
}

/// The outward pass shared by RNEA and the regressor: poses, then every link's spatial velocity
/// and acceleration (gravity as an upward acceleration of the base), in its own frame.
pub(crate) fn forward_motion<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
) {
    forward_kinematics(model, &mut ws.poses, q);
    motion_at_poses(model, ws, qd, qdd, g);
}

/// [`forward_motion`] with the poses already in `ws` (as the closure solver leaves them).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub(crate) fn motion_at_poses<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
) {
    ws.set_base_motion(g);
    for i in 1..=model.n() {
        let f = model.father[i];
        let (q, sc) = ws.poses.joint[i];
        let [v, a] = model.to_child(i, q, sc, &[ws.v[f], ws.a[f]]);
        (ws.v[i], ws.a[i]) = model.joint_step(i, (v, a), qd[i - 1], qdd[i - 1]);
    }
}
