//! `loopdyn identify` on data from a robot whose parameters differ from the description's
//! (masses ±30 %, centres moved, full inertias, friction, armature, offsets): torques by RNEA
//! of that robot along a multi-sine motion, with Gaussian noise, positions only (the command
//! filters and differentiates them). Checked here, not from the command's own report: the
//! identified base parameters against the true ones within their reported 3σ, the held-out
//! torque RMS of the identified description against the noise and the nominal model's, every
//! identified link's pseudo-inertia positive semi-definite.

mod common;

use std::process::Command;

use common::*;
use loopdyn::identification::{BaseParameters, StandardParameters};
use loopdyn::model::{Description, Model};
use loopdyn::pipeline::Pipeline;

const NOISE: f64 = 0.05;
const RATE: f64 = 500.0;

/// q_a(t) = reference + Σ_k a sin(ω_k t + φ), five harmonics of 0.1 Hz per joint, and its
/// derivatives.
fn motion(reference: &[f64], amplitude: f64, seed: u64) -> impl Fn(f64) -> [Vec<f64>; 3] {
    let mut rng = Rng::new(seed);
    let na = reference.len();
    let terms: Vec<Vec<(f64, f64, f64)>> = (0..na)
        .map(|_| {
            (1..=5)
                .map(|k| {
                    let w = 2.0 * std::f64::consts::PI * 0.1 * k as f64;
                    (
                        amplitude / k as f64 * rng.uniform(0.5, 1.0),
                        w,
                        rng.uniform(0.0, std::f64::consts::TAU),
                    )
                })
                .collect()
        })
        .collect();
    let reference = reference.to_vec();
    move |t| {
        let mut out = [vec![0.0; na], vec![0.0; na], vec![0.0; na]];
        for a in 0..na {
            out[0][a] = reference[a];
            for &(amp, w, phi) in &terms[a] {
                let (s, c) = (w * t + phi).sin_cos();
                out[0][a] += amp * s;
                out[1][a] += amp * w * c;
                out[2][a] -= amp * w * w * s;
            }
        }
        out
    }
}

fn model(d: &Description) -> Model {
    Model::with_gravity(d, [0.0, 0.0, -G]).unwrap()
}

/// A CSV of positions and noisy torques of `truth` along `m` for `seconds`; the noiseless
/// torques and the exact states are returned for the check.
fn record(
    truth: &Description,
    m: &dyn Fn(f64) -> [Vec<f64>; 3],
    seconds: f64,
    seed: u64,
    path: &std::path::Path,
) -> Vec<([Vec<f64>; 3], Vec<f64>)> {
    let mut p = Pipeline::new(model(truth), &[]).unwrap();
    let names = p.model().actuated_names();
    let mut rng = Rng::new(seed);
    let mut text = String::from("t");
    for j in &names {
        text += &format!(",q:{j}");
    }
    for j in &names {
        text += &format!(",tau:{j}");
    }
    text += "\n";
    let mut out = Vec::new();
    let n = (seconds * RATE) as usize;
    for k in 0..n {
        let t = k as f64 / RATE;
        let x = m(t);
        p.step(&x[0], &x[1], &x[2]).unwrap();
        let measured: Vec<f64> = p
            .tau_c()
            .iter()
            .map(|v| v + NOISE * gaussian(&mut rng))
            .collect();
        text += &format!("{t}");
        for v in x[0].iter().chain(&measured) {
            text += &format!(",{v}");
        }
        text += "\n";
        out.push((x, measured));
    }
    std::fs::write(path, text).unwrap();
    out
}

fn rms_against(d: &Description, samples: &[([Vec<f64>; 3], Vec<f64>)]) -> f64 {
    let mut p = Pipeline::new(model(d), &[]).unwrap();
    let (mut sum, mut count) = (0.0, 0);
    for (x, measured) in samples {
        p.step(&x[0], &x[1], &x[2]).unwrap();
        for (a, m) in measured.iter().enumerate() {
            sum += (m - p.tau_c()[a]).powi(2);
            count += 1;
        }
    }
    (sum / count as f64).sqrt()
}

