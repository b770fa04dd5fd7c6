//! Criterion benchmarks of every per-sample algorithm, on loopdyn's robots and on real ones
//! from example-robot-data (UR5, Panda, Talos; found under tests/.venv after `bash tests/run`,
//! or under $LOOPDYN_ROBOTS). Not a test: `cargo bench --bench dynamics`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::DMatrix;

use loopdyn::dynamics::{RneaDerivatives, Workspace, crba, regressor, rnea, rnea_derivatives};
use loopdyn::identification::estimate::{Samples, stack};
use loopdyn::identification::{BaseParameters, ClosedRegressor, StandardParameters};
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::node::messages::{Header, JointState, Time};
use loopdyn::node::{AccelerationSource, Processor};
use loopdyn::pipeline::Pipeline;
use loopdyn::sensitivity::Integration;

mod support;
use support::stream_state;

fn robots_dir() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("LOOPDYN_ROBOTS") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/.venv/lib");
    let py = std::fs::read_dir(&venv)
        .ok()?
        .filter_map(|e| e.ok())
        .find(|e| e.file_name().to_string_lossy().starts_with("python"))?;
    let p = py
        .path()
        .join("site-packages/cmeel.prefix/share/example-robot-data/robots");
    p.exists().then_some(p)
}

/// (name, URDF path) of every benchmarked robot that is present.
pub fn robots() -> Vec<(&'static str, PathBuf)> {
    let own = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf");
    let mut out = vec![
        ("five_link", own.join("five_link.urdf")),
        ("palletizer", own.join("palletizer.urdf")),
    ];
    match robots_dir() {
        Some(r) => {
            out.push(("ur5", r.join("ur_description/urdf/ur5_robot.urdf")));
            out.push(("panda", r.join("panda_description/urdf/panda.urdf")));
            out.push(("talos", r.join("talos_data/robots/talos_full_v2.urdf")));
        }
        None => eprintln!(
            "example-robot-data not found (run `bash tests/run` once, or set LOOPDYN_ROBOTS): benchmarking loopdyn's own robots only"
        ),
    }
    out
}

fn state(n: usize, k: f64) -> Vec<f64> {
    (0..n)
        .map(|i| (0.37 * (i as f64 + 1.0) * k).sin())
        .collect()
}

fn tree(c: &mut Criterion) {
    for (name, path) in robots() {
        let d = Description::from_file(&path).unwrap();
        let m = Model::new(&d).unwrap();
        let n = m.n();
        let (q, v, a) = (state(n, 1.0), state(n, 2.0), state(n, 3.0));
        let mut ws = Workspace::new(&m);
        let mut tau = vec![0.0; n];
        c.bench_function(&format!("{name}/rnea"), |b| {
            b.iter(|| rnea(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut tau))
        });
        let mut dm = DMatrix::zeros(n, n);
        c.bench_function(&format!("{name}/crba"), |b| {
            b.iter(|| crba(&m, &mut ws, black_box(&q), &mut dm))
        });
        let mut y = DMatrix::zeros(n, 10 * n);
        c.bench_function(&format!("{name}/regressor"), |b| {
            b.iter(|| regressor(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut y))
        });
        let mut der = RneaDerivatives::new(n);
        c.bench_function(&format!("{name}/rnea_derivatives"), |b| {
            b.iter(|| rnea_derivatives(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut der))
        });
        // τ and η for every inertial parameter of every link (the regressor path).
        let inertial: Vec<ParamId> = ParamId::all(&d)
            .into_iter()
            .filter(|p| p.is_inertial())
            .collect();
        let mut p = Pipeline::new(m.clone(), &inertial).unwrap();
        let na = p.model().n_actuated();
        let (qa, va, aa) = (state(na, 1.0), state(na, 2.0), state(na, 3.0));
        c.bench_function(
            &format!("{name}/all_inertial_eta ({})", inertial.len()),
            |b| b.iter(|| p.step(black_box(&qa), &va, &aa).unwrap()),
        );
    }
}

