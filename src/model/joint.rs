//! How joint `i` places link `i` in its father's frame, X = x_tree[i] ∘ X_J(q), and what crosses
//! it (poses, inertias, forces), each in its cheapest form: a joint axis along ±x, ±y or ±z and
//! an origin rotated about at most one principal axis (nearly every URDF joint) turn two
//! coordinates, not three. The form is decided once at load ([`JointForm`]) and every crossing
//! dispatches on it once, into straight-line code with constant indices (with runtime axis
//! indices the CRBA takes twice as long; three nested matches per crossing would add 5–8 % to
//! its instructions).

use nalgebra::Vector3;

use super::{JointType, Model};
use crate::scalar::Scalar;
use crate::spatial::{
    Force, Inertia, M3, Motion, Transform, Turn, V3, quarter_columns_of, rodrigues, turn_columns_of,
};

/// Joint `i`'s form as one index 8·J + O. J = k ∈ {0, 1, 2}: revolute about ±e_k; 3: revolute
/// about another axis; 4: prismatic; 5: fixed (the base's entry). O = k ∈ {0, 1, 2}: origin
/// rotation about e_k; 3: any other rotation; 4: none; 5 + k: a quarter turn about e_k (a
/// signed permutation, nearly every rotated URDF origin: entries only move). Apart from these,
/// the offset P of the origin: k ∈ {0, 1, 2}: along e_k only; 3: any other; 4: none (DH-like
/// URDFs, where crossing an offset along one axis costs a fifth of a general one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct JointForm {
    code: u8,
    offset: u8,
}

impl JointForm {
    pub(crate) const BASE: JointForm = JointForm {
        code: 8 * 5 + 4,
        offset: 4,
    };

    /// The form of a joint of type `kind` about the unit vector `axis` whose origin (in its
    /// father's frame) is `origin`. The origin is judged on values and tangents alike: a tangent
    /// (a seeded rpy angle or xyz offset) makes an exact zero or one variable, so it keeps only
    /// the forms it does not break.
    pub(crate) fn of<S: Scalar>(
        kind: JointType,
        axis: &Vector3<f64>,
        origin: &Transform<S>,
    ) -> Self {
        let j = match kind {
            JointType::Revolute => principal_axis(axis).unwrap_or(3),
            JointType::Prismatic => 4,
            JointType::Fixed => 5,
        };
        JointForm {
            code: (8 * j + origin_form(&origin.rot)) as u8,
            offset: offset_form(&origin.pos) as u8,
        }
    }

    /// The J part: `Some(k)` for a revolute joint about ±e_k.
    pub(crate) fn principal_axis(self) -> Option<usize> {
        let j = self.code / 8;
        (j < 3).then_some(j as usize)
    }

    /// The O part, as documented on the type.
    #[cfg(test)]
    fn origin(self) -> u8 {
        self.code % 8
    }

    /// The P part, as documented on the type.
    #[cfg(test)]
    fn offset(self) -> u8 {
        self.offset
    }
}

fn is_zero<S: Scalar>(x: S) -> bool {
    x.re() == 0.0 && x.tangent() == 0.0
}

fn offset_form<S: Scalar>(p: &V3<S>) -> usize {
    match [0, 1, 2].map(|k| is_zero(p[k])) {
        [true, true, true] => 4,
        [false, true, true] => 0,
        [true, false, true] => 1,
        [true, true, false] => 2,
        _ => 3,
    }
}

fn principal_axis(axis: &Vector3<f64>) -> Option<usize> {
    (0..3).find(|&k| axis[k].abs() == 1.0 && axis[(k + 1) % 3] == 0.0 && axis[(k + 2) % 3] == 0.0)
}

