//! Composite-rigid-body algorithm: the joint-space inertia matrix D(q) of eq. 2, in base
//! coordinates (as Pinocchio does): composites are then plain sums of ten numbers, and each
//! entry D_ij = s_j · I^C_i s_i is one 6-D dot product with no transform along the way.

use nalgebra::DMatrix;

use super::workspace::{Workspace, world_axis};
use crate::model::Model;
use crate::scalar::Scalar;

/// Fills `d` (n × n, symmetric, both triangles) with D(q). Entries of links that are not
/// ancestor-related are zero and never written: pass a matrix created zero for this model.
pub fn crba<S: Scalar>(model: &Model<S>, ws: &mut Workspace<S>, q: &[S], d: &mut DMatrix<S>) {
    let n = model.n();
    for i in 1..=n {
        let x = model.world_pose(&ws.x_world[model.father[i]], i, q[i - 1]);
        ws.s_world[i] = world_axis(model, &x, i);
        ws.ic[i] = model.inertia[i].to_parent(&x);
        ws.x_world[i] = x;
    }
    for i in (1..=n).rev() {
        let force = ws.ic[i].mul_motion(&ws.s_world[i]);
        let mut j = i;
        while j > 0 {
            let dij = force.dot(&ws.s_world[j]);
            d[(i - 1, j - 1)] = dij;
            d[(j - 1, i - 1)] = dij;
            j = model.father[j];
        }
        let f = model.father[i];
        if f > 0 {
            ws.ic[f] = ws.ic[f].add(&ws.ic[i]);
        }
    }
}