fn closed(c: &mut Criterion) {
    let own = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf");
    for (name, file) in [
        ("five_link_explicit", "five_link_explicit.urdf"),
        ("five_link", "five_link.urdf"),
        ("palletizer", "palletizer.urdf"),
    ] {
        let d = Description::from_file(&own.join(file)).unwrap();
        let m = Model::new(&d).unwrap();
        let mut p = Pipeline::new(m.clone(), &[]).unwrap();
        let na = p.model().n_actuated();
        let states: Vec<_> = (0..1000).map(|k| stream_state(na, k)).collect();
        let mut k = 0;
        c.bench_function(&format!("{name}/tau_c_stream"), |b| {
            b.iter(|| {
                let (q, v, a) = &states[k % states.len()];
                k += 1;
                p.step(q, v, a).unwrap();
            })
        });
        // One sample of the closed-chain regressor Y_c (closure included): what `identify`
        // stacks per sample.
        let theta = StandardParameters::of(&m);
        let mut reg = ClosedRegressor::new(&m, &theta);
        c.bench_function(&format!("{name}/closed_regressor ({})", theta.len()), |b| {
            b.iter(|| {
                let (q, v, a) = &states[k % states.len()];
                k += 1;
                p.step(q, v, a).unwrap();
                reg.compute(p.model(), p.q(), p.qd(), p.qdd(), p.w());
            })
        });
        // `identify`'s stack of Y_c over 1000 samples (closure, regressor, rows), with the base
        // parameters' map: its throughput is the regressor's samples per second.
        let base = BaseParameters::of(&m).unwrap();
        let samples = Samples {
            t: (0..1000).map(|k| k as f64 * 1e-3).collect(),
            qa: states.iter().map(|s| s.0.clone()).collect(),
            // The actuated joints moving (a passive one may still reverse: that sample is left
            // out, after its closure and regressor).
            qda: states
                .iter()
                .map(|s| s.1.iter().map(|v| v + 1.0).collect())
                .collect(),
            qdda: states.iter().map(|s| s.2.clone()).collect(),
            tau: states.iter().map(|_| vec![0.0; na]).collect(),
            starts: vec![0],
        };
        let mut group = c.benchmark_group(format!("{name}/identify_stack"));
        group.throughput(Throughput::Elements(1000));
        group.bench_function("1000 samples", |b| {
            b.iter(|| {
                let s = stack(&m, &base, black_box(&samples), 0.0);
                assert!(s.used.len() > 900);
            })
        });
        group.finish();
        // Every inertial parameter of every link.
        let inertial: Vec<ParamId> = ParamId::all(&d)
            .into_iter()
            .filter(|p| p.is_inertial())
            .collect();
        let mut p = Pipeline::new(m.clone(), &inertial).unwrap();
        c.bench_function(
            &format!("{name}/tau_c_and_all_inertial_eta ({})", inertial.len()),
            |b| {
                b.iter(|| {
                    let (q, v, a) = &states[k % states.len()];
                    k += 1;
                    p.step(q, v, a).unwrap();
                })
            },
        );
        // One node step: JointState in, all topics' values out (default: link masses).
        let names: Vec<String> = p.model().actuated_names();
        let msgs: Vec<JointState> = states
            .iter()
            .enumerate()
            .map(|(i, (q, v, _))| JointState {
                header: Header {
                    stamp: Time::from_nanos(1_000_000_000 + i as i64 * 1_000_000),
                    frame_id: String::new(),
                },
                name: names.clone(),
                position: q.clone(),
                velocity: v.clone(),
                effort: vec![],
            })
            .collect();
        let mut proc = Processor::new(
            Pipeline::new(m.clone(), &ParamId::masses(&d)).unwrap(),
            AccelerationSource::Backward,
        );
        let mut t_ns = 2_000_000_000i64;
        c.bench_function(&format!("{name}/node_step"), |b| {
            b.iter(|| {
                let mut m = msgs[k % msgs.len()].clone();
                k += 1;
                t_ns += 1_000_000;
                m.header.stamp = Time::from_nanos(t_ns);
                let _ = proc.process(black_box(&m));
            })
        });
        // One sample of the live trajectory sensitivity for the link masses, as the node
        // pushes it: σ advanced 1 ms along the stream (the Hermite interpolant between
        // samples); the stream restarts (σ = 0) where the states wrap around.
        let p = Pipeline::new(m.clone(), &ParamId::masses(&d)).unwrap();
        let mut live = p.streaming_trajectory(Integration::LIVE).unwrap();
        let mut j = 0usize;
        c.bench_function(
            &format!(
                "{name}/trajectory_sensitivity_stream ({})",
                p.parameters().len()
            ),
            |b| {
                b.iter(|| {
                    if j.is_multiple_of(states.len()) {
                        live.restart();
                    }
                    let (q, v, a) = &states[j % states.len()];
                    live.push(j as f64 * 1e-3, (q, v, a)).unwrap();
                    j += 1;
                })
            },
        );
        // The same stream as `solve --trajectory-sensitivity` integrates it.
        let mut offline = p.streaming_trajectory(Integration::OFFLINE).unwrap();
        let mut j = 0usize;
        c.bench_function(
            &format!(
                "{name}/trajectory_sensitivity_stream_offline ({})",
                p.parameters().len()
            ),
            |b| {
                b.iter(|| {
                    if j.is_multiple_of(states.len()) {
                        offline.restart();
                    }
                    let (q, v, a) = &states[j % states.len()];
                    offline.push(j as f64 * 1e-3, (q, v, a)).unwrap();
                    j += 1;
                })
            },
        );
        // One 1-ms step of the trajectory sensitivity for the link masses.
        let mut ts = p.trajectory_sensitivity().unwrap();
        let mut t0 = 0.0;
        c.bench_function(&format!("{name}/trajectory_sensitivity_step"), |b| {
            b.iter(|| {
                let mut nominal = |t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]| {
                    let (qq, vv, aa) = stream_state(na, 0);
                    let _ = t;
                    q.copy_from_slice(&qq);
                    v.copy_from_slice(&vv);
                    a.copy_from_slice(&aa);
                };
                let _ = ts.advance(&mut nominal, t0, t0 + 1e-3);
                t0 += 1e-3;
                if t0 > 0.5 {
                    ts.reset();
                    t0 = 0.0;
                }
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = tree, closed
}
criterion_main!(benches);
