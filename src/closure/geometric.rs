//! The geometric closure constraint of one loop joint and its time derivatives.
//!
//! The cut joint joins frame P (on one link) and frame C (on another); closed means they
//! coincide up to the joint's free motion. The residual is built from points and directions
//! fixed to the two links, so its derivatives follow from rigid-body kinematics alone:
//! ṗ = v₀ + ω×p, p̈ = a₀ + α×p + ω×ṗ for a point, u̇ = ω×u, ü = α×u + ω×u̇ for a direction
//! (spatial velocity (ω, v₀) and acceleration (α, a₀) in base coordinates). One evaluation with
//! the motion of joint j alone gives column j of the Jacobian; one with the links' velocities
//! and q̈ = 0 gives J̇q̇.

use crate::model::annotation::LoopKind;
use crate::scalar::Scalar;
use crate::spatial::{Motion, Transform, V3};

#[derive(Clone, Debug)]
pub struct LoopModel<S: Scalar> {
    pub name: String,
    pub kind: LoopKind,
    /// Numbered link carrying frame P, and P's pose in that link's frame.
    pub parent: (usize, Transform<S>),
    pub child: (usize, Transform<S>),
    /// The free direction (revolute, prismatic), in frame P.
    pub axis: V3<S>,
}

/// A 3-vector and its first and second time derivatives.
#[derive(Clone, Copy, Debug)]
pub struct Jet<S: Scalar> {
    pub x: V3<S>,
    pub d: V3<S>,
    pub dd: V3<S>,
}

impl<S: Scalar> Jet<S> {
    fn point<const SECOND: bool>(p: V3<S>, m: &Motion<S>, a: &Motion<S>) -> Self {
        let d = m.v + m.w.cross(&p);
        Jet {
            x: p,
            d,
            dd: if SECOND {
                a.v + a.w.cross(&p) + m.w.cross(&d)
            } else {
                V3::zeros()
            },
        }
    }
    fn direction<const SECOND: bool>(u: V3<S>, m: &Motion<S>, a: &Motion<S>) -> Self {
        let d = m.w.cross(&u);
        Jet {
            x: u,
            d,
            dd: if SECOND {
                a.w.cross(&u) + m.w.cross(&d)
            } else {
                V3::zeros()
            },
        }
    }
    fn sub(&self, o: &Self) -> Self {
        Jet {
            x: self.x - o.x,
            d: self.d - o.d,
            dd: self.dd - o.dd,
        }
    }
    fn add(&self, o: &Self) -> Self {
        Jet {
            x: self.x + o.x,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
    fn cross<const SECOND: bool>(&self, o: &Self) -> Self {
        let two = S::from_f64(2.0);
        Jet {
            x: self.x.cross(&o.x),
            d: self.d.cross(&o.x) + self.x.cross(&o.d),
            dd: if SECOND {
                self.dd.cross(&o.x) + self.d.cross(&o.d) * two + self.x.cross(&o.dd)
            } else {
                V3::zeros()
            },
        }
    }
    fn scale(&self, k: S) -> Self {
        Jet {
            x: self.x * k,
            d: self.d * k,
            dd: self.dd * k,
        }
    }
}

impl<S: Scalar> LoopModel<S> {
    /// Number of residual rows (some are redundant: a revolute loop fixes 5, a planar loop 2).
    pub fn rows(&self) -> usize {
        match self.kind {
            LoopKind::Spherical => 3,
            _ => 6,
        }
    }

    /// Residual jets, `rows()` of them in groups of three, for frames P and C at base poses
    /// `xp`, `xc` (already including the loop-frame offsets) riding on links with motions
    /// `(mp, ap)` and `(mc, ac)`. Without `SECOND`, the second derivatives are left zero (a
    /// Jacobian column needs only the first).
    #[inline]
    pub fn residual<const SECOND: bool>(
        &self,
        xp: &Transform<S>,
        xc: &Transform<S>,
        mp: &Motion<S>,
        ap: &Motion<S>,
        mc: &Motion<S>,
        ac: &Motion<S>,
    ) -> [Jet<S>; 2] {
        let pp = Jet::point::<SECOND>(xp.pos, mp, ap);
        let pc = Jet::point::<SECOND>(xc.pos, mc, ac);
        let dir_p = |u: V3<S>| Jet::direction::<SECOND>(xp.rot * u, mp, ap);
        let dir_c = |u: V3<S>| Jet::direction::<SECOND>(xc.rot * u, mc, ac);
        let gap = pc.sub(&pp);
        let half = S::from_f64(0.5);
        let all_axes = || {
            let e = |k: usize| {
                let mut u = V3::zeros();
                u[k] = S::one();
                u
            };
            // ½ Σ e_Pk × e_Ck: zero when the frames are aligned, its rate is ω_C − ω_P there.
            let s = dir_p(e(0))
                .cross::<SECOND>(&dir_c(e(0)))
                .add(&dir_p(e(1)).cross::<SECOND>(&dir_c(e(1))))
                .add(&dir_p(e(2)).cross::<SECOND>(&dir_c(e(2))));
            s.scale(half)
        };
        match self.kind {
            LoopKind::Revolute => [gap, dir_p(self.axis).cross::<SECOND>(&dir_c(self.axis))],
            LoopKind::Spherical => [gap, gap],
            LoopKind::Fixed => [gap, all_axes()],
            LoopKind::Prismatic => [gap.cross::<SECOND>(&dir_p(self.axis)), all_axes()],
        }
    }
}