fn origin_form<S: Scalar>(r: &M3<S>) -> usize {
    let exact = |x: S, v: f64| is_zero(x - S::from_f64(v));
    let same = |x: S, y: S| x.re() == y.re() && x.tangent() == y.tangent();
    for k in 0..3 {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let fixed_k = exact(r[(k, k)], 1.0)
            && [(k, a), (k, b), (a, k), (b, k)]
                .iter()
                .all(|&e| exact(r[e], 0.0));
        if fixed_k && same(r[(a, a)], r[(b, b)]) && same(r[(a, b)], -r[(b, a)]) {
            let identity = exact(r[(a, a)], 1.0) && exact(r[(b, a)], 0.0);
            let quarter = exact(r[(a, a)], 0.0) && exact(r[(b, a)].abs(), 1.0);
            return if identity {
                4
            } else if quarter {
                5 + k
            } else {
                k
            };
        }
    }
    3
}

/// `$f::<$t.., J, O>($arg..)` for the (J, O) of form `$form`: one jump into 48 straight-line
/// bodies.
macro_rules! by_form {
    ($form:expr, $f:ident::<$($t:ty),*>($($arg:expr),*)) => {
        match $form.code {
            0 => $f::<$($t,)* 0, 0>($($arg),*),
            1 => $f::<$($t,)* 0, 1>($($arg),*),
            2 => $f::<$($t,)* 0, 2>($($arg),*),
            3 => $f::<$($t,)* 0, 3>($($arg),*),
            4 => $f::<$($t,)* 0, 4>($($arg),*),
            5 => $f::<$($t,)* 0, 5>($($arg),*),
            6 => $f::<$($t,)* 0, 6>($($arg),*),
            7 => $f::<$($t,)* 0, 7>($($arg),*),
            8 => $f::<$($t,)* 1, 0>($($arg),*),
            9 => $f::<$($t,)* 1, 1>($($arg),*),
            10 => $f::<$($t,)* 1, 2>($($arg),*),
            11 => $f::<$($t,)* 1, 3>($($arg),*),
            12 => $f::<$($t,)* 1, 4>($($arg),*),
            13 => $f::<$($t,)* 1, 5>($($arg),*),
            14 => $f::<$($t,)* 1, 6>($($arg),*),
            15 => $f::<$($t,)* 1, 7>($($arg),*),
            16 => $f::<$($t,)* 2, 0>($($arg),*),
            17 => $f::<$($t,)* 2, 1>($($arg),*),
            18 => $f::<$($t,)* 2, 2>($($arg),*),
            19 => $f::<$($t,)* 2, 3>($($arg),*),
            20 => $f::<$($t,)* 2, 4>($($arg),*),
            21 => $f::<$($t,)* 2, 5>($($arg),*),
            22 => $f::<$($t,)* 2, 6>($($arg),*),
            23 => $f::<$($t,)* 2, 7>($($arg),*),
            24 => $f::<$($t,)* 3, 0>($($arg),*),
            25 => $f::<$($t,)* 3, 1>($($arg),*),
            26 => $f::<$($t,)* 3, 2>($($arg),*),
            27 => $f::<$($t,)* 3, 3>($($arg),*),
            28 => $f::<$($t,)* 3, 4>($($arg),*),
            29 => $f::<$($t,)* 3, 5>($($arg),*),
            30 => $f::<$($t,)* 3, 6>($($arg),*),
            31 => $f::<$($t,)* 3, 7>($($arg),*),
            32 => $f::<$($t,)* 4, 0>($($arg),*),
            33 => $f::<$($t,)* 4, 1>($($arg),*),
            34 => $f::<$($t,)* 4, 2>($($arg),*),
            35 => $f::<$($t,)* 4, 3>($($arg),*),
            36 => $f::<$($t,)* 4, 4>($($arg),*),
            37 => $f::<$($t,)* 4, 5>($($arg),*),
            38 => $f::<$($t,)* 4, 6>($($arg),*),
            39 => $f::<$($t,)* 4, 7>($($arg),*),
            40 => $f::<$($t,)* 5, 0>($($arg),*),
            41 => $f::<$($t,)* 5, 1>($($arg),*),
            42 => $f::<$($t,)* 5, 2>($($arg),*),
            43 => $f::<$($t,)* 5, 3>($($arg),*),
            44 => $f::<$($t,)* 5, 4>($($arg),*),
            45 => $f::<$($t,)* 5, 5>($($arg),*),
            46 => $f::<$($t,)* 5, 6>($($arg),*),
            _ => $f::<$($t,)* 5, 7>($($arg),*),
        }
    };
}

