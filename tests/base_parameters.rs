//! Base parameters of closed chains: their number against the regrouping rules (the counts
//! are derived here, in the comments, not read off the code), the regroupings the geometry
//! dictates, and the identity they rest on — τ_c of a robot with *other* parameter values,
//! computed by RNEA, equals the base columns of Y_c times the base parameters of those values.

mod common;

use common::*;
use loopdyn::identification::{BaseParameters, ClosedRegressor, StandardParameters};
use loopdyn::model::{Description, Model};
use loopdyn::pipeline::Pipeline;

fn base(d: &Description) -> BaseParameters {
    BaseParameters::of(&Model::with_gravity(d, [0.0, 0.0, -G]).unwrap()).unwrap()
}

/// (base parameters, those of them whose kept standard parameter is inertial)
fn counts(b: &BaseParameters) -> (usize, usize) {
    let inertial = b
        .base
        .iter()
        .filter(|p| {
            let n = &b.theta.names[p.kept];
            !["armature", "viscous", "coulomb", "offset"]
                .iter()
                .any(|k| n.ends_with(k))
        })
        .count();
    (b.base.len(), inertial)
}

fn coefficient(b: &BaseParameters, kept: &str, regrouped: &str) -> f64 {
    let name = |j: usize| b.theta.names[j].as_str();
    let p = b
        .base
        .iter()
        .find(|p| name(p.kept) == kept)
        .unwrap_or_else(|| panic!("no base parameter keeps {kept}"));
    p.regrouped
        .iter()
        .find(|&&(j, _)| name(j) == regrouped)
        .map_or(0.0, |&(_, c)| c)
}

/// Planar 2R in the vertical xz plane (axes y, gravity −z in the plane). Each link moving in a
/// plane has Iyy, mx, mz (3); link 2's mass regroups into link 1 (it rides at l₁ = 1 m down
/// link 1's z): 6. Drive terms: joint 1's armature regroups into link1/Iyy (its axis is fixed);
/// viscous, Coulomb and offset of both joints and joint 2's armature stay: 6 + 2·3 + 1 = 13.
#[test]
fn two_link_counts_and_regroupings() {
    let b = base(&with_drives("two_link.urdf"));
    assert_eq!(counts(&b), (13, 6));
    assert_eq!(b.theta.len(), 2 * 14);
    assert_close(
        "Iyy1 ← m2 (l₁²)",
        coefficient(&b, "link1/Iyy", "link2/m"),
        1.0,
        1e-9,
    );
    assert_close(
        "Iyy1 ← Ia1",
        coefficient(&b, "link1/Iyy", "joint1/armature"),
        1.0,
        1e-9,
    );
    assert_close(
        "mz1 ← m2 (−l₁)",
        coefficient(&b, "link1/mz", "link2/m"),
        -1.0,
        1e-9,
    );
    // Out-of-plane inertia, first moments along the axes and link 1's mass move nothing.
    let none: Vec<&str> = b
        .unidentifiable
        .iter()
        .map(|&j| b.theta.names[j].as_str())
        .collect();
    for p in [
        "link1/m",
        "link1/my",
        "link2/my",
        "link1/Ixx",
        "link2/Izz",
        "link2/Ixy",
    ] {
        assert!(none.contains(&p), "{p} should move no torque: {none:?}");
    }
    // Without drive terms in θ's values the structure is the same: it is the geometry's.
    assert_eq!(counts(&base(&description("two_link.urdf"))), (13, 6));
}

/// Planar four-bar in the xz plane, gravity in it. The virtual tree has 3 per link (Iyy, mx,
/// mz), the coupler's mass regrouped into the crank: 9. Closing the loop, a point mass on the
/// coupler at the cut is the same as one on the rocker there: one more regrouping, 8.
/// Drive terms: the crank's and the rocker's armatures regroup (fixed axes); crank viscous,
/// Coulomb, offset (3), coupler joint armature, viscous, Coulomb (3), rocker viscous, Coulomb
/// (2): 8 + 8 = 16. Crank length 0.5 m: Iyy ← 0.25·m_coupler, mx ← 0.5·m_coupler.
#[test]
fn four_bar_counts_and_regroupings() {
    let b = base(&with_drives("four_bar.urdf"));
    assert_eq!(counts(&b), (16, 8));
    assert_close(
        "crank Iyy ← coupler mass",
        coefficient(&b, "crank/Iyy", "coupler/m"),
        0.25,
        1e-9,
    );
    assert_close(
        "crank mx ← coupler mass",
        coefficient(&b, "crank/mx", "coupler/m"),
        0.5,
        1e-9,
    );
}

