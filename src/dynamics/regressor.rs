//! The joint-torque regressor Y(q, q̇, q̈): τ = Y π, with π the inertial parameters of every link
//! (ten per link, [`crate::spatial::Inertia::to_params`] order, link frame, about its origin).
//! The tree dynamics are linear in π, which makes inertial sensitivities exact.
//!
//! Link i's force f_i = I_i a_i + v_i ×* I_i v_i is linear in its π_i: ten force columns, in
//! closed form below. Joint j's torque from them is S_jᵀ X*_{j←i} f_i = (X_{i←j} S_j)ᵀ f_i, so
//! joint j's axis is carried into link i's frame once, instead of carrying ten forces up.

use nalgebra::DMatrix;

use super::workspace::{Workspace, forward_motion};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, M3, Motion, N_INERTIAL, V3, skew};

/// The ten columns ∂f/∂π of a body's force f = I a + v ×* (I v), for its motion (v, a) =
/// ((ω, v₀), (α, a₀)), in closed form.
#[inline]
fn body_forces<S: Scalar>(v: &Motion<S>, a: &Motion<S>) -> [Force<S>; N_INERTIAL] {
    let (w, vl, al, aw) = (v.w, v.v, a.v, a.w);
    let z = V3::zeros();
    let mut out = [Force { n: z, f: z }; N_INERTIAL];
    // m: (0, a₀ + ω × v₀)
    out[0] = Force {
        n: z,
        f: al + w.cross(&vl),
    };
    // h: f_h = (h × a₀ + ω × (h × v₀) − v₀ × (h × ω), −h × α − ω × (h × ω)), linear in h; by
    // the triple-product expansion its matrices are n = −[a₀×] + ω v₀ᵀ − v₀ ωᵀ and
    // f = [α×] − |ω|²𝟙 + ω ωᵀ, whose columns are the three h columns.
    let nh = -skew(&al) + w * vl.transpose() - vl * w.transpose();
    let fh = skew(&aw) - M3::identity() * w.dot(&w) + w * w.transpose();
    for k in 0..3 {
        out[1 + k] = Force {
            n: nh.column(k).into_owned(),
            f: fh.column(k).into_owned(),
        };
    }
    // Rotational inertia, symmetric basis E_rs (xx, xy, xz, yy, yz, zz): n = E α + ω × (E ω)
    // = α_s e_r + α_r e_s + ω_s (ω × e_r) + ω_r (ω × e_s), with ω × e_r column r of [ω×].
    let wx = [
        V3::new(S::zero(), w.z, -w.y),
        V3::new(-w.z, S::zero(), w.x),
        V3::new(w.y, -w.x, S::zero()),
    ];
    let e = |n: V3<S>| Force { n, f: z };
    out[4] = e(inertia_column::<S, 0, 0>(&w, &aw, &wx));
    out[5] = e(inertia_column::<S, 0, 1>(&w, &aw, &wx));
    out[6] = e(inertia_column::<S, 0, 2>(&w, &aw, &wx));
    out[7] = e(inertia_column::<S, 1, 1>(&w, &aw, &wx));
    out[8] = e(inertia_column::<S, 1, 2>(&w, &aw, &wx));
    out[9] = e(inertia_column::<S, 2, 2>(&w, &aw, &wx));
    out
}

/// The moment column of the symmetric basis element E_RC, `wx` holding ω × e_r (constant
/// indices, so that it compiles to straight-line code).
#[inline(always)]
fn inertia_column<S: Scalar, const R: usize, const C: usize>(
    w: &V3<S>,
    aw: &V3<S>,
    wx: &[V3<S>; 3],
) -> V3<S> {
    let mut n = wx[R] * w[C];
    n[R] += aw[C];
    if R != C {
        n += wx[C] * w[R];
        n[C] += aw[R];
    }
    n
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
    regressor_from_motion(model, ws, y);
}

/// [`regressor`] with the poses and every link's motion already in `ws`, as an RNEA at the same
/// state leaves them (the closed chain's inverse dynamics, then
/// `ClosedChain::place_every_link`).
#[cfg_attr(
    not(feature = "portable"),
    multiversion::multiversion(targets("x86_64+avx2+fma"))
)]
pub(crate) fn regressor_from_motion<S: Scalar>(
    model: &Model<S>,
    ws: &mut Workspace<S>,
    y: &mut DMatrix<S>,
) {
    debug_assert!(!ws.poses.world_pending, "every link placed first");
    let n = model.n();
    for j in 1..=n {
        ws.s_world[j] = model.world_axis(j, &ws.poses.x_world[j]);
    }
    for i in 1..=n {
        let cols = body_forces(&ws.v[i], &ws.a[i]);
        let c0 = N_INERTIAL * (i - 1);
        let mut j = i;
        loop {
            // Joint j's axis in link i's frame (its own, exactly, for j = i).
            let s = if j == i {
                model.joint_motion(i, S::one())
            } else {
                ws.poses.x_world[i].motion_to_child(&ws.s_world[j])
            };
            // The mass column has no moment and the rotational-inertia columns no force.
            y[(j - 1, c0)] = cols[0].f.dot(&s.v);
            for k in 1..4 {
                y[(j - 1, c0 + k)] = cols[k].dot(&s);
            }
            for k in 4..N_INERTIAL {
                y[(j - 1, c0 + k)] = cols[k].n.dot(&s.w);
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
/// [`crate::dynamics::rnea`] left in `ws` (the same state; after a closure, every link placed:
/// `ClosedChain::place_every_link`); writes all of `tau`.
pub(crate) fn inertia_change_torques<S: Scalar>(
    model: &Model<S>,
    ws: &Workspace<S>,
    body: usize,
    dpi: &Inertia<S>,
    tau: &mut [S],
) {
    debug_assert!(!ws.poses.world_pending, "every link placed first");
    tau.fill(S::zero());
    let (v, a) = (&ws.v[body], &ws.a[body]);
    let f = dpi.mul_motion(a).add(&v.cross_force(&dpi.mul_motion(v)));
    // In base coordinates one transform serves every ancestor.
    let f = ws.poses.x_world[body].force_to_parent(&f);
    let mut j = body;
    while j > 0 {
        tau[j - 1] = f.dot(&model.world_axis(j, &ws.poses.x_world[j]));
        j = model.father[j];
    }
}
