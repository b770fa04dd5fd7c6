//! The joints' drive terms (viscous and Coulomb friction, armature, actuator offset) against
//! the closed chain's definition: τ_c = Wᵀ (τ_rigid + f_v q̇ + f_c tanh(q̇/0.01) + I_a q̈) + f_o,
//! with W by finite differences of the closure and τ_rigid from the same robot without drive
//! terms; the energy friction takes; what a description may not state. (Forward dynamics and σ
//! with drive terms: tests/trajectory.rs.)

mod common;

use common::*;
use loopdyn::model::{Description, Model};
use loopdyn::pipeline::Pipeline;

fn pipeline_of(d: &Description) -> Pipeline {
    Pipeline::new(Model::with_gravity(d, [0.0, 0.0, -G]).unwrap(), &[]).unwrap()
}

/// W = ∂q/∂q_a at `qa` by central differences of the closure's positions.
fn w_by_differences(d: &Description, qa: &[f64]) -> Vec<Vec<f64>> {
    let mut p = pipeline_of(d);
    let na = qa.len();
    let zero = vec![0.0; na];
    p.step(qa, &zero, &zero).unwrap();
    (0..na)
        .map(|k| {
            derivative(
                &mut |x| {
                    let mut at = qa.to_vec();
                    at[k] = x;
                    p.step(&at, &zero, &zero).unwrap();
                    p.q().to_vec()
                },
                qa[k],
                1e-4,
            )
        })
        .collect()
}

#[test]
fn tau_c_carries_the_drive_torques_through_w_and_the_offsets() {
    for (file, qa, seed) in [
        ("five_link.urdf", vec![0.3, 2.1, 0.4], 31),
        ("palletizer.urdf", vec![0.5, 0.2, -0.3, 1.0], 32),
        ("four_bar.urdf", vec![2.2], 33),
        ("two_link.urdf", vec![0.4, -0.9], 34),
    ] {
        let (plain, driven) = (description(file), with_drives(file));
        let mut rng = Rng::new(seed);
        let na = qa.len();
        // Velocities across Coulomb's smooth zone and beyond.
        let qda = rng.vec(na, -0.05, 0.05);
        let qdda = rng.vec(na, -2.0, 2.0);
        let (mut p0, mut p1) = (pipeline_of(&plain), pipeline_of(&driven));
        p0.step(&qa, &qda, &qdda).unwrap();
        p1.step(&qa, &qda, &qdda).unwrap();
        let w = w_by_differences(&plain, &qa);
        let actuated = p0.model().actuated().to_vec();
        for a in 0..na {
            let mut want = p0.tau_c()[a] + offset_of(a);
            for i in 0..p0.model().n() {
                let [viscous, coulomb, armature] = drive_of(i);
                let (v, acc) = (p0.qd()[i], p0.qdd()[i]);
                let drive = viscous * v + coulomb * (v / 0.01).tanh() + armature * acc;
                want += w[a][i] * drive;
            }
            assert_close(
                &format!("{file}: tau_c[{a}] (joint {})", actuated[a]),
                p1.tau_c()[a],
                want,
                1e-7 * want.abs().max(1.0),
            );
        }
    }
}