/// Five-link robot: a turret (joint 1, z) carrying a parallelogram in its vertical plane.
/// Virtual tree: link 1 turns about a fixed vertical axis: Izz alone (1). Links 2–5 turn about
/// horizontal axes (y) carried by the turret: 7 each (Khalil's rule for a revolute joint: of
/// the two moments about axes normal to the joint's only Ixx − Izz counts, and the first
/// moment along the axis and the mass regroup into the parent): 1 + 4·7 = 29. The parallelogram keeps link 3 parallel to link 4 and link 5 to link
/// 2: each pair turns as one body, so their rotational inertias (5 combinations each) regroup:
/// −10; a point mass at the cut: −1. 18. Drive terms: each actuated joint's viscous, Coulomb,
/// offset (armatures regroup with the Iyy of the links their joint turns): 9; q̇5 = −q̇3, so
/// joints 3 and 5's terms act as one (armature, viscous, Coulomb: 3). 30.
#[test]
fn five_link_counts_and_regroupings() {
    for file in ["five_link.urdf", "five_link_explicit.urdf"] {
        let b = base(&with_drives(file));
        assert_eq!(counts(&b), (30, 18), "{file}");
        assert_close(
            "joint3 ↔ joint5 viscous",
            coefficient(&b, "joint3/viscous", "joint5/viscous"),
            1.0,
            1e-9,
        );
        assert_close(
            "link3/Iyy ← link4/Iyy",
            coefficient(&b, "link3/Iyy", "link4/Iyy"),
            1.0,
            1e-9,
        );
    }
}

#[test]
fn base_columns_times_base_parameters_give_the_torques_of_other_parameters() {
    for (file, qa) in [
        ("two_link.urdf", vec![0.4, -0.9]),
        ("four_bar.urdf", vec![2.2]),
        ("five_link.urdf", vec![0.3, 2.1, 0.4]),
        ("palletizer.urdf", vec![0.5, 0.2, -0.3, 1.0]),
    ] {
        let nominal = with_drives(file);
        let b = base(&nominal);
        let other = perturbed(&nominal, 41);
        let model = |d: &Description| Model::with_gravity(d, [0.0, 0.0, -G]).unwrap();
        let theta = StandardParameters::of(&model(&other));
        let beta = b.values(&theta.values);
        let mut p = Pipeline::new(model(&nominal), &[]).unwrap();
        let mut p_other = Pipeline::new(model(&other), &[]).unwrap();
        let mut reg = ClosedRegressor::new(p.model(), &b.theta);
        let mut rng = Rng::new(42);
        let na = qa.len();
        for sample in 0..5 {
            let q: Vec<f64> = qa.iter().map(|x| x + rng.vec(1, -0.2, 0.2)[0]).collect();
            let (qd, qdd) = (rng.vec(na, -1.0, 1.0), rng.vec(na, -2.0, 2.0));
            p.step(&q, &qd, &qdd).unwrap();
            p_other.step(&q, &qd, &qdd).unwrap();
            reg.compute(p.model(), p.q(), p.qd(), p.qdd(), p.w());
            for a in 0..na {
                let full: f64 = (0..theta.len())
                    .map(|j| reg.y[(a, j)] * theta.values[j])
                    .sum();
                let by_base: f64 = b
                    .base
                    .iter()
                    .zip(&beta)
                    .map(|(bp, v)| reg.y[(a, bp.kept)] * v)
                    .sum();
                let want = p_other.tau_c()[a];
                let tol = 1e-9 * want.abs().max(1.0);
                assert_close(&format!("{file} #{sample}: Y_c θ [{a}]"), full, want, tol);
                assert_close(
                    &format!("{file} #{sample}: Y_b β [{a}]"),
                    by_base,
                    want,
                    tol,
                );
            }
        }
    }
}
