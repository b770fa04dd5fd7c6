//! The geometric closure constraint of one loop joint and its time derivatives.
//!
//! The cut joint joins frame P (on one link) and frame C (on another); closed means they
//! coincide up to the joint's free motion. The residual is built from points and directions
//! fixed to the two links, so its derivatives follow from rigid-body kinematics alone:
//! ṗ = v₀ + ω×p, p̈ = a₀ + α×p + ω×ṗ for a point, u̇ = ω×u, ü = α×u + ω×u̇ for a direction
//! (spatial velocity (ω, v₀) and acceleration (α, a₀) in base coordinates). One evaluation with
//! the motion of joint j alone gives column j of the Jacobian; one with the links' velocities
//! and q̈ = 0 gives J̇q̇.

use nalgebra::DMatrix;

use crate::kinematics::Poses;
use crate::model::{LoopJoint, LoopKind};
use crate::scalar::Scalar;
use crate::spatial::{M3, Motion, Transform, V3};

/// A 3-vector and its first and second time derivatives.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Jet<S: Scalar> {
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

impl<S: Scalar> LoopJoint<S> {
    /// Number of residual rows: two for a planar loop (its independent ones), else three or
    /// six, some redundant (a revolute cut fixes five).
    pub(crate) fn rows(&self) -> usize {
        match (self.plane, self.kind) {
            (Some(_), _) => 2,
            (None, LoopKind::Spherical) => 3,
            (None, _) => 6,
        }
    }

    /// What every evaluation at one configuration shares: frames P and C at `poses`, and the
    /// free axis in base coordinates.
    #[inline]
    pub(crate) fn pose(&self, poses: &Poses<S>) -> LoopPose<S> {
        let (xp, xc) = (&poses.x_world[self.parent.0], &poses.x_world[self.child.0]);
        if let Some(pl) = &self.plane {
            // A planar loop's rows need the frames' origins and the plane, not their rotations.
            let at = |x: &Transform<S>, f: &Transform<S>| Transform {
                rot: M3::zeros(),
                pos: x.pos + x.rot * f.pos,
            };
            let r = &poses.x_world[pl.link].rot;
            return LoopPose {
                p: at(xp, &self.parent.1),
                c: at(xc, &self.child.1),
                axis_p: V3::zeros(),
                axis_c: V3::zeros(),
                plane: [r * pl.u[0], r * pl.u[1]],
            };
        }
        let p = xp.compose(&self.parent.1);
        let c = xc.compose(&self.child.1);
        LoopPose {
            axis_p: p.rot * self.axis,
            axis_c: c.rot * self.axis,
            plane: [V3::zeros(); 2],
            p,
            c,
        }
    }

    /// Residual jets, `rows()` of them in groups of three, at `pose`, for frames P and C riding
    /// on links with motions `(mp, ap)` and `(mc, ac)`. Without `SECOND`, the second
    /// derivatives are left zero (a Jacobian column needs only the first).
    #[inline]
    pub(crate) fn residual<const SECOND: bool>(
        &self,
        pose: &LoopPose<S>,
        mp: &Motion<S>,
        ap: &Motion<S>,
        mc: &Motion<S>,
        ac: &Motion<S>,
    ) -> [Jet<S>; 2] {
        let pp = Jet::point::<SECOND>(pose.p.pos, mp, ap);
        let pc = Jet::point::<SECOND>(pose.c.pos, mc, ac);
        let gap = pc.sub(&pp);
        if self.plane.is_some() {
            // Only the gap's in-plane components are rows.
            return [gap, gap];
        }
        // Frame axes in base coordinates are the rotations' columns.
        let all_axes = || {
            let e = |x: &Transform<S>, m, a, k: usize| {
                Jet::direction::<SECOND>(x.rot.column(k).into_owned(), m, a)
            };
            // ½ Σ e_Pk × e_Ck: zero when the frames are aligned, its rate is ω_C − ω_P there.
            let (p, c) = (&pose.p, &pose.c);
            let s = e(p, mp, ap, 0)
                .cross::<SECOND>(&e(c, mc, ac, 0))
                .add(&e(p, mp, ap, 1).cross::<SECOND>(&e(c, mc, ac, 1)))
                .add(&e(p, mp, ap, 2).cross::<SECOND>(&e(c, mc, ac, 2)));
            s.scale(S::from_f64(0.5))
        };
        let axis_p = || Jet::direction::<SECOND>(pose.axis_p, mp, ap);
        match self.kind {
            LoopKind::Revolute => {
                let axis_c = Jet::direction::<SECOND>(pose.axis_c, mc, ac);
                [gap, axis_p().cross::<SECOND>(&axis_c)]
            }
            LoopKind::Spherical => [gap, gap],
            LoopKind::Fixed => [gap, all_axes()],
            LoopKind::Prismatic => [gap.cross::<SECOND>(&axis_p()), all_axes()],
        }
    }

