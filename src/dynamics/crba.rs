//! Composite-rigid-body algorithm: the joint-space inertia matrix D(q) of eq. 2. Going from the
//! leaves to the base, link i's composite inertia I^C_i crosses joint i to its father in link
//! coordinates (Featherstone's `CRBA.m`, each crossing in the cheap form of `joint.rs`), and
//! D_ij, for j an ancestor of i, is ⟨s_j, I^C_i s_i⟩ carried to a common frame. Two ways to carry
//! it ([`Convention`]), chosen per tree because which is cheaper depends on its depth.

use nalgebra::DMatrix;

use super::workspace::Workspace;
use crate::model::Model;
use crate::scalar::Scalar;

/// How the entries off the diagonal are formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convention {
    /// Column i's momentum I^C_i s_i climbs the ancestors in link coordinates, one joint
    /// crossing per entry: nothing else per link, so the cheaper for shallow trees.
    Local,
    /// Each column's momentum is carried once to base coordinates and every entry is a 6-term
    /// dot product with the ancestor's base-frame axis (Pinocchio's WORLD convention): a pose
    /// per link, then entries nearly free, so the cheaper for deep trees.
    World,
}

impl Convention {
    /// World once the entries off the diagonal outnumber the links 6 : 1. Measured side by side
    /// (time, x86-64-v3 build), Local is faster by 29 % on the palletizer (1.9 entries per
    /// link), 22 % on UR5 (2.5), 16 % on Panda (3.9) and 10 % on Talos (5.4); the two are level
    /// on a 12-link serial chain (5.5); World is faster by 25 % on a 30-link chain (14.5) and by
    /// 40 % on a 60-link one (29.5).
    pub fn for_model<S: Scalar>(model: &Model<S>) -> Convention {
        if model.topology.ancestor_pairs >= 6 * model.n() {
            Convention::World
        } else {
            Convention::Local
        }
    }
}

/// Fills `d` (n × n, symmetric, both triangles) with D(q), in the tree's cheaper convention.
/// Entries of links that are not ancestor-related are zero and never written: pass a matrix
/// created zero for this model.
pub fn crba<S: Scalar>(model: &Model<S>, ws: &mut Workspace<S>, q: &[S], d: &mut DMatrix<S>) {
    crba_in(Convention::for_model(model), model, ws, q, d);
}

/// [`crba`] in a given convention (both give the same D; tests and benches compare them).
pub fn crba_in<S: Scalar>(
    convention: Convention,
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    d: &mut DMatrix<S>,
) {
    match convention {
        Convention::Local => crba_with::<S, false>(model, ws, q, d),
        Convention::World => crba_with::<S, true>(model, ws, q, d),
    }
}

/// One body for both conventions, compiled once for each (a runtime flag costs 5 %).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
fn crba_with<S: Scalar, const WORLD: bool>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    q: &[S],
    d: &mut DMatrix<S>,
) {
    let n = model.n();
    // All angles at once where nothing else is done per link in this pass; in World, each one
    // next to its pose, whose work hides the call's latency (the batch first is 6 % slower on
    // Panda).
    if !WORLD {
        model.joint_sin_cos_all(q, &mut ws.sin_cos);
    }
    for i in 1..=n {
        if WORLD {
            let sc = model.joint_sin_cos(i, q[i - 1]);
            let x = model.world_pose(&ws.poses.x_world[model.father[i]], i, q[i - 1], sc);
            ws.s_world[i] = model.world_axis(i, &x);
            ws.poses.x_world[i] = x;
            ws.sin_cos[i] = sc;
        }
        ws.ic[i] = model.inertia[i];
    }
    for i in (1..=n).rev() {
        let (dii, momentum) = model.joint_momentum(i, &ws.ic[i]);
        d[(i - 1, i - 1)] = dii;
        let f = model.father[i];
        if f == 0 {
            continue;
        }
        if WORLD {
            let base = ws.poses.x_world[i].force_to_parent(&momentum);
            let mut j = f;
            while j > 0 {
                let dij = base.dot(&ws.s_world[j]);
                d[(i - 1, j - 1)] = dij;
                d[(j - 1, i - 1)] = dij;
                j = model.father[j];
            }
        } else {
            let mut up = model.to_father(i, q[i - 1], ws.sin_cos[i], &momentum);
            let mut j = f;
            while model.father[j] > 0 {
                let (dij, next) = model.power_to_father(j, q[j - 1], ws.sin_cos[j], &up);
                d[(i - 1, j - 1)] = dij;
                d[(j - 1, i - 1)] = dij;
                up = next;
                j = model.father[j];
            }
            let dij = model.joint_power(j, &up);
            d[(i - 1, j - 1)] = dij;
            d[(j - 1, i - 1)] = dij;
        }
        let carried = model.to_father(i, q[i - 1], ws.sin_cos[i], &ws.ic[i]);
        ws.ic[f] = ws.ic[f].add(&carried);
    }
}
