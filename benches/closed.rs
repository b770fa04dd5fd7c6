//! loopdyn's side of `benches/compare_closed.sh`: closed-chain inverse dynamics (τ_c of the
//! actuated joints, the loop closure solved, warm-started along a 1 kHz stream) timed the same
//! way as `benches/rbdl_timing.cpp` (`BATCHES` batches, default 15, of 2000 samples; median
//! batch).
//! usage: cargo bench --bench closed -- NAME URDF STATES [NAME URDF STATES ...]
//! Writes to STATES the stream's samples as the peer needs them: the tree joints' names in
//! loopdyn's order, gravity, then per sample the full consistent q, q̇, q̈ and loopdyn's τ_c.
//! Prints "<model> tau_c <ns per sample>" and "<model> check <Σ τ_c over the samples>".

use std::fmt::Write as _;
use std::hint::black_box;

use loopdyn::model::Model;
use loopdyn::pipeline::Pipeline;

mod support;
use support::time_ns;

/// A 1 kHz stream of actuated states oscillating about `qa0` by 0.1 rad, at 1 to 7 rad/s.
fn stream_state(qa0: &[f64], k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t = k as f64 * 1e-3;
    let w = |j: usize| 1.0 + (j % 7) as f64;
    let q = qa0
        .iter()
        .enumerate()
        .map(|(j, q0)| q0 + 0.1 * (w(j) * t).sin())
        .collect();
    let v = (0..qa0.len())
        .map(|j| 0.1 * w(j) * (w(j) * t).cos())
        .collect();
    let a = (0..qa0.len())
        .map(|j| -0.1 * w(j) * w(j) * (w(j) * t).sin())
        .collect();
    (q, v, a)
}

/// Samples in the stream: the peer is timed over the same ones, in the same order.
const SAMPLES: usize = 1000;

fn row(out: &mut String, v: &[f64]) {
    for x in v {
        write!(out, " {x:e}").unwrap();
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    for cell in args.chunks(3) {
        let [name, path, states_path] = cell else {
            panic!("usage: closed NAME URDF STATES [NAME URDF STATES ...]")
        };
        let m = Model::from_urdf_file(path).unwrap_or_else(|e| panic!("{e}"));
        let mut p = Pipeline::new(m, &[]).unwrap_or_else(|e| panic!("{e}"));
        // Around the assembled reference: a long loop of a parallel chain does not close
        // everywhere.
        let qa0: Vec<f64> = p
            .model()
            .actuated()
            .iter()
            .map(|&i| p.reference_q()[i - 1])
            .collect();
        let states: Vec<_> = (0..SAMPLES).map(|k| stream_state(&qa0, k)).collect();
        // The samples once, in order, for the peer and for the check.
        let mut text = format!("joints {}\n", p.model().joint_names().join(" "));
        let actuated: Vec<String> = p.model().actuated_names();
        writeln!(text, "actuated {}", actuated.join(" ")).unwrap();
        let g = p.model().gravity();
        writeln!(text, "gravity {:e} {:e} {:e}", g[0], g[1], g[2]).unwrap();
        let mut check = 0.0;
        let mut iterations = 0;
        for (q, v, a) in &states {
            p.step(q, v, a)
                .unwrap_or_else(|e| panic!("{name}: {e} at q_a = {q:?}"));
            iterations += p.iterations();
            text.push_str("sample");
            row(&mut text, p.q());
            row(&mut text, p.qd());
            row(&mut text, p.qdd());
            row(&mut text, p.tau_c());
            text.push('\n');
            check += p.tau_c().iter().sum::<f64>();
        }
        std::fs::write(states_path, text).unwrap_or_else(|e| panic!("{states_path}: {e}"));
        p.restart();
        let mut k = 0;
        let ns = time_ns(|| {
            let (q, v, a) = &states[k % SAMPLES];
            k += 1;
            p.step(black_box(q), v, a).unwrap();
        });
        println!("{name} tau_c {ns:.1}");
        println!("{name} check {check:.12e}");
        println!(
            "{name} newton_iterations {:.3}",
            iterations as f64 / SAMPLES as f64
        );
    }
}
