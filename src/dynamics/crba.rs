//! Composite-rigid-body algorithm: the joint-space inertia matrix D(q) of eq. 2.

use nalgebra::DMatrix;

use super::workspace::{Workspace, forward_kinematics, joint_motion};
use crate::model::Model;
use crate::scalar::Scalar;

/// Fills `d` (n × n, symmetric, both triangles) with D(q).
pub fn crba<S: Scalar>(model: &Model<S>, ws: &mut Workspace<S>, q: &[S], d: &mut DMatrix<S>) {
    forward_kinematics(model, ws, q);
    let n = model.n();
    ws.ic[..=n].copy_from_slice(&model.inertia[..=n]);
    for i in (1..=n).rev() {
        let f = model.father[i];
        if f > 0 {
            let moved = ws.ic[i].to_parent(&ws.x_up[i]);
            ws.ic[f] = ws.ic[f].add(&moved);
        }
    }
    for i in 1..=n {
        let mut force = ws.ic[i].mul_motion(&joint_motion(model, i, S::one()));
        d[(i - 1, i - 1)] = force.dot(&joint_motion(model, i, S::one()));
        let mut j = i;
        while model.father[j] > 0 {
            force = ws.x_up[j].force_to_parent(&force);
            j = model.father[j];
            let dij = force.dot(&joint_motion(model, j, S::one()));
            d[(i - 1, j - 1)] = dij;
            d[(j - 1, i - 1)] = dij;
        }
    }
}
