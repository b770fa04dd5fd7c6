//! What the benchmark programs share (each uses a part).
#![allow(dead_code)]

use std::time::Instant;

/// Batches per cell: `BATCHES` (default 15); the comparison scripts run one per cell and
/// alternate the programs every run.
pub fn batches() -> usize {
    std::env::var("BATCHES")
        .ok()
        .and_then(|b| b.parse().ok())
        .filter(|&b| b > 0)
        .unwrap_or(15)
}

/// ns per call of `f`: the median over [`batches`] batches of 2000 calls.
pub fn time_ns(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..batches())
        .map(|_| {
            let s = Instant::now();
            for _ in 0..2000 {
                f();
            }
            s.elapsed().as_nanos() as f64 / 2000.0
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// A stream of actuated states 1 ms apart, as a closed-chain robot sees them.
pub fn stream_state(na: usize, k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t = k as f64 * 1e-3;
    let q = (0..na)
        .map(|j| 0.3 + 0.1 * j as f64 + 0.2 * ((1.0 + j as f64) * t).sin())
        .collect();
    let v = (0..na)
        .map(|j| 0.2 * (1.0 + j as f64) * ((1.0 + j as f64) * t).cos())
        .collect();
    let a = (0..na)
        .map(|j| -0.2 * (1.0 + j as f64).powi(2) * ((1.0 + j as f64) * t).sin())
        .collect();
    (q, v, a)
}
