//! Spatial (6-D) vector algebra in the 3+3 form of Featherstone, *Rigid Body Dynamics
//! Algorithms*, ch. 2: a motion is (ω, v) with v the velocity of the point at the frame origin,
//! a force is (n, f) with n the moment about the frame origin. Keeping the two 3-vectors apart
//! (instead of 6×6 matrices) is what makes the recursive algorithms cheap.

use nalgebra::{Matrix3, Vector3};

use crate::scalar::Scalar;

pub type V3<S> = Vector3<S>;
pub type M3<S> = Matrix3<S>;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<S: Scalar> {
    pub w: V3<S>,
    pub v: V3<S>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<S: Scalar> {
    pub n: V3<S>,
    pub f: V3<S>,
}

#[cfg(test)]
pub fn v3<S: Scalar>(x: f64, y: f64, z: f64) -> V3<S> {
    V3::new(S::from_f64(x), S::from_f64(y), S::from_f64(z))
}

#[inline]
pub fn lift3<S: Scalar>(x: &Vector3<f64>) -> V3<S> {
    x.map(S::from_f64)
}

impl<S: Scalar> Motion<S> {
    #[inline]
    pub fn zero() -> Self {
        Motion {
            w: V3::zeros(),
            v: V3::zeros(),
        }
    }
    #[inline]
    pub fn scale(&self, k: S) -> Self {
        Motion {
            w: self.w * k,
            v: self.v * k,
        }
    }
    #[inline]
    pub fn add(&self, o: &Self) -> Self {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
    #[inline]
    pub fn sub(&self, o: &Self) -> Self {
        Motion {
            w: self.w - o.w,
            v: self.v - o.v,
        }
    }
    /// Motion cross product `self ×m o` (the derivative of `o` carried by velocity `self`).
    #[inline]
    pub fn cross_motion(&self, o: &Motion<S>) -> Motion<S> {
        Motion {
            w: self.w.cross(&o.w),
            v: self.w.cross(&o.v) + self.v.cross(&o.w),
        }
    }
    /// Force cross product `self ×f f`.
    #[inline]
    pub fn cross_force(&self, f: &Force<S>) -> Force<S> {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }
}

impl<S: Scalar> Force<S> {
    #[inline]
    pub fn zero() -> Self {
        Force {
            n: V3::zeros(),
            f: V3::zeros(),
        }
    }
    #[inline]
    pub fn add(&self, o: &Self) -> Self {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
    #[inline]
    pub fn sub(&self, o: &Self) -> Self {
        Force {
            n: self.n - o.n,
            f: self.f - o.f,
        }
    }
    /// The power pairing ⟨m, f⟩ (a joint torque is ⟨S, f⟩).
    #[inline]
    pub fn dot(&self, m: &Motion<S>) -> S {
        self.n.dot(&m.w) + self.f.dot(&m.v)
    }
}

/// What a frame change carries: an inertia or a force, turned and moved in closed form, so
/// that one joint crossing (`Model::to_father`) serves both.
pub trait Turn<S: Scalar>: Copy {
    /// The same quantity about the same point, in axes turned by `r`.
    fn rotated(&self, r: &M3<S>) -> Self;
    /// [`Turn::rotated`] for a rotation about principal axis K (A = K+1, B = K+2 mod 3) by the
    /// angle of cosine `c` and sine `s`.
    fn rotated_about<const A: usize, const B: usize, const K: usize>(&self, c: S, s: S) -> Self;
    /// [`Turn::rotated_about`] by a quarter turn, cosine 0 and sine `s` = ±1: entries only move
    /// and change sign.
    fn quarter_about<const A: usize, const B: usize, const K: usize>(&self, s: S) -> Self;
    /// The same quantity about a new origin from which the current one is at `p` (same axes).
    fn translated(&self, p: &V3<S>) -> Self;
    /// [`Turn::translated`] for `p` = d e_K (A = K+1, B = K+2 mod 3).
    fn translated_along<const A: usize, const B: usize, const K: usize>(&self, d: S) -> Self;
}

/// `v` turned about principal axis K (A = K+1, B = K+2 mod 3) by the angle of cosine `c` and
/// sine `s`: what [`Turn::rotated_about`] does to each 3-vector of a quantity.
#[inline(always)]
fn turned_about<S: Scalar, const A: usize, const B: usize>(v: &V3<S>, c: S, s: S) -> V3<S> {
    let mut out = *v;
    out[A] = v[A] * c - v[B] * s;
    out[B] = v[A] * s + v[B] * c;
    out
}

/// [`turned_about`] by a quarter turn of sine `s` = ±1.
#[inline(always)]
fn quartered<S: Scalar, const A: usize, const B: usize>(v: &V3<S>, s: S) -> V3<S> {
    let mut out = *v;
    out[A] = -(v[B] * s);
    out[B] = v[A] * s;
    out
}

impl<S: Scalar> Turn<S> for Force<S> {
    #[inline(always)]
    fn rotated(&self, r: &M3<S>) -> Force<S> {
        Force {
            n: r * self.n,
            f: r * self.f,
        }
    }

    #[inline(always)]
    fn rotated_about<const A: usize, const B: usize, const K: usize>(&self, c: S, s: S) -> Self {
        let turn = |v: &V3<S>| turned_about::<S, A, B>(v, c, s);
        Force {
            n: turn(&self.n),
            f: turn(&self.f),
        }
    }

    #[inline(always)]
    fn quarter_about<const A: usize, const B: usize, const K: usize>(&self, s: S) -> Self {
        let turn = |v: &V3<S>| quartered::<S, A, B>(v, s);
        Force {
            n: turn(&self.n),
            f: turn(&self.f),
        }
    }

    /// n' = n + p × f.
    #[inline(always)]
    fn translated(&self, p: &V3<S>) -> Force<S> {
        Force {
            n: self.n + p.cross(&self.f),
            f: self.f,
        }
    }

    /// d e_K × f = d (f_A e_B − f_B e_A).
    #[inline(always)]
    fn translated_along<const A: usize, const B: usize, const K: usize>(&self, d: S) -> Self {
        let mut out = *self;
        out.n[A] = self.n[A] - d * self.f[B];
        out.n[B] = self.n[B] + d * self.f[A];
        out
    }
}

impl<S: Scalar> Turn<S> for Motion<S> {
    #[inline(always)]
    fn rotated(&self, r: &M3<S>) -> Motion<S> {
        Motion {
            w: r * self.w,
            v: r * self.v,
        }
    }

    #[inline(always)]
    fn rotated_about<const A: usize, const B: usize, const K: usize>(&self, c: S, s: S) -> Self {
        let turn = |v: &V3<S>| turned_about::<S, A, B>(v, c, s);
        Motion {
            w: turn(&self.w),
            v: turn(&self.v),
        }
    }

    #[inline(always)]
    fn quarter_about<const A: usize, const B: usize, const K: usize>(&self, s: S) -> Self {
        let turn = |v: &V3<S>| quartered::<S, A, B>(v, s);
        Motion {
            w: turn(&self.w),
            v: turn(&self.v),
        }
    }

    /// v' = v + p × ω: the velocity of the point at the new origin.
    #[inline(always)]
    fn translated(&self, p: &V3<S>) -> Motion<S> {
        Motion {
            w: self.w,
            v: self.v + p.cross(&self.w),
        }
    }

    /// d e_K × ω = d (ω_A e_B − ω_B e_A).
    #[inline(always)]
    fn translated_along<const A: usize, const B: usize, const K: usize>(&self, d: S) -> Self {
        let mut out = *self;
        out.v[A] = self.v[A] - d * self.w[B];
        out.v[B] = self.v[B] + d * self.w[A];
        out
    }
}

/// Two quantities crossing the same joint together (a link's velocity and acceleration): one
/// dispatch on the joint's form for both.
impl<S: Scalar, T: Turn<S>> Turn<S> for [T; 2] {
    #[inline(always)]
    fn rotated(&self, r: &M3<S>) -> Self {
        [self[0].rotated(r), self[1].rotated(r)]
    }
    #[inline(always)]
    fn rotated_about<const A: usize, const B: usize, const K: usize>(&self, c: S, s: S) -> Self {
        [
            self[0].rotated_about::<A, B, K>(c, s),
            self[1].rotated_about::<A, B, K>(c, s),
        ]
    }
    #[inline(always)]
    fn quarter_about<const A: usize, const B: usize, const K: usize>(&self, s: S) -> Self {
        [
            self[0].quarter_about::<A, B, K>(s),
            self[1].quarter_about::<A, B, K>(s),
        ]
    }
    #[inline(always)]
    fn translated(&self, p: &V3<S>) -> Self {
        [self[0].translated(p), self[1].translated(p)]
    }
    #[inline(always)]
    fn translated_along<const A: usize, const B: usize, const K: usize>(&self, d: S) -> Self {
        [
            self[0].translated_along::<A, B, K>(d),
            self[1].translated_along::<A, B, K>(d),
        ]
    }
}

/// The pose of a child frame in its parent: `rot` has the child's axes as columns (in parent
/// coordinates) and `pos` is the child's origin in parent coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform<S: Scalar> {
    pub rot: M3<S>,
    pub pos: V3<S>,
}

impl<S: Scalar> Transform<S> {
    #[inline]
    pub fn identity() -> Self {
        Transform {
            rot: M3::identity(),
            pos: V3::zeros(),
        }
    }
    /// `self ∘ child`: the pose of a grandchild frame, given its pose in this frame's child.
    #[inline(always)]
    pub fn compose(&self, child: &Transform<S>) -> Transform<S> {
        Transform {
            rot: self.rot * child.rot,
            pos: self.pos + self.rot * child.pos,
        }
    }
    #[inline]
    pub fn apply_point(&self, p: &V3<S>) -> V3<S> {
        self.rot * p + self.pos
    }
    /// A parent-coordinates motion expressed in the child frame.
    #[inline]
    pub fn motion_to_child(&self, m: &Motion<S>) -> Motion<S> {
        let rt = self.rot.transpose();
        Motion {
            w: rt * m.w,
            v: rt * (m.v + m.w.cross(&self.pos)),
        }
    }
    /// A child-coordinates motion expressed in the parent frame.
    #[cfg(test)]
    pub fn motion_to_parent(&self, m: &Motion<S>) -> Motion<S> {
        let w = self.rot * m.w;
        Motion {
            w,
            v: self.rot * m.v + self.pos.cross(&w),
        }
    }
    /// A child-coordinates force expressed in the parent frame.
    #[inline]
    pub fn force_to_parent(&self, f: &Force<S>) -> Force<S> {
        let ff = self.rot * f.f;
        Force {
            n: self.rot * f.n + self.pos.cross(&ff),
            f: ff,
        }
    }
}

/// Rigid-body inertia about a frame's origin: mass `m`, first moment `h = m·c` and rotational
/// inertia `i` about the origin (not the centre of mass), the form in which the dynamics are
/// linear in the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<S: Scalar> {
    pub m: S,
    pub h: V3<S>,
    pub i: M3<S>,
}

/// Number of inertial parameters of one body, in the order of [`Inertia::to_params`].
pub const N_INERTIAL: usize = 10;

impl<S: Scalar> Inertia<S> {
    #[inline]
    pub fn zero() -> Self {
        Inertia {
            m: S::zero(),
            h: V3::zeros(),
            i: M3::zeros(),
        }
    }

    /// A body of mass `m` with its centre of mass at `c` and inertia `i_com` about the centre of
    /// mass (axes of this frame): the parallel-axis theorem moves it to the origin.
    #[inline]
    pub fn from_com(m: S, c: &V3<S>, i_com: &M3<S>) -> Self {
        let h = c * m;
        let i = i_com + (M3::identity() * c.dot(c) - c * c.transpose()) * m;
        Inertia { m, h, i }
    }

    #[inline]
    pub fn add(&self, o: &Self) -> Self {
        Inertia {
            m: self.m + o.m,
            h: self.h + o.h,
            i: self.i + o.i,
        }
    }

    /// `I·v`, the momentum of a body moving with `v`.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion<S>) -> Force<S> {
        Force {
            n: self.i * v.w + self.h.cross(&v.v),
            f: v.v * self.m - self.h.cross(&v.w),
        }
    }

    /// This inertia (given in a child frame) expressed in the parent frame of `x`.
    #[inline(always)]
    pub fn to_parent(self, x: &Transform<S>) -> Inertia<S> {
        self.rotated(&x.rot).translated(&x.pos)
    }

    /// `[m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz]`, the body's block of the regressor.
    #[inline]
    pub fn to_params(self) -> [S; N_INERTIAL] {
        let i = &self.i;
        [
            self.m,
            self.h.x,
            self.h.y,
            self.h.z,
            i[(0, 0)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 1)],
            i[(1, 2)],
            i[(2, 2)],
        ]
    }

    #[inline]
    pub fn from_params(p: &[S; N_INERTIAL]) -> Self {
        let i = M3::new(p[4], p[5], p[6], p[5], p[7], p[8], p[6], p[8], p[9]);
        Inertia {
            m: p[0],
            h: V3::new(p[1], p[2], p[3]),
            i,
        }
    }
}