fn identify_robot(file: &str, amplitude: f64, method: &str) {
    let dir = Scratch::dir(&format!("identify-{method}-{file}"));
    let urdf = dir.join(file);
    std::fs::write(&urdf, with_drives_text(file)).unwrap();
    let nominal = Description::from_file(&urdf).unwrap();
    let truth = perturbed(&nominal, 51);
    let p = Pipeline::new(model(&nominal), &[]).unwrap();
    let reference: Vec<f64> = p
        .model()
        .actuated()
        .iter()
        .map(|&j| p.reference_q()[j - 1])
        .collect();
    let (data, validate) = (dir.join("data.csv"), dir.join("validate.csv"));
    record(&truth, &motion(&reference, amplitude, 61), 40.0, 71, &data);
    let held_out = record(
        &truth,
        &motion(&reference, amplitude, 62),
        10.0,
        72,
        &validate,
    );
    let (out, report) = (dir.join("identified.urdf"), dir.join("report.json"));
    let run = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args([
            "identify",
            urdf.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ])
        .args([
            "--validate",
            validate.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .args(["--report", report.to_str().unwrap(), "--method", method])
        .args(["--gravity", &format!("0,0,{}", -G)])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    // An ordinary or weighted estimate may be no rigid body: then only its report is checked.
    let unphysical = method != "physical" && stderr.contains("the estimate is no rigid body");
    assert!(run.status.success() || unphysical, "{stderr}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    // The true base parameters: the base map of the description applied to the truth's θ.
    let base = BaseParameters::of(&model(&nominal)).unwrap();
    let beta_true = base.values(&StandardParameters::of(&model(&truth)).values);
    let mut worst: f64 = 0.0;
    for (k, bp) in r["base_parameters"].as_array().unwrap().iter().enumerate() {
        let (est, std) = (
            bp["estimate"].as_f64().unwrap(),
            bp["std"].as_f64().unwrap(),
        );
        let z = (est - beta_true[k]).abs() / std.max(1e-12);
        worst = worst.max(z);
        assert!(
            z <= 3.0 || (est - beta_true[k]).abs() < 1e-6,
            "{file} {method}: {} = {est} ± {std}, true {} ({z:.1}σ)",
            bp["expression"],
            beta_true[k]
        );
    }
    eprintln!("{file} {method}: worst {worst:.2}σ");
    if unphysical {
        return;
    }
    let identified = Description::from_file(&out).unwrap();
    let (rms_id, rms_nom) = (
        rms_against(&identified, &held_out),
        rms_against(&nominal, &held_out),
    );
    eprintln!(
        "{file} {method}: worst {worst:.2}σ, held-out RMS {rms_id:.4} (noise {NOISE}), nominal {rms_nom:.4}"
    );
    assert!(
        rms_id <= 1.2 * NOISE,
        "{file} {method}: held-out RMS {rms_id} > 1.2 × {NOISE}"
    );
    assert!(
        rms_id <= 0.2 * rms_nom,
        "{file} {method}: held-out RMS {rms_id} > 0.2 × nominal {rms_nom}"
    );
    // Every moving link physical: its pseudo-inertia from the identified file's <inertial>.
    let m = model(&identified);
    for i in 1..=m.n() {
        let [mass, hx, hy, hz, xx, xy, xz, yy, yz, zz] = m.inertial_parameters(i);
        let half = 0.5 * (xx + yy + zz);
        let j = nalgebra::Matrix4::new(
            half - xx,
            -xy,
            -xz,
            hx,
            -xy,
            half - yy,
            -yz,
            hy,
            -xz,
            -yz,
            half - zz,
            hz,
            hx,
            hy,
            hz,
            mass,
        );
        let ev = j.symmetric_eigenvalues();
        let scale = ev.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(
            ev.iter().all(|&e| e >= -1e-9 * scale),
            "{file} {method}: body {i}: eigenvalues {ev:?}"
        );
    }
}

#[test]
fn five_link_physical() {
    identify_robot("five_link.urdf", 0.35, "physical");
}

#[test]
fn five_link_wls() {
    identify_robot("five_link.urdf", 0.35, "wls");
}

#[test]
fn four_bar_physical() {
    identify_robot("four_bar.urdf", 0.8, "physical");
}

#[test]
fn palletizer_physical() {
    identify_robot("palletizer.urdf", 0.5, "physical");
}

#[test]
fn two_link_ols() {
    identify_robot("two_link.urdf", 0.8, "ols");
}

/// Data that cannot identify the robot get a reason naming the file and what is missing.
#[test]
fn identify_mistakes() {
    let dir = Scratch::dir("identify-mistakes");
    let urdf = dir.join("five_link.urdf");
    std::fs::write(&urdf, with_drives_text("five_link.urdf")).unwrap();
    let header = "t,q:joint1,q:joint2,q:joint4,tau:joint1,tau:joint2,tau:joint4";
    let rows = |n: usize, f: &dyn Fn(f64) -> [f64; 3]| -> String {
        let mut s = header.to_string() + "\n";
        for k in 0..n {
            let t = k as f64 / RATE;
            let q = f(t);
            s += &format!("{t},{},{},{},1,2,3\n", q[0], q[1], q[2]);
        }
        s
    };
    let ramps = rows(2500, &|t| [0.1 + 0.2 * t, 1.6 + 0.3 * t, 0.1 + 0.15 * t]);
    let cases: Vec<(&str, String, &[&str], Vec<&str>)> = vec![
        (
            "no_tau.csv",
            "t,q:joint1,q:joint2,q:joint4\n0,0,1.6,0\n".into(),
            &[],
            vec!["no column 'tau:joint1'"],
        ),
        (
            "short.csv",
            rows(5, &|_| [0.0, 1.6, 0.0]),
            &[],
            vec!["5 samples: too few"],
        ),
        (
            "unknown.csv",
            rows(20, &|_| [0.0, 1.6, 0.0]).replacen("tau:joint4", "tau:joint5", 1),
            &[],
            vec!["unknown column 'tau:joint5'"],
        ),
        (
            "partial.csv",
            rows(20, &|_| [0.0, 1.6, 0.0])
                .replacen('\n', ",dq:joint1\n", 1)
                .replace(",1,2,3\n", ",1,2,3,0\n"),
            &[],
            vec!["dq: columns for 1 of the 3 actuated joints"],
        ),
        (
            "cutoff.csv",
            rows(100, &|t| [t, 1.6, 0.0]),
            &["--cutoff", "300"],
            vec!["--cutoff 300 Hz is not below"],
        ),
        (
            "backwards.csv",
            header.to_string()
                + "\n"
                + &(0..20)
                    .map(|k| {
                        format!(
                            "{},0,1.6,0,1,2,3\n",
                            if k == 7 { 0.0 } else { k as f64 * 0.01 }
                        )
                    })
                    .collect::<String>(),
            &[],
            vec!["backwards.csv:9: the time 0 does not increase"],
        ),
        (
            "still.csv",
            rows(2500, &|_| [0.1, 1.6, 0.1]),
            &[],
            vec!["usable samples", "near a velocity reversal"],
        ),
        (
            "ramps.csv",
            ramps,
            &[],
            vec![
                "do not excite",
                "joint3/armature + 1·joint5/armature",
                "joint1/offset",
            ],
        ),
    ];
    for (name, text, extra, parts) in cases {
        let data = dir.join(name);
        std::fs::write(&data, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
            .args([
                "identify",
                urdf.to_str().unwrap(),
                "--data",
                data.to_str().unwrap(),
            ])
            .args(["-o", dir.join("out.urdf").to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: the message does not name the file: {err}"
        );
        for p in parts {
            assert!(err.contains(p), "{name}: {err:?} lacks {p:?}");
        }
    }
}

/// `loopdyn excite` end to end: a CSV `solve` reads and a bag beside it; bad options and
/// robots refused with the reason (and the file, for the robot's).
#[test]
fn excite_command() {
    let dir = Scratch::dir("excite");
    let urdf = common::urdf("five_link.urdf");
    let csv = dir.join("traj.csv");
    let bag = dir.join("traj_bag");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_loopdyn"))
            .args(args)
            .output()
            .unwrap()
    };
    let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let (u, c, b) = (path(&urdf), path(&csv), path(&bag));
    let out = run(&[
        "excite",
        &u,
        "--duration",
        "4",
        "--harmonics",
        "3",
        "--rate",
        "50",
        "--iterations",
        "30",
        "-o",
        &c,
        "--bag",
        &b,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(
        "t,q:joint1,q:joint2,q:joint4,dq:joint1,dq:joint2,dq:joint4,ddq:joint1,ddq:joint2,ddq:joint4\n"
    ));
    assert_eq!(text.lines().count(), 1 + 4 * 50 + 1);
    assert!(bag.join("metadata.yaml").exists());
    let solved = run(&["solve", &u, "--states", &c]);
    assert!(
        solved.status.success(),
        "{}",
        String::from_utf8_lossy(&solved.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&solved.stdout).lines().count(),
        1 + 4 * 50 + 1
    );

    let refused = |args: &[&str], want: &str| {
        let out = run(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err:?} lacks {want:?}");
    };
    let other = path(&dir.join("other.csv"));
    refused(
        &[
            "excite",
            &u,
            "--duration",
            "4",
            "--harmonics",
            "1",
            "-o",
            &other,
        ],
        "error: --harmonics 1: must be at least 2",
    );
    refused(
        &["excite", &u, "--duration", "4", "-o", &other, "--bag", &b],
        "already exists",
    );
    let edge = dir.join("edge.urdf");
    std::fs::write(
        &edge,
        std::fs::read_to_string(common::urdf("palletizer.urdf"))
            .unwrap()
            .replacen("lower=\"-3.14\"", "lower=\"0\"", 1),
    )
    .unwrap();
    refused(
        &["excite", &path(&edge), "--duration", "4", "-o", &other],
        "edge.urdf: joint 'j1_base' is at 0 in the reference configuration",
    );
}
