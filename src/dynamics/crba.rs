//! Composite-rigid-body algorithm: the joint-space inertia matrix D(q) of eq. 2, in link
//! coordinates (Featherstone's `CRBA.m`): going from the leaves to the base, link i's composite
//! inertia crosses joint i to its father, and column i's momentum I^C_i s_i climbs the ancestors
//! giving D_ij at each, every crossing in the cheap form of `joint.rs` (a principal axis turns
//! two coordinates; no pose in base coordinates is needed).

use nalgebra::DMatrix;

use super::workspace::Workspace;
use crate::model::Model;
use crate::scalar::Scalar;

/// Fills `d` (n × n, symmetric, both triangles) with D(q). Entries of links that are not
/// ancestor-related are zero and never written: pass a matrix created zero for this model.
pub fn crba<S: Scalar>(model: &Model<S>, ws: &mut Workspace<S>, q: &[S], d: &mut DMatrix<S>) {
    let n = model.n();
    for i in 1..=n {
        ws.sin_cos[i] = model.joint_sin_cos(i, q[i - 1]);
        ws.ic[i] = model.inertia[i];
    }
    for i in (1..=n).rev() {
        let mut momentum = model.joint_momentum(i, &ws.ic[i]);
        d[(i - 1, i - 1)] = model.joint_power(i, &momentum);
        let mut j = i;
        while model.father[j] > 0 {
            momentum = model.to_father(j, q[j - 1], ws.sin_cos[j], &momentum);
            j = model.father[j];
            let dij = model.joint_power(j, &momentum);
            d[(i - 1, j - 1)] = dij;
            d[(j - 1, i - 1)] = dij;
        }
        let f = model.father[i];
        if f > 0 {
            let carried = model.to_father(i, q[i - 1], ws.sin_cos[i], &ws.ic[i]);
            ws.ic[f] = ws.ic[f].add(&carried);
        }
    }
}