impl<S: Scalar> Turn<S> for Inertia<S> {
    /// R Ī Rᵀ, R h: only the six distinct entries of the symmetric result are computed.
    #[inline(always)]
    fn rotated(&self, r: &M3<S>) -> Inertia<S> {
        let ri = r * self.i;
        let e = |a: usize, b: usize| {
            ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)]
        };
        let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
        Inertia {
            m: self.m,
            h: r * self.h,
            i: M3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// The (A, B) block turns by the double angle, the (A|B, K) entries by the angle, and the
    /// K K entry stays.
    #[inline(always)]
    fn rotated_about<const A: usize, const B: usize, const K: usize>(&self, c: S, s: S) -> Self {
        let (a, b, k) = (A, B, K);
        let i = &self.i;
        let (c2, s2) = (c * c - s * s, (c * s) * 2.0);
        let mean = (i[(a, a)] + i[(b, b)]) * 0.5;
        let half = (i[(a, a)] - i[(b, b)]) * 0.5;
        let iab = i[(a, b)];
        let turn = half * c2 - iab * s2;
        let mut out = *self;
        out.i[(a, a)] = mean + turn;
        out.i[(b, b)] = mean - turn;
        let ab = half * s2 + iab * c2;
        out.i[(a, b)] = ab;
        out.i[(b, a)] = ab;
        let (ak, bk) = (i[(a, k)], i[(b, k)]);
        let (ak, bk) = (ak * c - bk * s, ak * s + bk * c);
        out.i[(a, k)] = ak;
        out.i[(k, a)] = ak;
        out.i[(b, k)] = bk;
        out.i[(k, b)] = bk;
        let (ha, hb) = (self.h[a], self.h[b]);
        out.h[a] = ha * c - hb * s;
        out.h[b] = ha * s + hb * c;
        out
    }

    /// The A A and B B entries swap, A B changes sign.
    #[inline(always)]
    fn quarter_about<const A: usize, const B: usize, const K: usize>(&self, s: S) -> Self {
        let (a, b, k) = (A, B, K);
        let i = &self.i;
        let mut out = *self;
        out.i[(a, a)] = i[(b, b)];
        out.i[(b, b)] = i[(a, a)];
        out.i[(a, b)] = -i[(a, b)];
        out.i[(b, a)] = -i[(a, b)];
        let (ak, bk) = (-(i[(b, k)] * s), i[(a, k)] * s);
        out.i[(a, k)] = ak;
        out.i[(k, a)] = ak;
        out.i[(b, k)] = bk;
        out.i[(k, b)] = bk;
        out.h[a] = -(self.h[b] * s);
        out.h[b] = self.h[a] * s;
        out
    }

    /// Ī' = Ī + m(|p|²1 − ppᵀ) + 2(p·h)1 − p hᵀ − h pᵀ: entry (r, c) adds k δ_rc − p_r g_c −
    /// h_r p_c with g = m p + h, k = m|p|² + 2 p·h.
    #[inline(always)]
    fn translated(&self, p: &V3<S>) -> Inertia<S> {
        let (h, m) = (&self.h, self.m);
        let g = p * m + h;
        let k = (p.dot(p) * m) + p.dot(h) * 2.0;
        let e = |a: usize, b: usize| {
            let shift = -(p[a] * g[b]) - h[a] * p[b];
            self.i[(a, b)] + if a == b { shift + k } else { shift }
        };
        let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
        Inertia {
            m,
            h: h + p * m,
            i: M3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// [`Turn::translated`]'s entries for p = d e_K: k = d(m d + 2 h_K) on the A A and B B
    /// entries, −d h_A and −d h_B on K A and K B; K K and A B stay.
    #[inline(always)]
    fn translated_along<const A: usize, const B: usize, const K: usize>(&self, d: S) -> Self {
        let (a, b, k) = (A, B, K);
        let h = &self.h;
        let kk = d * (self.m * d + h[k] * 2.0);
        let mut out = *self;
        out.i[(a, a)] = self.i[(a, a)] + kk;
        out.i[(b, b)] = self.i[(b, b)] + kk;
        let (ka, kb) = (self.i[(k, a)] - d * h[a], self.i[(k, b)] - d * h[b]);
        out.i[(k, a)] = ka;
        out.i[(a, k)] = ka;
        out.i[(k, b)] = kb;
        out.i[(b, k)] = kb;
        out.h[k] = h[k] + self.m * d;
        out
    }
}

/// URDF's roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll). A sine or cosine within 1e-15 of 0
/// or ±1 is made exact: a quarter turn can only be written to 17 digits (cos 1.5707963267948966
/// = 6e-17), and exact entries let the joint crossings recognise the signed permutation it
/// stands for (`JointForm`).
#[inline]
pub fn rpy<S: Scalar>(r: S, p: S, y: S) -> M3<S> {
    let sc = |x: S| (snapped(x.sin()), snapped(x.cos()));
    let ((sr, cr), (sp, cp), (sy, cy)) = (sc(r), sc(p), sc(y));
    M3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

fn snapped<S: Scalar>(x: S) -> S {
    let v = x.re();
    if x.tangent() != 0.0 {
        x
    } else if v.abs() < 1e-15 {
        S::zero()
    } else if (v.abs() - 1.0).abs() < 1e-15 {
        S::from_f64(v.signum())
    } else {
        x
    }
}

#[inline]
pub fn skew<S: Scalar>(a: &V3<S>) -> M3<S> {
    let z = S::zero();
    M3::new(z, -a.z, a.y, a.z, z, -a.x, -a.y, a.x, z)
}

/// Rotation by angle `q` about the unit vector `axis` (Rodrigues: c·1 + s·[a×] + (1 − c)·aaᵀ).
#[cfg(test)]
pub fn axis_angle<S: Scalar>(axis: &V3<S>, q: S) -> M3<S> {
    let (s, c) = q.sin_cos();
    rodrigues(axis, s, c)
}

/// Rotation about the unit vector `axis` by the angle of sine `s` and cosine `c` (Rodrigues).
#[inline]
pub fn rodrigues<S: Scalar>(axis: &V3<S>, s: S, c: S) -> M3<S> {
    M3::identity() * c + skew(axis) * s + axis * axis.transpose() * (S::one() - c)
}

/// `r · R` for R the rotation about principal axis K (A = K+1, B = K+2 mod 3) of cosine `c` and
/// sine `s`: only two columns of `r` change.
#[inline(always)]
pub fn turn_columns_of<S: Scalar, const A: usize, const B: usize>(r: &M3<S>, c: S, s: S) -> M3<S> {
    let (a, b) = (A, B);
    let mut out = *r;
    for row in 0..3 {
        let (ra, rb) = (r[(row, a)], r[(row, b)]);
        out[(row, a)] = ra * c + rb * s;
        out[(row, b)] = rb * c - ra * s;
    }
    out
}

/// [`turn_columns_of`] for a quarter turn, cosine 0 and sine `s` = ±1.
#[inline(always)]
pub fn quarter_columns_of<S: Scalar, const A: usize, const B: usize>(r: &M3<S>, s: S) -> M3<S> {
    let mut out = *r;
    for row in 0..3 {
        out[(row, A)] = r[(row, B)] * s;
        out[(row, B)] = -(r[(row, A)] * s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_transport_matches_point_masses() {
        // Two point masses: transport the sum, then compare with the sum built directly.
        let x = Transform {
            rot: rpy(0.3, -0.7, 1.1),
            pos: v3(0.4, -0.2, 0.9),
        };
        let pts = [(1.5, v3(0.1, 0.2, -0.3)), (0.7, v3(-0.5, 0.4, 0.2))];
        let child = pts.iter().fold(Inertia::zero(), |acc, (m, c)| {
            acc.add(&Inertia::from_com(*m, c, &M3::zeros()))
        });
        let direct = pts.iter().fold(Inertia::zero(), |acc, (m, c)| {
            acc.add(&Inertia::from_com(*m, &x.apply_point(c), &M3::zeros()))
        });
        let moved = child.to_parent(&x);
        assert!((moved.i - direct.i).norm() < 1e-13);
        assert!((moved.h - direct.h).norm() < 1e-13);
    }

    #[test]
    fn transforms_preserve_power() {
        let x = Transform {
            rot: rpy(0.2, 0.5, -0.4),
            pos: v3(1.0, 2.0, -0.5),
        };
        let m = Motion {
            w: v3(0.3, -1.0, 0.2),
            v: v3(0.5, 0.1, -0.7),
        };
        let f = Force {
            n: v3(1.0, 0.4, -0.2),
            f: v3(-0.3, 0.8, 0.6),
        };
        // ⟨X m, X* f⟩ with the child-side force and the child-side motion.
        let m_child = x.motion_to_child(&m);
        let p_child = f.dot(&m_child);
        let p_parent = x.force_to_parent(&f).dot(&m);
        assert!((p_child - p_parent).abs() < 1e-13);
        let back = x.motion_to_parent(&m_child);
        assert!((back.w - m.w).norm() < 1e-14 && (back.v - m.v).norm() < 1e-14);
    }
}
