//! ∂τ/∂q, ∂τ/∂q̇ and D = ∂τ/∂q̈ of the tree in closed form (the base-frame approach of
//! Carpentier & Mansard, "Analytical derivatives of rigid body dynamics algorithms", RSS 2018):
//! one pass out, one pass in, then a few 6-D dot products per (link, ancestor) pair.
//!
//! Everything is in base coordinates about the base origin, so a joint axis s_j is a constant
//! screw for everything outboard of j. Moving q_j turns the subtree of j about s_j: a quantity
//! fixed to that subtree changes by s_j × X, but velocities and accelerations only through their
//! part relative to j's father λ. For link i in the subtree of j that gives
//!   ∂v_i/∂q_j = s_j × v_i − u_j,                 u_j = s_j × v_λ
//!   ∂a_i/∂q_j = s_j × a_i − w_j − u_j × v_i,     w_j = s_j × a_λ − u_j × v_λ
//!   ∂v_i/∂q̇_j = s_j,   ∂a_i/∂q̇_j = 2 ṡ_j + s_j × v_i,   ṡ_j = v_λ × s_j
//! and, with f = I a + v ×* I v, B u := I (u × v) + u ×* (I v) + v ×* (I u) = İ u + u ×* (I v),
//!   ∂f_i/∂q_j = s_j ×* f_i − I_i w_j − B_i u_j,   ∂f_i/∂q̇_j = 2 I_i ṡ_j + B_i s_j.
//! Summed over a subtree, I, İ (again an inertia, of zero mass) and I v are composites (I^C,
//! İ^C, H^C), so with τ_i = s_i · F_i and the pairing's invariance (a × m)·f = −m·(a ×* f):
//!   j ancestor-or-self of i:  ∂τ_i/∂q_j = −(r_i · w_j + b_i · u_j),  ∂τ_i/∂q̇_j = r_i · 2ṡ_j + b_i · s_j
//!     with r_i = I^C_i s_i, b_i = İ^C_i s_i − s_i ×* H^C_i;
//!   i a strict ancestor of j: ∂τ_i/∂q_j = s_i · (s_j ×* F_j − I^C_j w_j − İ^C_j u_j − u_j ×* H^C_j),
//!     ∂τ_i/∂q̇_j = s_i · (2 I^C_j ṡ_j + İ^C_j s_j + s_j ×* H^C_j);
//!   D_ij = s_j · I^C_i s_i (the composite-rigid-body algorithm, for free).

use nalgebra::DMatrix;

use super::workspace::Workspace;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Inertia, M3, Motion, V3, skew};

/// The outputs of [`rnea_derivatives`], sized once for a model. Entries of links that are not
/// ancestor-related are zero and never written, so one value serves one model.
#[derive(Clone, Debug)]
pub struct RneaDerivatives<S: Scalar = f64> {
    /// τ itself (the RNEA), a by-product.
    pub tau: Vec<S>,
    /// ∂τ/∂q: column j is the derivative by q_j.
    pub dtau_dq: DMatrix<S>,
    /// ∂τ/∂q̇.
    pub dtau_dqd: DMatrix<S>,
    /// ∂τ/∂q̈ = D(q), both triangles.
    pub d: DMatrix<S>,
}

impl<S: Scalar> RneaDerivatives<S> {
    pub fn new(n: usize) -> Self {
        RneaDerivatives {
            tau: vec![S::zero(); n],
            dtau_dq: DMatrix::zeros(n, n),
            dtau_dqd: DMatrix::zeros(n, n),
            d: DMatrix::zeros(n, n),
        }
    }
}

/// İ of a body with base-frame inertia `i` moving with `v`: v ×* I − I v×, which is again of
/// the (m, h, Ī) form, with m = 0.
fn inertia_rate<S: Scalar>(i: &Inertia<S>, v: &Motion<S>) -> Inertia<S> {
    let (w, vo, h) = (&v.w, &v.v, &i.h);
    let wi = skew(w) * i.i;
    let two_vh = (vo.dot(h)) * S::from_f64(2.0);
    let i_dot =
        wi + wi.transpose() - (h * vo.transpose() + vo * h.transpose()) + M3::identity() * two_vh;
    Inertia {
        m: S::zero(),
        h: w.cross(h) + vo * i.m,
        i: i_dot,
    }
}

