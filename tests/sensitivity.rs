//! Every torque sensitivity η = ∂τ_c/∂p against central finite differences of τ_c computed on
//! perturbed descriptions, for every parameter kind, on open and closed chains.

mod common;

use common::*;
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::pipeline::Pipeline;

/// τ_c at (qa, dqa, ddqa) for a description, reached by continuation from the reference.
fn tau_c(d: &Description, qa: &[f64], dqa: &[f64], ddqa: &[f64]) -> Vec<f64> {
    let mut p = Pipeline::new(Model::with_gravity(d, [0.0, 0.0, -G]).unwrap(), &[]).unwrap();
    p.step(qa, dqa, ddqa).unwrap();
    p.tau_c().to_vec()
}

fn check_robot(file: &str, qa: &[f64], seed: u64) -> (usize, Vec<String>) {
    check_description(&description(file), file, qa, seed)
}

fn check_description(d: &Description, file: &str, qa: &[f64], seed: u64) -> (usize, Vec<String>) {
    let d = d.clone();
    let mut rng = Rng::new(seed);
    let n = qa.len();
    let (dqa, ddqa) = (rng.vec(n, -1.5, 1.5), rng.vec(n, -2.0, 2.0));
    let mut checked = 0;
    let mut rejected = Vec::new();
    for p in ParamId::all(&d) {
        let name = p.name(&d);
        let model = Model::with_gravity(&d, [0.0, 0.0, -G]).unwrap();
        let mut pipe = match Pipeline::new(model, &[p]) {
            Ok(pipe) => pipe,
            Err(e) => {
                // Only a parameter that opens a loop may be refused, and it must say so.
                assert!(
                    e.to_string().contains("opens a loop"),
                    "{file}: {name}: {e}"
                );
                rejected.push(name);
                continue;
            }
        };
        pipe.step(qa, &dqa, &ddqa).unwrap();
        let v = p.value(&d);
        let h = 1e-3 * v.abs().max(1.0);
        let fd = derivative(&mut |x| tau_c(&p.with_value(&d, x), qa, &dqa, &ddqa), v, h);
        let scale = fd.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-3);
        // The difference quotient carries the rounding of τ_c (the closure is solved to a
        // residual of ~1e-15): about 100 ε ‖τ‖ / h.
        let tau = pipe.tau_c().iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let noise = 100.0 * f64::EPSILON * tau / h;
        for (a, want) in fd.iter().enumerate() {
            assert_close(
                &format!("{file}: d tau_c[{a}] / d {name}"),
                pipe.eta()[(a, 0)],
                *want,
                1e-6 * scale + noise,
            );
        }
        checked += 1;
    }
    (checked, rejected)
}

#[test]
fn two_link_all_parameters() {
    let (n, rejected) = check_robot("two_link.urdf", &[0.4, -0.9], 11);
    assert_eq!(
        (n, rejected.len()),
        (ParamId::all(&description("two_link.urdf")).len(), 0)
    );
}

/// Every joint form of `src/model/joint.rs` (a seeded origin angle keeps only the forms it does
/// not break).
#[test]
fn mixed_joints_all_parameters() {
    let qa = [0.4, -0.9, 0.12, 1.3, -0.7, 0.05, 2.0];
    let (n, rejected) = check_robot("mixed_joints.urdf", &qa, 16);
    assert_eq!(
        (n, rejected.len()),
        (ParamId::all(&description("mixed_joints.urdf")).len(), 0)
    );
}

#[test]
fn five_link_explicit_all_parameters() {
    let (n, rejected) = check_robot("five_link_explicit.urdf", &[0.3, 2.1, 0.4], 12);
    assert!(rejected.is_empty());
    assert_eq!(n, 80);
}

#[test]
fn five_link_geometric_all_parameters_that_keep_the_loop() {
    let (n, rejected) = check_robot("five_link.urdf", &[0.3, 2.1, 0.4], 13);
    // Out-of-plane offsets and tilts of the loop's joints would open the planar loop.
    for r in &rejected {
        assert!(
            ["joint2/", "joint3/", "joint4/", "joint5/"]
                .iter()
                .any(|j| r.starts_with(j)),
            "{r} rejected"
        );
        assert!(
            ["origin_y", "origin_roll", "origin_yaw"]
                .iter()
                .any(|k| r.ends_with(k)),
            "{r} rejected"
        );
    }
    assert!(rejected.iter().any(|r| r == "joint3/origin_y"));
    assert!(n >= 80 - 12, "{n} checked, rejected {rejected:?}");
}

#[test]
fn four_bar_all_parameters_that_keep_the_loop() {
    let (n, rejected) = check_robot("four_bar.urdf", &[2.2], 14);
    assert!(
        rejected
            .iter()
            .all(|r| ["origin_y", "origin_roll", "origin_yaw"]
                .iter()
                .any(|k| r.ends_with(k))),
        "{rejected:?}"
    );
    assert_eq!(n + rejected.len(), 48);
    assert!(n >= 39);
}

#[test]
fn palletizer_all_parameters_that_keep_the_loops() {
    let (n, rejected) = check_robot("palletizer.urdf", &[0.5, 0.2, -0.3, 1.0], 15);
    assert!(n >= 130, "{n} checked, rejected {rejected:?}");
}

/// Every drive term (viscous, Coulomb, armature of each moving joint, offset of each actuated
/// one), with the inertial and geometric parameters beside them.
#[test]
fn drive_terms_all_parameters() {
    for (file, qa, moving, actuated) in [
        ("five_link.urdf", vec![0.3, 2.1, 0.4], 5, 3),
        ("palletizer.urdf", vec![0.5, 0.2, -0.3, 1.0], 10, 4),
        ("two_link.urdf", vec![0.4, -0.9], 2, 2),
    ] {
        let d = with_drives(file);
        let drive: Vec<String> = ParamId::all(&d)
            .iter()
            .map(|p| p.name(&d))
            .filter(|n| {
                ["viscous", "coulomb", "armature", "offset"]
                    .iter()
                    .any(|k| n.ends_with(k))
            })
            .collect();
        assert_eq!(drive.len(), 3 * moving + actuated, "{file}: {drive:?}");
        let (n, rejected) = check_description(&d, file, &qa, 21);
        assert!(
            rejected.iter().all(|r| !drive.contains(r)),
            "{file}: drive parameters rejected: {rejected:?}"
        );
        assert!(n >= drive.len(), "{file}: {n} checked");
    }
}
