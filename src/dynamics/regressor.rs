//! The joint-torque regressor Y(q, q̇, q̈): τ = Y π, with π the inertial parameters of every link
//! (ten per link, [`crate::spatial::Inertia::to_params`] order, link frame, about its origin).
//! The tree dynamics are linear in π, which makes inertial sensitivities exact.

use nalgebra::DMatrix;

use super::workspace::{Workspace, forward_motion, joint_motion};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, N_INERTIAL, V3};

/// Fills `y` (n × 10n; columns `10(i−1)..10i` belong to link `i`).
pub fn regressor<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    g: &V3<S>,
    y: &mut DMatrix<S>,
) {
    forward_motion(model, ws, q, qd, qdd, g);
    let n = model.n();
    y.fill(S::zero());
    for i in 1..=n {
        // The force of link i is linear in its ten parameters: evaluate it on each unit inertia,
        // then carry each column to every joint that supports link i.
        for k in 0..N_INERTIAL {
            let mut unit = [S::zero(); N_INERTIAL];
            unit[k] = S::one();
            let inertia = Inertia::from_params(&unit);
            let mut force: Force<S> = inertia
                .mul_motion(&ws.a[i])
                .add(&ws.v[i].cross_force(&inertia.mul_motion(&ws.v[i])));
            let col = N_INERTIAL * (i - 1) + k;
            let mut j = i;
            loop {
                y[(j - 1, col)] = force.dot(&joint_motion(model, j, S::one()));
                if model.father[j] == 0 {
                    break;
                }
                force = ws.x_up[j].force_to_parent(&force);
                j = model.father[j];
            }
        }
    }
}
