//! The joint-torque regressor Y(q, q̇, q̈): τ = Y π, with π the inertial parameters of every link
//! (ten per link, [`crate::spatial::Inertia::to_params`] order, link frame, about its origin).
//! The tree dynamics are linear in π, which makes inertial sensitivities exact.
//!
//! Link i's force f_i = I_i a_i + v_i ×* I_i v_i is linear in its π_i: ten force columns, in
//! closed form below. Joint j's torque from them is S_jᵀ X*_{j←i} f_i = (X_{i←j} S_j)ᵀ f_i, so
//! joint j's axis is carried into link i's frame once, instead of carrying ten forces up.

use nalgebra::DMatrix;

use super::workspace::{Workspace, forward_motion, joint_motion, world_axis};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion, N_INERTIAL, V3};

/// The ten columns ∂f/∂π of a body's force f = I a + v ×* (I v), for its motion (v, a).
fn body_forces<S: Scalar>(v: &Motion<S>, a: &Motion<S>) -> [Force<S>; N_INERTIAL] {
    let (w, vl, al, aw) = (v.w, v.v, a.v, a.w);
    let z = V3::zeros();
    let e = |k: usize| {
        let mut u = V3::zeros();
        u[k] = S::one();
        u
    };
    let mut out = [Force { n: z, f: z }; N_INERTIAL];
    // m: (0, a + ω × v)
    out[0] = Force {
        n: z,
        f: al + w.cross(&vl),
    };
    // h = e_k: n = e_k × a + ω × (e_k × v) − v × (e_k × ω), f = −e_k × α − ω × (e_k × ω)
    for k in 0..3 {
        let ek = e(k);
        out[1 + k] = Force {
            n: ek.cross(&al) + w.cross(&ek.cross(&vl)) - vl.cross(&ek.cross(&w)),
            f: -ek.cross(&aw) - w.cross(&ek.cross(&w)),
        };
    }
    // Rotational inertia, symmetric basis E (xx, xy, xz, yy, yz, zz): n = E α + ω × (E ω).
    let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
    for (idx, &(r, s)) in pairs.iter().enumerate() {
        let apply = |x: &V3<S>| {
            let mut y = V3::zeros();
            y[r] += x[s];
            if r != s {
                y[s] += x[r];
            }
            y
        };
        out[4 + idx] = Force {
            n: apply(&aw) + w.cross(&apply(&w)),
            f: z,
        };
    }
    out
}

/// Fills `y` (n × 10n; columns `10(i−1)..10i` belong to link `i`). Entries of links that are
/// not ancestor-related are zero and never written: pass a matrix created zero for this model.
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
    for j in 1..=n {
        ws.s_world[j] = world_axis(model, &ws.x_world[j], j);
    }
    for i in 1..=n {
        let cols = body_forces(&ws.v[i], &ws.a[i]);
        let c0 = N_INERTIAL * (i - 1);
        let mut j = i;
        loop {
            // Joint j's axis in link i's frame (its own, exactly, for j = i).
            let s = if j == i {
                joint_motion(model, i, S::one())
            } else {
                ws.x_world[i].motion_to_child(&ws.s_world[j])
            };
            for (k, f) in cols.iter().enumerate() {
                y[(j - 1, c0 + k)] = f.dot(&s);
            }
            if model.father[j] == 0 {
                break;
            }
            j = model.father[j];
        }
    }
}

/// Y·dπ for a change `dpi` of link `body`'s inertia alone (one combination of its ten regressor
/// columns, without forming them): the torques of the force dI a + v ×* dI v that link's
/// motion then needs, carried to the base. Reads the poses and motion the last
/// [`crate::dynamics::rnea`] left in `ws` (the same state); writes all of `tau`.
pub fn inertia_change_torques<S: Scalar>(
    model: &Model<S>,
    ws: &Workspace<S>,
    body: usize,
    dpi: &Inertia<S>,
    tau: &mut [S],
) {
    tau.fill(S::zero());
    let (v, a) = (&ws.v[body], &ws.a[body]);
    let f = dpi.mul_motion(a).add(&v.cross_force(&dpi.mul_motion(v)));
    // In base coordinates one transform serves every ancestor.
    let f = ws.x_world[body].force_to_parent(&f);
    let mut j = body;
    while j > 0 {
        tau[j - 1] = f.dot(&world_axis(model, &ws.x_world[j], j));
        j = model.father[j];
    }
}