/// [`crate::dynamics::inertia_change_torques`] from what [`rnea_derivatives`] leaves in `ws`
/// instead of the RNEA's: the same torques, from the motion, poses and joint axes in base
/// coordinates (`dpi`, in link coordinates, is carried there first).
pub(crate) fn inertia_change_torques_in_base<S: Scalar>(
    model: &Model<S>,
    ws: &Workspace<S>,
    body: usize,
    dpi: &Inertia<S>,
    tau: &mut [S],
) {
    tau.fill(S::zero());
    let dpi = dpi.to_parent(&ws.poses.x_world[body]);
    let (v, a) = (&ws.v[body], &ws.a[body]);
    let f = dpi.mul_motion(a).add(&v.cross_force(&dpi.mul_motion(v)));
    let mut j = body;
    while j > 0 {
        tau[j - 1] = f.dot(&ws.s_world[j]);
        j = model.father[j];
    }
}

/// Fills `out` for the state (q, q̇, q̈) and gravity `g` (base coordinates).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub fn rnea_derivatives<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
    out: &mut RneaDerivatives<S>,
) {
    let n = model.n();
    let two = S::from_f64(2.0);
    ws.set_base_motion(g);
    for i in 1..=n {
        let f = model.father[i];
        ws.poses.x_world[i] = model.world_pose(
            &ws.poses.x_world[f],
            i,
            q[i - 1],
            model.joint_sin_cos(i, q[i - 1]),
        );
        let s = model.world_axis(i, &ws.poses.x_world[i]);
        let (vf, af) = (ws.v[f], ws.a[f]);
        let sd = vf.cross_motion(&s);
        let u = s.cross_motion(&vf);
        ws.s_world[i] = s;
        ws.s_dot[i] = sd;
        ws.u[i] = u;
        ws.w[i] = s.cross_motion(&af).sub(&u.cross_motion(&vf));
        let v = vf.add(&s.scale(qd[i - 1]));
        ws.v[i] = v;
        ws.a[i] = af.add(&s.scale(qdd[i - 1])).add(&sd.scale(qd[i - 1]));
        let inertia = model.inertia[i].to_parent(&ws.poses.x_world[i]);
        let h = inertia.mul_motion(&v);
        ws.f[i] = inertia.mul_motion(&ws.a[i]).add(&v.cross_force(&h));
        ws.h[i] = h;
        ws.i_dot[i] = inertia_rate(&inertia, &v);
        ws.ic[i] = inertia;
    }
    for i in (1..=n).rev() {
        // Link i's composites are complete: every descendant has a higher number.
        let (s, ic, id, hc, fc) = (ws.s_world[i], ws.ic[i], ws.i_dot[i], ws.h[i], ws.f[i]);
        out.tau[i - 1] = fc.dot(&s);
        let r = ic.mul_motion(&s);
        let b = id.mul_motion(&s).sub(&s.cross_force(&hc));
        let (u, w, sd2) = (ws.u[i], ws.w[i], ws.s_dot[i].scale(two));
        let gq = s
            .cross_force(&fc)
            .sub(&ic.mul_motion(&w))
            .sub(&id.mul_motion(&u))
            .sub(&u.cross_force(&hc));
        let gv = ic
            .mul_motion(&sd2)
            .add(&id.mul_motion(&s))
            .add(&s.cross_force(&hc));
        let mut j = i;
        loop {
            let (sj, uj, wj, sdj) = (ws.s_world[j], ws.u[j], ws.w[j], ws.s_dot[j]);
            out.dtau_dq[(i - 1, j - 1)] = -(r.dot(&wj) + b.dot(&uj));
            out.dtau_dqd[(i - 1, j - 1)] = r.dot(&sdj) * two + b.dot(&sj);
            let dij = r.dot(&sj);
            out.d[(i - 1, j - 1)] = dij;
            if j != i {
                out.dtau_dq[(j - 1, i - 1)] = gq.dot(&sj);
                out.dtau_dqd[(j - 1, i - 1)] = gv.dot(&sj);
                out.d[(j - 1, i - 1)] = dij;
            }
            j = model.father[j];
            if j == 0 {
                break;
            }
        }
        let f = model.father[i];
        if f > 0 {
            ws.ic[f] = ws.ic[f].add(&ic);
            ws.i_dot[f] = ws.i_dot[f].add(&id);
            ws.h[f] = ws.h[f].add(&hc);
            ws.f[f] = ws.f[f].add(&fc);
        }
    }
}
