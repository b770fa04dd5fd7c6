//! Where every link is at joint positions q: one pass over the FATHER array. The closure solves
//! its loops on these poses and the tree dynamics reuse them for the same sample.

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::Transform;

/// Every link's pose, for one configuration (per-link vectors, entry 0 the base).
#[derive(Clone, Debug)]
pub(crate) struct Poses<S: Scalar = f64> {
    /// Joint `i`'s position and the (sin, cos) of its turn ([`Model::joint_sin_cos`]) where
    /// link `i` was placed: what crossing the joint in its cheapest form takes (the RNEA's
    /// passes, [`Model::to_child`] and [`Model::power_to_father`]).
    pub(crate) joint: Vec<(S, (S, S))>,
    /// Pose of link `i` in the base frame: of the links [`turn_joints_of`] left, only once
    /// [`place_from_joints`] has run.
    pub(crate) x_world: Vec<Transform<S>>,
    /// Set by the closure: some links' joints may be current but not their `x_world` (its links
    /// off the loops: the RNEA never reads their world poses, the regressor does). Cleared by
    /// [`forward_kinematics`] and [`place_from_joints`].
    pub(crate) world_pending: bool,
}

impl<S: Scalar> Poses<S> {
    pub(crate) fn new(model: &Model<S>) -> Self {
        Poses {
            joint: vec![(S::zero(), (S::zero(), S::one())); model.n() + 1],
            x_world: vec![Transform::identity(); model.n() + 1],
            world_pending: false,
        }
    }
}

/// Fills `poses` for joint positions `q` (tree order).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub(crate) fn forward_kinematics<S: Scalar>(model: &Model<S>, poses: &mut Poses<S>, q: &[S]) {
    for i in 1..=model.n() {
        place(model, poses, q, i);
    }
    poses.world_pending = false;
}

/// Joint `i`'s entry of `poses.joint` for `q`, then link `i`'s pose.
#[inline(always)]
fn place<S: Scalar>(model: &Model<S>, poses: &mut Poses<S>, q: &[S], i: usize) {
    turn(model, poses, q, i);
    place_at_joint(model, poses, i, poses.joint[i]);
}

/// Joint `i`'s position and the sine and cosine of its turn.
#[inline(always)]
fn turn<S: Scalar>(model: &Model<S>, poses: &mut Poses<S>, q: &[S], i: usize) {
    poses.joint[i] = (q[i - 1], model.joint_sin_cos(i, q[i - 1]));
}

/// Link `i`'s pose from its joint's entry `(q, sc)` and its father's pose, both rotations in
/// their cheapest form (a general compose costs three times the flops).
#[inline(always)]
fn place_at_joint<S: Scalar>(
    model: &Model<S>,
    poses: &mut Poses<S>,
    i: usize,
    (q, sc): (S, (S, S)),
) {
    poses.x_world[i] = model.world_pose(&poses.x_world[model.father[i]], i, q, sc);
}

/// Fills the poses of `joints` (ascending, their fathers' poses already current) for `q`: the
/// closure's Newton steps move only the links its loops need.
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub(crate) fn forward_kinematics_of<S: Scalar>(
    model: &Model<S>,
    poses: &mut Poses<S>,
    q: &[S],
    joints: &[usize],
) {
    for &i in joints {
        // A joint at the position of its last placement (one a Newton step carries but does
        // not turn) keeps its sine and cosine.
        let joint = match poses.joint[i] {
            (at, sc) if at == q[i - 1] => (q[i - 1], sc),
            _ => (q[i - 1], model.joint_sin_cos(i, q[i - 1])),
        };
        poses.joint[i] = joint;
        place_at_joint(model, poses, i, joint);
    }
}

/// The `joint` entries of `joints` for `q`, their links' world poses left for
/// [`place_from_joints`]: what the RNEA needs of links whose poses nothing else reads.
pub(crate) fn turn_joints_of<S: Scalar>(
    model: &Model<S>,
    poses: &mut Poses<S>,
    q: &[S],
    joints: &[usize],
) {
    for &i in joints {
        turn(model, poses, q, i);
    }
    poses.world_pending = !joints.is_empty();
}

/// The world poses of `joints` (ascending, each father's pose current or among them) from their
/// `joint` entries, as [`forward_kinematics`] would have placed them.
pub(crate) fn place_from_joints<S: Scalar>(
    model: &Model<S>,
    poses: &mut Poses<S>,
    joints: &[usize],
) {
    for &i in joints {
        place_at_joint(model, poses, i, poses.joint[i]);
    }
    poses.world_pending = false;
}
