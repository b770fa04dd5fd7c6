//! How joint `i` places link `i` in its father's frame, X = x_tree[i] ∘ X_J(q), and what crosses
//! it (poses, inertias, forces), each in its cheapest form: a joint axis along ±x, ±y or ±z and
//! an origin rotated about at most one principal axis (nearly every URDF joint) turn two
//! coordinates, not three.

use super::{JointType, Model};
use crate::scalar::Scalar;
use crate::spatial::{
    AxisKind, FixedRot, Force, Inertia, Motion, Transform, Turn, V3, rodrigues, rotate_about,
    turn_columns,
};

impl<S: Scalar> Model<S> {
    /// Pose of link `i`'s frame in its father's frame at joint position `q`.
    #[inline(always)]
    pub fn joint_transform(&self, i: usize, q: S) -> Transform<S> {
        let x = &self.x_tree[i];
        match self.kind[i] {
            JointType::Revolute => Transform {
                rot: rotate_about(&x.rot, &self.axis[i], self.axis_kind[i], q.sin_cos()),
                pos: x.pos,
            },
            JointType::Prismatic => Transform {
                rot: x.rot,
                pos: x.pos + x.rot * (self.axis[i] * q),
            },
            JointType::Fixed => *x,
        }
    }

    /// Pose of link `i` in the base frame at joint position `q`, its father's pose being `xf`:
    /// `xf ∘ joint_transform(i, q)`, with both rotations applied in their cheapest form;
    /// `sc` = joint_sin_cos(i, q).
    #[inline(always)]
    pub fn world_pose(&self, xf: &Transform<S>, i: usize, q: S, sc: (S, S)) -> Transform<S> {
        let x = &self.x_tree[i];
        if self.kind[i] != JointType::Revolute {
            return xf.compose(&self.joint_transform(i, q));
        }
        let r = match self.tree_rot[i] {
            FixedRot::Identity => xf.rot,
            FixedRot::Principal { a, c, s } => turn_columns(&xf.rot, a, c, s),
            FixedRot::General => xf.rot * x.rot,
        };
        Transform {
            rot: rotate_about(&r, &self.axis[i], self.axis_kind[i], sc),
            pos: xf.pos + xf.rot * x.pos,
        }
    }

    /// Motion subspace of joint `i` in its link's frame, times `qd`.
    #[inline]
    pub fn joint_motion(&self, i: usize, qd: S) -> Motion<S> {
        let s = self.axis[i] * qd;
        match self.kind[i] {
            JointType::Prismatic => Motion {
                w: V3::zeros(),
                v: s,
            },
            _ => Motion {
                w: s,
                v: V3::zeros(),
            },
        }
    }

    /// `(sin q, cos q)` of a revolute joint (what [`Model::to_father`] takes, computed once per
    /// sample); (0, 1) otherwise.
    #[inline(always)]
    pub fn joint_sin_cos(&self, i: usize, q: S) -> (S, S) {
        match self.kind[i] {
            JointType::Revolute => q.sin_cos(),
            _ => (S::zero(), S::one()),
        }
    }

    /// An inertia or a force `x` of link `i` (its frame) in its father's frame:
    /// X_J(q) turns or moves it, then x_tree[i]; `sc` = joint_sin_cos(i, q).
    #[inline(always)]
    pub fn to_father<T: Turn<S>>(&self, i: usize, q: S, sc: (S, S), x: &T) -> T {
        let (s, c) = sc;
        let in_joint = match (self.kind[i], self.axis_kind[i]) {
            (JointType::Revolute, AxisKind::Principal { a, negative }) => {
                x.rotated_principal(a, c, if negative { -s } else { s })
            }
            (JointType::Revolute, AxisKind::General) => x.rotated(&rodrigues(&self.axis[i], s, c)),
            (JointType::Prismatic, _) => x.translated(&(self.axis[i] * q)),
            (JointType::Fixed, _) => *x,
        };
        let tree = &self.x_tree[i];
        let turned = match self.tree_rot[i] {
            FixedRot::Identity => in_joint,
            FixedRot::Principal { a, c, s } => in_joint.rotated_principal(a, c, s),
            FixedRot::General => in_joint.rotated(&tree.rot),
        };
        turned.translated(&tree.pos)
    }

    /// `I S_i`, the momentum of link `i`'s inertia `ic` (its frame) moving with joint `i`'s
    /// unit velocity.
    #[inline(always)]
    pub fn joint_momentum(&self, i: usize, ic: &Inertia<S>) -> Force<S> {
        match (self.kind[i], self.axis_kind[i]) {
            (JointType::Revolute, AxisKind::Principal { a, negative }) => {
                let sign = if negative { -S::one() } else { S::one() };
                match a {
                    1 => principal_momentum::<S, 1, 2, 0>(ic, sign),
                    2 => principal_momentum::<S, 2, 0, 1>(ic, sign),
                    _ => principal_momentum::<S, 0, 1, 2>(ic, sign),
                }
            }
            _ => ic.mul_motion(&self.joint_motion(i, S::one())),
        }
    }

    /// ⟨S_i, f⟩, the torque (or force) joint `i` transmits of a force `f` in link `i`'s frame.
    #[inline(always)]
    pub fn joint_power(&self, i: usize, f: &Force<S>) -> S {
        match (self.kind[i], self.axis_kind[i]) {
            (JointType::Revolute, AxisKind::Principal { a, negative }) => {
                let n = match a {
                    1 => f.n.x,
                    2 => f.n.y,
                    _ => f.n.z,
                };
                if negative { -n } else { n }
            }
            (JointType::Prismatic, _) => self.axis[i].dot(&f.f),
            _ => self.axis[i].dot(&f.n),
        }
    }
}

/// `ic · (±e_K)` for a revolute joint about principal axis K (A = K+1, B = K+2 mod 3):
/// n = ±Ī e_K, f = ∓h × e_K = ∓(h_B e_A − h_A e_B).
#[inline(always)]
fn principal_momentum<S: Scalar, const A: usize, const B: usize, const K: usize>(
    ic: &Inertia<S>,
    sign: S,
) -> Force<S> {
    let mut f = Force::zero();
    f.n = V3::new(ic.i[(0, K)], ic.i[(1, K)], ic.i[(2, K)]) * sign;
    f.f[A] = -(ic.h[B] * sign);
    f.f[B] = ic.h[A] * sign;
    f
}