impl<S: Scalar> Model<S> {
    /// `(sin, cos)` of joint `i`'s turn at position `q`, what the crossings below take (computed
    /// once per sample): about +e_k for an axis ±e_k (a turn by q about −e_k is one by −q about
    /// e_k), about the axis otherwise; (0, 1) for a joint that does not turn.
    #[inline(always)]
    pub(crate) fn joint_sin_cos(&self, i: usize, q: S) -> (S, S) {
        match self.kind[i] {
            JointType::Revolute => self.signed_turn(i, q.sin_cos()),
            _ => (S::zero(), S::one()),
        }
    }

    /// [`Model::joint_sin_cos`] of every joint into `out[1..=n]`, the sines and cosines taken
    /// all at once ([`Scalar::sin_cos_each`]).
    pub(crate) fn joint_sin_cos_all(&self, q: &[S], out: &mut [(S, S)]) {
        let n = self.n();
        S::sin_cos_each(&q[..n], &mut out[1..=n]);
        for i in 1..=n {
            out[i] = match self.kind[i] {
                JointType::Revolute => self.signed_turn(i, out[i]),
                _ => (S::zero(), S::one()),
            };
        }
    }

    /// `(sin q, cos q)` of a revolute joint as its turn about +e_k for an axis ±e_k.
    #[inline(always)]
    fn signed_turn(&self, i: usize, (s, c): (S, S)) -> (S, S) {
        match self.form[i].principal_axis() {
            Some(k) => (s * self.axis[i][k], c),
            None => (s, c),
        }
    }

    /// Pose of link `i`'s frame in its father's frame at joint position `q` (what the
    /// crossings below amount to, for the tests that check them).
    #[cfg(test)]
    pub(crate) fn joint_transform(&self, i: usize, q: S) -> Transform<S> {
        let sc = self.joint_sin_cos(i, q);
        by_form!(self.form[i], joint_transform_of::<S>(self, i, q, sc))
    }

    /// Pose of link `i` in the base frame at joint position `q`, its father's pose being `xf`:
    /// `xf ∘ joint_transform(i, q)`, with both rotations applied in their cheapest form;
    /// `sc` = joint_sin_cos(i, q).
    #[inline(always)]
    pub(crate) fn world_pose(&self, xf: &Transform<S>, i: usize, q: S, sc: (S, S)) -> Transform<S> {
        by_form!(self.form[i], world_pose_of::<S>(self, xf, i, q, sc))
    }

    /// An inertia or a force `x` of link `i` (its frame) in its father's frame:
    /// X_J(q) turns or moves it, then x_tree[i]; `sc` = joint_sin_cos(i, q).
    #[inline(always)]
    pub(crate) fn to_father<T: Turn<S>>(&self, i: usize, q: S, sc: (S, S), x: &T) -> T {
        by_form!(self.form[i], to_father_of::<S, T>(self, i, q, sc, x))
    }

    /// A motion (or a pair of them) `x` in joint `i`'s father's frame, in link `i`'s frame:
    /// the crossing of [`Model::to_father`] undone (the RNEA's outward pass); `sc` =
    /// joint_sin_cos(i, q).
    #[inline(always)]
    pub(crate) fn to_child<T: Turn<S>>(&self, i: usize, q: S, sc: (S, S), x: &T) -> T {
        by_form!(self.form[i], to_child_of::<S, T>(self, i, q, sc, x))
    }

