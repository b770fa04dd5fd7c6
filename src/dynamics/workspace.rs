use crate::model::{JointType, Model};
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion, Transform, V3};

/// Scratch space for every per-sample algorithm (Pinocchio's `Data`): sized once for a model,
/// then reused, so that no sample allocates.
#[derive(Clone, Debug)]
pub struct Workspace<S: Scalar = f64> {
    /// Pose of link `i` in its father's frame.
    pub x_up: Vec<Transform<S>>,
    /// Pose of link `i` in the base frame.
    pub x_world: Vec<Transform<S>>,
    pub v: Vec<Motion<S>>,
    pub a: Vec<Motion<S>>,
    pub f: Vec<Force<S>>,
    /// Composite inertias (CRBA).
    pub ic: Vec<Inertia<S>>,
    /// (sin q_i, cos q_i) of revolute joints (CRBA).
    pub sin_cos: Vec<(S, S)>,
    /// Joint `i`'s unit motion in base coordinates (regressor, CRBA, derivatives).
    pub s_world: Vec<Motion<S>>,
    /// Base-frame terms of the RNEA derivatives (see `derivatives.rs`): ṡ_i, u_i, w_i, and the
    /// composites İ^C and H^C.
    pub s_dot: Vec<Motion<S>>,
    pub u: Vec<Motion<S>>,
    pub w: Vec<Motion<S>>,
    pub i_dot: Vec<Inertia<S>>,
    pub h: Vec<Force<S>>,
}

impl<S: Scalar> Workspace<S> {
    pub fn new(model: &Model<S>) -> Self {
        let k = model.n() + 1;
        Workspace {
            x_up: vec![Transform::identity(); k],
            x_world: vec![Transform::identity(); k],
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

/// Fills `x_up` and `x_world` for joint positions `q`.
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub fn forward_kinematics<S: Scalar>(model: &Model<S>, ws: &mut Workspace<S>, q: &[S]) {
    for i in 1..=model.n() {
        ws.x_up[i] = model.joint_transform(i, q[i - 1]);
        ws.x_world[i] = ws.x_world[model.father[i]].compose(&ws.x_up[i]);
    }
}

/// The outward pass shared by RNEA and the regressor: poses, then every link's spatial velocity
/// and acceleration (gravity as an upward acceleration of the base), in its own frame.
pub fn forward_motion<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
) {
    forward_kinematics(model, ws, q);
    motion_at_poses(model, ws, qd, qdd, g);
}

/// [`forward_motion`] with the poses already in `ws` (as the closure solver leaves them).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub fn motion_at_poses<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
) {
    ws.set_base_motion(g);
    for i in 1..=model.n() {
        let f = model.father[i];
        let x = &ws.x_up[i];
        let vj = model.joint_motion(i, qd[i - 1]);
        ws.v[i] = x.motion_to_child(&ws.v[f]).add(&vj);
        ws.a[i] = x
            .motion_to_child(&ws.a[f])
            .add(&model.joint_motion(i, qdd[i - 1]))
            .add(&ws.v[i].cross_motion(&vj));
    }
}

/// Base-coordinate motion of joint `i`'s unit velocity, its link at pose `x` (base frame).
#[inline]
pub(crate) fn world_axis<S: Scalar>(model: &Model<S>, x: &Transform<S>, i: usize) -> Motion<S> {
    let a = x.rot * model.axis[i];
    match model.kind[i] {
        JointType::Prismatic => Motion {
            w: V3::zeros(),
            v: a,
        },
        _ => Motion {
            w: a,
            v: x.pos.cross(&a),
        },
    }
}
