//! Recursive Newton–Euler inverse dynamics of the tree (Featherstone's `ID.m`): one pass out
//! for velocities and accelerations, one pass in for forces. Gravity enters as an upward
//! acceleration of the base.

use super::workspace::{Workspace, motion_at_poses};
use crate::kinematics::forward_kinematics;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::V3;

/// τ = D(q) q̈ + C(q, q̇) + G(q) of the tree for gravity `g` (base coordinates).
pub fn rnea<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
    tau: &mut [S],
) {
    forward_kinematics(model, &mut ws.poses, q);
    rnea_at_poses(model, ws, qd, qdd, g, tau);
}

/// [`rnea`] with the poses of its `q` already in `ws` (as [`crate::closure::solve`] leaves them).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub(crate) fn rnea_at_poses<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
    tau: &mut [S],
) {
    motion_at_poses(model, ws, qd, qdd, g);
    let n = model.n();
    for i in 1..=n {
        let inertia = &model.inertia[i];
        ws.f[i] = inertia
            .mul_motion(&ws.a[i])
            .add(&ws.v[i].cross_force(&inertia.mul_motion(&ws.v[i])));
    }
    for i in (1..=n).rev() {
        let f = model.father[i];
        if f > 0 {
            let (q, sc) = ws.poses.joint[i];
            let (power, up) = model.power_to_father(i, q, sc, &ws.f[i]);
            tau[i - 1] = power;
            ws.f[f] = ws.f[f].add(&up);
        } else {
            tau[i - 1] = model.joint_power(i, &ws.f[i]);
        }
    }
}

/// The paper's eq. 2 terms C(q, q̇) (no gravity) and G(q), each by one RNEA.
pub fn bias_and_gravity<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    c: &mut [S],
    gv: &mut [S],
) {
    let n = model.n();
    let zero = vec![S::zero(); n];
    rnea(model, ws, q, qd, &zero, &V3::zeros(), c);
    rnea(model, ws, q, &zero, &zero, &model.gravity, gv);
}
