//! loopdyn's side of `benches/compare_pinocchio.sh`: the same algorithms, timed the same way as
//! `benches/pinocchio_timing.cpp` (`BATCHES` batches, default 15, of 2000 calls on one fixed
//! state, median batch).
//! usage: cargo bench --bench compare -- NAME URDF [NAME URDF ...]
//! Output lines: "<model> <algorithm> <ns per call>". A robot with a closed chain also gets
//! "tau_c_mass_eta": τ_c and η for every link mass, warm-started along a 1 kHz stream (the
//! node's per-sample work), which the script compares with Pinocchio's plain tree RNEA.

use std::hint::black_box;

use nalgebra::DMatrix;

use loopdyn::dynamics::{RneaDerivatives, Workspace, crba, regressor, rnea, rnea_derivatives};
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::pipeline::Pipeline;

mod support;
use support::time_ns;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    for pair in args.chunks(2) {
        let [name, path] = pair else { break };
        let d =
            Description::from_file(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
        let m = Model::new(&d).unwrap_or_else(|e| panic!("{e}"));
        let n = m.n();
        let s = |k: f64| {
            (0..n)
                .map(|i| (0.37 * (i as f64 + 1.0) * k).sin())
                .collect::<Vec<f64>>()
        };
        let (q, v, a) = (s(1.0), s(2.0), s(3.0));
        let mut ws = Workspace::new(&m);
        let mut tau = vec![0.0; n];
        println!(
            "{name} rnea {:.1}",
            time_ns(|| rnea(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut tau))
        );
        let mut dm = DMatrix::zeros(n, n);
        println!(
            "{name} crba {:.1}",
            time_ns(|| crba(&m, &mut ws, black_box(&q), &mut dm))
        );
        let mut y = DMatrix::zeros(n, 10 * n);
        println!(
            "{name} regressor {:.1}",
            time_ns(|| regressor(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut y))
        );
        if m.n_actuated() < n {
            let mut p =
                Pipeline::new(m.clone(), &ParamId::masses(&d)).unwrap_or_else(|e| panic!("{e}"));
            let na = p.model().n_actuated();
            let states: Vec<_> = (0..1000).map(|k| support::stream_state(na, k)).collect();
            let mut k = 0;
            println!(
                "{name} tau_c_mass_eta {:.1}",
                time_ns(|| {
                    let (q, v, a) = &states[k % states.len()];
                    k += 1;
                    p.step(black_box(q), v, a).unwrap();
                })
            );
        }
        let mut der = RneaDerivatives::new(n);
        println!(
            "{name} rnea_derivatives {:.1}",
            time_ns(|| rnea_derivatives(&m, &mut ws, black_box(&q), &v, &a, m.gravity(), &mut der))
        );
    }
}