    /// `(⟨S_i, f⟩, f in the father's frame)`: a step of a force climbing the tree (the CRBA's
    /// columns, the RNEA's inward pass), with one dispatch.
    #[inline(always)]
    pub(crate) fn power_to_father(
        &self,
        i: usize,
        q: S,
        sc: (S, S),
        f: &Force<S>,
    ) -> (S, Force<S>) {
        by_form!(self.form[i], power_to_father_of::<S>(self, i, q, sc, f))
    }

    // What a joint's kind makes of its velocity is decided here, in these two functions side
    // by side (the CRBA's joint_power and power_to_father_of use the same rule with the kind
    // known): a revolute joint turns about its axis, a prismatic one moves along it. Each keeps
    // its own match: routing world_axis through joint_motion's costs the regressor and the RNEA
    // derivatives 4–8 %.

    /// Motion subspace of joint `i` in its link's frame, times `qd`.
    #[inline]
    pub(crate) fn joint_motion(&self, i: usize, qd: S) -> Motion<S> {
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

    /// Link `i`'s velocity and acceleration (its frame) from its father's `(v, a)` already in
    /// that frame: v + S q̇ and a + S q̈ + (v + S q̇) × S q̇ (the RNEA's outward step). About a
    /// principal axis S q̇ has one entry, and so do its crossings.
    #[inline(always)]
    pub(crate) fn joint_step(
        &self,
        i: usize,
        (v, a): (Motion<S>, Motion<S>),
        qd: S,
        qdd: S,
    ) -> (Motion<S>, Motion<S>) {
        match self.form[i].principal_axis() {
            Some(0) => principal_step::<S, 1, 2, 0>(v, a, self.axis[i][0], qd, qdd),
            Some(1) => principal_step::<S, 2, 0, 1>(v, a, self.axis[i][1], qd, qdd),
            Some(_) => principal_step::<S, 0, 1, 2>(v, a, self.axis[i][2], qd, qdd),
            None => {
                let vj = self.joint_motion(i, qd);
                let v = v.add(&vj);
                let a = a.add(&self.joint_motion(i, qdd)).add(&v.cross_motion(&vj));
                (v, a)
            }
        }
    }

    /// Base-coordinate motion of joint `i`'s unit velocity, its link being at pose `x` (base
    /// frame): the axis as a screw through the link's origin.
    #[inline]
    pub(crate) fn world_axis(&self, i: usize, x: &Transform<S>) -> Motion<S> {
        let a = x.rot * self.axis[i];
        match self.kind[i] {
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

    /// `I S_i`, the momentum of link `i`'s inertia `ic` (its frame) moving with joint `i`'s
    /// unit velocity, and ⟨S_i, I S_i⟩.
    #[inline(always)]
    pub(crate) fn joint_momentum(&self, i: usize, ic: &Inertia<S>) -> (S, Force<S>) {
        let momentum = match self.form[i].principal_axis() {
            Some(0) => principal_momentum::<S, 1, 2, 0>(ic, self.axis[i][0]),
            Some(1) => principal_momentum::<S, 2, 0, 1>(ic, self.axis[i][1]),
            Some(_) => principal_momentum::<S, 0, 1, 2>(ic, self.axis[i][2]),
            None => ic.mul_motion(&self.joint_motion(i, S::one())),
        };
        (self.joint_power(i, &momentum), momentum)
    }

    /// ⟨S_i, f⟩, the torque (or force) joint `i` transmits of a force `f` in link `i`'s frame.
    #[inline(always)]
    pub(crate) fn joint_power(&self, i: usize, f: &Force<S>) -> S {
        match self.kind[i] {
            JointType::Prismatic => self.axis[i].dot(&f.f),
            _ => self.axis[i].dot(&f.n),
        }
    }
}

/// `x` turned by joint `i`'s motion X_J (form J).
#[inline(always)]
fn joint_turned<S: Scalar, T: Turn<S>, const J: u8>(
    m: &Model<S>,
    i: usize,
    q: S,
    (s, c): (S, S),
    x: &T,
) -> T {
    match J {
        0 => x.rotated_about::<1, 2, 0>(c, s),
        1 => x.rotated_about::<2, 0, 1>(c, s),
        2 => x.rotated_about::<0, 1, 2>(c, s),
        3 => x.rotated(&rodrigues(&m.axis[i], s, c)),
        4 => x.translated(&(m.axis[i] * q)),
        _ => *x,
    }
}

/// `x` turned by the rotation `r` of form O; the (cos, sin) of a principal turn are entries of
/// `r` (about e_k: cos = r_aa, sin = r_ba with a = k+1, b = k+2 mod 3).
#[inline(always)]
fn origin_turned<S: Scalar, T: Turn<S>, const O: u8>(r: &M3<S>, x: &T) -> T {
    match O {
        0 => x.rotated_about::<1, 2, 0>(r[(1, 1)], r[(2, 1)]),
        1 => x.rotated_about::<2, 0, 1>(r[(2, 2)], r[(0, 2)]),
        2 => x.rotated_about::<0, 1, 2>(r[(0, 0)], r[(1, 0)]),
        3 => x.rotated(r),
        5 => x.quarter_about::<1, 2, 0>(r[(2, 1)]),
        6 => x.quarter_about::<2, 0, 1>(r[(0, 2)]),
        7 => x.quarter_about::<0, 1, 2>(r[(1, 0)]),
        _ => *x,
    }
}

/// `r · R` for R of form O (the columns of `r` turned), `rr` being R itself.
#[inline(always)]
fn times_origin<S: Scalar, const O: u8>(r: &M3<S>, rr: &M3<S>) -> M3<S> {
    match O {
        0 => turn_columns_of::<S, 1, 2>(r, rr[(1, 1)], rr[(2, 1)]),
        1 => turn_columns_of::<S, 2, 0>(r, rr[(2, 2)], rr[(0, 2)]),
        2 => turn_columns_of::<S, 0, 1>(r, rr[(0, 0)], rr[(1, 0)]),
        3 => r * rr,
        5 => quarter_columns_of::<S, 1, 2>(r, rr[(2, 1)]),
        6 => quarter_columns_of::<S, 2, 0>(r, rr[(0, 2)]),
        7 => quarter_columns_of::<S, 0, 1>(r, rr[(1, 0)]),
        _ => *r,
    }
}

/// `r · R_J(q)` for a turning joint of form J.
#[inline(always)]
fn times_joint<S: Scalar, const J: u8>(r: &M3<S>, axis: &V3<S>, (s, c): (S, S)) -> M3<S> {
    match J {
        0 => turn_columns_of::<S, 1, 2>(r, c, s),
        1 => turn_columns_of::<S, 2, 0>(r, c, s),
        2 => turn_columns_of::<S, 0, 1>(r, c, s),
        3 => r * rodrigues(axis, s, c),
        _ => *r,
    }
}

#[cfg(test)]
#[inline(always)]
fn joint_transform_of<S: Scalar, const J: u8, const O: u8>(
    m: &Model<S>,
    i: usize,
    q: S,
    sc: (S, S),
) -> Transform<S> {
    let x = &m.x_tree[i];
    match J {
        4 => Transform {
            rot: x.rot,
            pos: x.pos + x.rot * (m.axis[i] * q),
        },
        _ => Transform {
            rot: times_joint::<S, J>(&x.rot, &m.axis[i], sc),
            pos: x.pos,
        },
    }
}

#[inline(always)]
fn world_pose_of<S: Scalar, const J: u8, const O: u8>(
    m: &Model<S>,
    xf: &Transform<S>,
    i: usize,
    q: S,
    sc: (S, S),
) -> Transform<S> {
    let x = &m.x_tree[i];
    let r = times_origin::<S, O>(&xf.rot, &x.rot);
    let pos = offset_point(m.form[i], xf, &x.pos);
    match J {
        4 => Transform {
            rot: r,
            pos: pos + r * (m.axis[i] * q),
        },
        _ => Transform {
            rot: times_joint::<S, J>(&r, &m.axis[i], sc),
            pos,
        },
    }
}

#[inline(always)]
fn to_father_of<S: Scalar, T: Turn<S>, const J: u8, const O: u8>(
    m: &Model<S>,
    i: usize,
    q: S,
    sc: (S, S),
    x: &T,
) -> T {
    let tree = &m.x_tree[i];
    let turned = origin_turned::<S, T, O>(&tree.rot, &joint_turned::<S, T, J>(m, i, q, sc, x));
    offset_moved(m.form[i], &tree.pos, &turned)
}

/// Link `i`'s frame from its father's, for `x` in the father's frame: the offset, the origin's
/// rotation and the joint's motion, each undone (by −p, Rᵀ and −q), in the reverse order of
/// [`to_father_of`].
#[inline(always)]
fn to_child_of<S: Scalar, T: Turn<S>, const J: u8, const O: u8>(
    m: &Model<S>,
    i: usize,
    q: S,
    (s, c): (S, S),
    x: &T,
) -> T {
    let tree = &m.x_tree[i];
    let moved = offset_moved(m.form[i], &-tree.pos, x);
    let turned = origin_turned::<S, T, O>(&tree.rot.transpose(), &moved);
    joint_turned::<S, T, J>(m, i, -q, (-s, c), &turned)
}

/// `x` moved by the offset `p` of form P (a second, well-predicted branch: folding P into the
/// (J, O) jump would make 240 bodies).
#[inline(always)]
fn offset_moved<S: Scalar, T: Turn<S>>(form: JointForm, p: &V3<S>, x: &T) -> T {
    match form.offset {
        0 => x.translated_along::<1, 2, 0>(p[0]),
        1 => x.translated_along::<2, 0, 1>(p[1]),
        2 => x.translated_along::<0, 1, 2>(p[2]),
        3 => x.translated(p),
        _ => *x,
    }
}

/// `xf.pos + xf.rot · p` for the offset `p` of form P.
#[inline(always)]
fn offset_point<S: Scalar>(form: JointForm, xf: &Transform<S>, p: &V3<S>) -> V3<S> {
    match form.offset {
        k @ 0..=2 => xf.pos + xf.rot.column(k as usize) * p[k as usize],
        3 => xf.apply_point(p),
        _ => xf.pos,
    }
}

#[inline(always)]
fn power_to_father_of<S: Scalar, const J: u8, const O: u8>(
    m: &Model<S>,
    i: usize,
    q: S,
    sc: (S, S),
    f: &Force<S>,
) -> (S, Force<S>) {
    // Model::joint_power with J known: calling it (a runtime match on the joint kind), or
    // dispatching it on the form, adds 2–5 % to the CRBA's instructions (callgrind).
    let power = match J {
        0..=2 => m.axis[i][J as usize] * f.n[J as usize],
        4 => m.axis[i].dot(&f.f),
        _ => m.axis[i].dot(&f.n),
    };
    (power, to_father_of::<S, Force<S>, J, O>(m, i, q, sc, f))
}

/// [`Model::joint_step`] for a revolute joint about ±e_K (`sign` the axis's K component):
/// with ω = ±q̇, v × ω e_K = ω (v_B e_A − v_A e_B) for both halves of v.
#[inline(always)]
fn principal_step<S: Scalar, const A: usize, const B: usize, const K: usize>(
    mut v: Motion<S>,
    mut a: Motion<S>,
    sign: S,
    qd: S,
    qdd: S,
) -> (Motion<S>, Motion<S>) {
    let w = qd * sign;
    v.w[K] += w;
    a.w[K] += qdd * sign;
    a.w[A] += v.w[B] * w;
    a.w[B] -= v.w[A] * w;
    a.v[A] += v.v[B] * w;
    a.v[B] -= v.v[A] * w;
    (v, a)
}

/// `ic · (±e_K)` for a revolute joint about principal axis K (A = K+1, B = K+2 mod 3), `sign`
/// the axis's K component: n = ±Ī e_K, f = ∓h × e_K = ∓(h_B e_A − h_A e_B).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Description;
    use crate::scalar::Dual;
    use crate::spatial::{axis_angle, rpy, v3};

    /// Every (J, O) body against plain 3 × 3 products: each joint form, with each origin form,
    /// put in place of a joint of a loaded model.
    #[test]
    fn every_form_matches_plain_products() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mixed_joints.urdf");
        let d = Description::from_file(std::path::Path::new(path)).unwrap();
        let mut m = Model::new(&d).unwrap();
        let i = 2;
        let xf = Transform {
            rot: rpy(0.2, -0.6, 0.9),
            pos: v3(0.3, -0.1, 0.5),
        };
        let ic = Inertia::from_com(
            1.3,
            &v3(0.1, -0.2, 0.3),
            &M3::new(0.05, 0.004, -0.002, 0.004, 0.06, 0.003, -0.002, 0.003, 0.04),
        );
        let f = Force {
            n: v3(0.3, -1.2, 0.7),
            f: v3(2.0, 0.5, -0.4),
        };
        let close = |a: &M3<f64>, b: &M3<f64>| (a - b).norm() < 1e-14;
        let near = |a: &V3<f64>, b: &V3<f64>| (a - b).norm() < 1e-14;
        let joints = [
            (JointType::Revolute, v3(1.0, 0.0, 0.0), Some(0)),
            (JointType::Revolute, v3(0.0, -1.0, 0.0), Some(1)),
            (JointType::Revolute, v3(0.0, 0.0, 1.0), Some(2)),
            (JointType::Revolute, v3(0.0, 0.6, -0.8), None),
            (JointType::Prismatic, v3(0.0, 0.0, -1.0), None),
            (JointType::Prismatic, v3(0.48, 0.6, 0.64), None),
        ];
        let (quarter, half) = (std::f64::consts::FRAC_PI_2, std::f64::consts::PI);
        let origins = [
            ([0.7, 0.0, 0.0], 0),
            ([0.0, -1.1, 0.0], 1),
            ([0.0, 0.0, 0.9], 2),
            ([0.0, 0.0, half], 2),
            ([0.3, -0.4, 0.5], 3),
            ([0.0, 0.0, 0.0], 4),
            ([quarter, 0.0, 0.0], 5),
            ([-quarter, 0.0, 0.0], 5),
            ([0.0, quarter, 0.0], 6),
            ([0.0, 0.0, -quarter], 7),
        ];
        let offsets = [
            (v3(0.2, -0.3, 0.4), 3),
            (v3(0.3, 0.0, 0.0), 0),
            (v3(0.0, -0.2, 0.0), 1),
            (v3(0.0, 0.0, 0.5), 2),
            (V3::zeros(), 4),
        ];
        let mut cases = vec![];
        for j in joints {
            for o in origins {
                cases.extend(offsets.map(|p| (j, o, p)));
            }
        }
        for ((kind, axis, principal), (angles, origin), (pos, offset)) in cases {
            let x_tree = Transform {
                rot: rpy(angles[0], angles[1], angles[2]),
                pos,
            };
            let form = JointForm::of(kind, &axis, &x_tree);
            assert_eq!(form.principal_axis(), principal, "{kind:?} {axis:?}");
            assert_eq!(form.origin(), origin, "{angles:?}");
            assert_eq!(form.offset(), offset, "{pos:?}");
            (m.kind[i], m.axis[i], m.x_tree[i], m.form[i]) = (kind, axis, x_tree, form);
            let q = 0.83;
            let plain = x_tree.compose(&match kind {
                JointType::Revolute => Transform {
                    rot: axis_angle(&axis, q),
                    pos: V3::zeros(),
                },
                _ => Transform {
                    rot: M3::identity(),
                    pos: axis * q,
                },
            });
            let what = format!("{kind:?} about {axis:?}, origin rpy {angles:?} xyz {pos:?}");
            let x = m.joint_transform(i, q);
            assert!(
                close(&x.rot, &plain.rot) && near(&x.pos, &plain.pos),
                "{what}"
            );
            let sc = m.joint_sin_cos(i, q);
            let w = m.world_pose(&xf, i, q, sc);
            let want = xf.compose(&plain);
            assert!(
                close(&w.rot, &want.rot) && near(&w.pos, &want.pos),
                "{what}"
            );
            let v = Motion { w: f.n, v: f.f };
            let a = Motion {
                w: f.f * 0.4,
                v: f.n * -0.3,
            };
            let [gv, ga] = m.to_child(i, q, sc, &[v, a]);
            let (wv, wa) = (plain.motion_to_child(&v), plain.motion_to_child(&a));
            assert!(near(&gv.w, &wv.w) && near(&gv.v, &wv.v), "{what}");
            assert!(near(&ga.w, &wa.w) && near(&ga.v, &wa.v), "{what}");
            let (qd, qdd) = (0.7, -1.3);
            let (sv, sa) = m.joint_step(i, (v, a), qd, qdd);
            let vj = m.joint_motion(i, qd);
            let wv = v.add(&vj);
            let wa = a.add(&m.joint_motion(i, qdd)).add(&wv.cross_motion(&vj));
            assert!(near(&sv.w, &wv.w) && near(&sv.v, &wv.v), "{what}");
            assert!(near(&sa.w, &wa.w) && near(&sa.v, &wa.v), "{what}");
            let got = m.to_father(i, q, sc, &ic);
            let want = ic.to_parent(&plain);
            assert!(close(&got.i, &want.i) && near(&got.h, &want.h), "{what}");
            assert!((got.m - want.m).abs() < 1e-15, "{what}");
            let (power, up) = m.power_to_father(i, q, sc, &f);
            let want = plain.force_to_parent(&f);
            assert!(near(&up.n, &want.n) && near(&up.f, &want.f), "{what}");
            let s = m.joint_motion(i, 1.0);
            assert!((power - f.dot(&s)).abs() < 1e-15, "{what}");
            let (dii, momentum) = m.joint_momentum(i, &ic);
            let want = ic.mul_motion(&s);
            assert!(
                near(&momentum.n, &want.n) && near(&momentum.f, &want.f),
                "{what}"
            );
            assert!((dii - want.dot(&s)).abs() < 1e-15, "{what}");
        }
    }

    /// A seeded rpy angle keeps an origin's principal form only if it turns about that same
    /// axis (a tangent breaks exact zeros and ones).
    #[test]
    fn seeded_origins_keep_only_the_forms_they_do_not_break() {
        let origin = |angles: [Dual; 3]| {
            let r = rpy(angles[0], angles[1], angles[2]);
            let x = Transform {
                rot: r,
                pos: V3::zeros(),
            };
            JointForm::of(JointType::Revolute, &Vector3::z(), &x).origin()
        };
        let (zero, seeded) = (Dual::from_f64(0.0), Dual::seeded(0.0));
        let quarter = std::f64::consts::FRAC_PI_2;
        assert_eq!(origin([seeded, zero, zero]), 0);
        assert_eq!(origin([zero, zero, seeded]), 2);
        assert_eq!(origin([zero, zero, zero]), 4);
        assert_eq!(origin([Dual::from_f64(0.7), seeded, zero]), 3);
        assert_eq!(origin([Dual::from_f64(quarter), zero, zero]), 5);
        assert_eq!(origin([Dual::seeded(quarter), zero, zero]), 0);
        assert_eq!(origin([Dual::from_f64(quarter), seeded, zero]), 3);
    }
}
