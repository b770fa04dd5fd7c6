//! What the benchmark programs share.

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
