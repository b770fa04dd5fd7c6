//! Quintic Hermite interpolation between two samples of a motion.

/// The interpolant of (t0, q0, v0, a0) and (t1, q1, v1, a1) at `t`, as `[q, q̇, q̈]`: matches
/// position, velocity and acceleration at both ends.
pub(crate) fn hermite5(t0: f64, t1: f64, p0: [f64; 3], p1: [f64; 3], t: f64) -> [f64; 3] {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let (q0, v0, a0) = (p0[0], p0[1] * h, p0[2] * h * h);
    let (q1, v1, a1) = (p1[0], p1[1] * h, p1[2] * h * h);
    // Coefficients of q(s) = c0 + c1 s + ... + c5 s^5 on s ∈ [0, 1].
    let c0 = q0;
    let c1 = v0;
    let c2 = a0 / 2.0;
    let c3 = 10.0 * (q1 - q0) - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    let c4 = -15.0 * (q1 - q0) + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    let c5 = 6.0 * (q1 - q0) - 3.0 * (v0 + v1) - 0.5 * a0 + 0.5 * a1;
    let q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
    let dq = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
    let ddq = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
    [q, dq / h, ddq / (h * h)]
}

#[cfg(test)]
mod tests {
    use super::hermite5;

    #[test]
    fn hermite5_reproduces_a_quintic() {
        let f = |t: f64| {
            [
                1.0 + t - 2.0 * t * t + 0.5 * t.powi(5),
                1.0 - 4.0 * t + 2.5 * t.powi(4),
                -4.0 + 10.0 * t.powi(3),
            ]
        };
        let (t0, t1) = (0.3, 0.7);
        for t in [0.3, 0.41, 0.5, 0.69, 0.7] {
            let got = hermite5(t0, t1, f(t0), f(t1), t);
            for k in 0..3 {
                assert!(
                    (got[k] - f(t)[k]).abs() < 1e-12,
                    "{k} at {t}: {got:?} vs {:?}",
                    f(t)
                );
            }
        }
    }
}