/// With no torque and no gravity the robot coasts, and friction takes its energy: the rate of
/// change of kinetic energy (½ q̇_aᵀ D_c q̇_a, armature included) equals minus the power the
/// friction terms dissipate, Σ (f_v q̇_i² + f_c s(q̇_i) q̇_i), the offsets' power added.
#[test]
fn friction_dissipates_the_kinetic_energy() {
    let d = with_drives("five_link.urdf");
    let model = Model::with_gravity(&d, [0.0, 0.0, 0.0]).unwrap();
    let mut p = Pipeline::new(model, &[]).unwrap();
    let na = 3;
    let (qa, qda) = ([0.3, 2.1, 0.4], [0.8, -0.5, 0.3]);
    // q̈_a under zero torque: D_c q̈_a = −h_c, from τ_c(q̈_a) = D_c q̈_a + h_c by inverse dynamics.
    let zero = vec![0.0; na];
    p.step(&qa, &qda, &zero).unwrap();
    let h: Vec<f64> = p.tau_c().to_vec();
    let mut dc = vec![vec![0.0; na]; na];
    for k in 0..na {
        let mut e = zero.clone();
        e[k] = 1.0;
        p.step(&qa, &qda, &e).unwrap();
        for a in 0..na {
            dc[a][k] = p.tau_c()[a] - h[a];
        }
    }
    let qdda = solve3(&dc, &h.iter().map(|x| -x).collect::<Vec<_>>());
    p.step(&qa, &qda, &qdda).unwrap();
    // dT/dt = q̇_aᵀ D_c q̈_a + ½ q̇_aᵀ Ḋ_c q̇_a, the latter by differences of D_c along q̇_a.
    let dc_at = |qa: &[f64]| {
        let mut p = pipeline_of(&d);
        let mut m = vec![vec![0.0; na]; na];
        p.step(qa, &zero, &zero).unwrap();
        let g: Vec<f64> = p.tau_c().to_vec();
        for k in 0..na {
            let mut e = zero.clone();
            e[k] = 1.0;
            p.step(qa, &zero, &e).unwrap();
            for a in 0..na {
                m[a][k] = p.tau_c()[a] - g[a];
            }
        }
        m
    };
    let step = 1e-5;
    let ahead: Vec<f64> = qa.iter().zip(&qda).map(|(q, v)| q + step * v).collect();
    let behind: Vec<f64> = qa.iter().zip(&qda).map(|(q, v)| q - step * v).collect();
    let (m1, m0) = (dc_at(&ahead), dc_at(&behind));
    let mut dt = 0.0;
    for a in 0..na {
        for k in 0..na {
            dt += qda[a] * dc[a][k] * qdda[k]
                + 0.5 * qda[a] * (m1[a][k] - m0[a][k]) / (2.0 * step) * qda[k];
        }
    }
    let mut dissipated = 0.0;
    for i in 0..p.model().n() {
        let [viscous, coulomb, _] = drive_of(i);
        let v = p.qd()[i];
        dissipated += viscous * v * v + coulomb * (v / 0.01).tanh() * v;
    }
    let offsets: f64 = (0..na).map(|a| offset_of(a) * qda[a]).sum();
    assert_close("dT/dt", dt, -dissipated - offsets, 1e-6 * dissipated);
}

fn solve3(m: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    // Gaussian elimination with partial pivoting (3 × 3).
    let n = b.len();
    let mut a: Vec<Vec<f64>> = m
        .iter()
        .zip(b)
        .map(|(r, &x)| [r.clone(), vec![x]].concat())
        .collect();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..=n {
                a[r][k] -= f * a[c][k];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        x[r] = (a[r][n] - (r + 1..n).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    x
}

#[test]
fn drive_term_mistakes() {
    let five = with_drives_text("five_link.urdf");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            five.replacen("damping=\"0.2\"", "damping=\"-0.2\"", 1),
            vec!["joint 'joint1'", "<dynamics damping>", "negative"],
        ),
        (
            five.replacen(
                "<loop:drive joint=\"joint1\"",
                "<loop:drive joint=\"joint9\"",
                1,
            ),
            vec!["<loop:drive>", "'joint9' is not a joint"],
        ),
        (
            five.replace(
                "<loop:drive joint=\"joint5\"",
                "<loop:drive joint=\"joint5\" offset=\"1\"",
            ),
            vec!["<loop:drive> of 'joint5'", "not actuated"],
        ),
        (
            five.replace(
                "</robot>",
                "<loop:drive joint=\"joint1\" armature=\"1\"/></robot>",
            ),
            vec!["joint 'joint1' has a second <loop:drive>"],
        ),
        (
            five.replacen("armature=\"0.01\"", "armature=\"0.01\" damping=\"2\"", 1),
            vec!["attribute 'damping'", "<dynamics damping friction>"],
        ),
        (
            five.replacen("armature=\"0.01\"", "armature=\"-1\"", 1),
            vec!["<loop:drive> of 'joint1'", "armature -1 is negative"],
        ),
        (
            five.replacen("armature=\"0.01\"", "armature=\"1e300\"", 1),
            vec!["armature 1e300 is not a finite number within"],
        ),
        (
            five.replace("</robot>", "<loop:drive joint=\"joint1\"/></robot>"),
            vec!["states neither armature nor offset"],
        ),
    ];
    for (text, parts) in cases {
        let msg = match Description::from_str(&text, "bad.urdf").and_then(|d| Model::new(&d)) {
            Ok(_) => panic!("accepted; wanted {parts:?}"),
            Err(e) => e.to_string(),
        };
        assert!(msg.starts_with("bad.urdf:"), "{msg}");
        for p in parts {
            assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
        }
    }
}