    /// Column `j` of the Jacobian: the residual's rate when joint `j` alone moves with unit
    /// velocity `s` (base coordinates), carrying frame P (`on_p`), frame C (`on_c`) or both.
    /// [`LoopJoint::residual`]'s first derivatives, without the jets of a frame at rest.
    #[inline]
    pub(crate) fn column(
        &self,
        pose: &LoopPose<S>,
        s: &Motion<S>,
        on_p: bool,
        on_c: bool,
    ) -> [Jet<S>; 2] {
        let zero = Motion::zero();
        if self.plane.is_some() {
            // The gap's rate: the point velocity of C minus that of P.
            let at = |p: &V3<S>| s.v + s.w.cross(p);
            let d = match (on_p, on_c) {
                (true, true) => s.w.cross(&(pose.c.pos - pose.p.pos)),
                (true, false) => -at(&pose.p.pos),
                _ => at(&pose.c.pos),
            };
            let gap = Jet {
                x: V3::zeros(),
                d,
                dd: V3::zeros(),
            };
            return [gap, gap];
        }
        let (mp, mc) = (if on_p { s } else { &zero }, if on_c { s } else { &zero });
        self.residual::<false>(pose, mp, &zero, mc, &zero)
    }
}

/// See [`LoopJoint::pose`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct LoopPose<S: Scalar> {
    p: Transform<S>,
    c: Transform<S>,
    axis_p: V3<S>,
    axis_c: V3<S>,
    /// A planar loop's in-plane directions in base coordinates (zero otherwise; a planar
    /// loop's `p` and `c` then carry no rotation).
    plane: [V3<S>; 2],
}

impl<S: Scalar> LoopPose<S> {
    pub(crate) fn zero() -> Self {
        LoopPose {
            p: Transform::identity(),
            c: Transform::identity(),
            axis_p: V3::zeros(),
            axis_c: V3::zeros(),
            plane: [V3::zeros(); 2],
        }
    }
}

/// Which part of a loop's residual jets to write: the residual, its rate (a Jacobian column)
/// or its second rate (J̇q̇).
#[derive(Clone, Copy)]
pub(crate) enum Part {
    Value,
    Rate,
    SecondRate,
}

/// Writes `part` of loop `l`'s residual jets into rows `row..row + l.rows()` of column `col` of
/// `m`: the one place residual jets become matrix rows.
#[inline]
pub(crate) fn write_rows<S: Scalar>(
    l: &LoopJoint<S>,
    pose: &LoopPose<S>,
    jets: &[Jet<S>; 2],
    part: Part,
    m: &mut DMatrix<S>,
    row: usize,
    col: usize,
) {
    let of = |jet: &Jet<S>| match part {
        Part::Value => jet.x,
        Part::Rate => jet.d,
        Part::SecondRate => jet.dd,
    };
    if l.plane.is_some() {
        let gap = of(&jets[0]);
        m[(row, col)] = pose.plane[0].dot(&gap);
        m[(row + 1, col)] = pose.plane[1].dot(&gap);
        return;
    }
    for (k, jet) in jets.iter().enumerate().take(l.rows() / 3) {
        let v = of(jet);
        for e in 0..3 {
            m[(row + 3 * k + e, col)] = v[e];
        }
    }
}
