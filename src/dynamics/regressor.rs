//! The joint-torque regressor Y(q, q̇, q̈): τ = Y π, with π the inertial parameters of every link
//! (ten per link, [`crate::spatial::Inertia::to_params`] order, link frame, about its origin).
//! The tree dynamics are linear in π, which makes inertial sensitivities exact.

use nalgebra::DMatrix;

use super::workspace::{Workspace, forward_kinematics, joint_motion};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion, N_INERTIAL, V3};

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
    forward_kinematics(model, ws, q);
    let n = model.n();
    y.fill(S::zero());
    ws.v[0] = Motion::zero();
    ws.a[0] = Motion {
        w: V3::zeros(),
        v: -g,
    };
    for i in 1..=n {
        let f = model.father[i];
        let x = ws.x_up[i];
        let vj = joint_motion(model, i, qd[i - 1]);
        ws.v[i] = x.motion_to_child(&ws.v[f]).add(&vj);
        ws.a[i] = x
            .motion_to_child(&ws.a[f])
            .add(&joint_motion(model, i, qdd[i - 1]))
            .add(&ws.v[i].cross_motion(&vj));
    }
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
