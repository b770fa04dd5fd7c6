//! Measured signals made fit for the regressor: zero-phase low-pass filtering (a Butterworth
//! filter run forward and backward) and derivatives of the filtered positions.
//!
//! Positions and torques go through the same filter, so the torques stay in phase with the
//! accelerations computed from the positions (a filter on the torques alone would shift them).

/// The filter's order (forward and backward: order 8 in magnitude, zero phase).
pub const ORDER: usize = 4;

/// One second-order section, transposed direct form II: y = b0 x + z1.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// Runs the section over `x` in place, its state starting at the steady state for `x[0]`
    /// (unit gain at 0 Hz: a constant passes unchanged).
    fn run(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else {
            return;
        };
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let mut z2 = (b2 - a2) * x0;
        let mut z1 = (b1 - a1) * x0 + z2;
        for v in x.iter_mut() {
            let xin = *v;
            let y = b0 * xin + z1;
            z1 = b1 * xin - a1 * y + z2;
            z2 = b2 * xin - a2 * y;
            *v = y;
        }
    }
}

/// A Butterworth low-pass of [`ORDER`] by the bilinear transform (pre-warped at the cutoff).
#[derive(Clone, Debug)]
pub struct LowPass {
    sections: Vec<Biquad>,
    /// Samples of odd reflection added at each end before filtering: the start-up transient of
    /// the slowest section (decay rate ω_c / 2Q, Q = 1.31) falls below 1e-9 of its size in them.
    pad: usize,
}

impl LowPass {
    /// `cutoff` and `rate` in Hz, `0 < cutoff < rate / 2` (the caller checks: beyond it the
    /// pre-warp has no meaning).
    pub fn new(cutoff: f64, rate: f64) -> LowPass {
        debug_assert!(
            cutoff > 0.0 && cutoff < rate / 2.0,
            "cutoff {cutoff} Hz at {rate} Hz"
        );
        let k = (std::f64::consts::PI * cutoff / rate).tan();
        let sections = (1..=ORDER / 2)
            .map(|s| {
                // The analog poles' damping: Q = 1 / (2 sin((2s − 1) π / 2N)).
                let q = 1.0
                    / (2.0
                        * ((2 * s - 1) as f64 * std::f64::consts::PI / (2 * ORDER) as f64).sin());
                let norm = 1.0 / (1.0 + k / q + k * k);
                let b0 = k * k * norm;
                Biquad {
                    b: [b0, 2.0 * b0, b0],
                    a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
                }
            })
            .collect();
        LowPass {
            sections,
            pad: (10.0 * rate / cutoff).ceil() as usize,
        }
    }

    /// `x` filtered forward and backward (zero phase), in place; `scratch` is reused.
    pub fn filtfilt(&self, x: &mut [f64], scratch: &mut Vec<f64>) {
        let n = x.len();
        if n < 2 {
            return;
        }
        let pad = self.pad.min(n - 1);
        scratch.clear();
        // Odd reflection about the end points keeps the signal and its slope continuous.
        scratch.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
        scratch.extend_from_slice(x);
        scratch.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
        for s in &self.sections {
            s.run(scratch);
        }
        scratch.reverse();
        for s in &self.sections {
            s.run(scratch);
        }
        scratch.reverse();
        x.copy_from_slice(&scratch[pad..pad + n]);
    }

    /// The magnitude of the forward-backward filter at frequency `f` (its square of the
    /// Butterworth's): for tests and the documentation.
    pub fn gain(cutoff: f64, rate: f64, f: f64) -> f64 {
        let r =
            (std::f64::consts::PI * f / rate).tan() / (std::f64::consts::PI * cutoff / rate).tan();
        1.0 / (1.0 + r.powi(2 * ORDER as i32))
    }
}

/// dx/dt at every sample of `x` over times `t` (strictly increasing): the second-order
/// difference on the two neighbours (exact for a parabola, uneven steps included), one-sided
/// at the ends.
pub fn derivative(t: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    if n < 2 {
        out.fill(0.0);
        return;
    }
    for k in 0..n {
        let (i, j, m) = match k {
            0 => (0, 1, 2.min(n - 1)),
            _ if k == n - 1 => (n.saturating_sub(3), n - 2, n - 1),
            _ => (k - 1, k, k + 1),
        };
        out[k] = if i == j || j == m {
            (x[m] - x[i]) / (t[m] - t[i])
        } else {
            // Derivative at t[k] of the parabola through (t_i, t_j, t_m).
            let (ti, tj, tm, tk) = (t[i], t[j], t[m], t[k]);
            x[i] * (2.0 * tk - tj - tm) / ((ti - tj) * (ti - tm))
                + x[j] * (2.0 * tk - ti - tm) / ((tj - ti) * (tj - tm))
                + x[m] * (2.0 * tk - ti - tj) / ((tm - ti) * (tm - tj))
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filtered sine's amplitude is the forward-backward Butterworth gain at its
    /// frequency, and its phase is not shifted.
    #[test]
    fn filtfilt_has_the_butterworth_gain_and_no_phase() {
        let (rate, cutoff) = (1000.0, 10.0);
        let lp = LowPass::new(cutoff, rate);
        let mut scratch = Vec::new();
        for f in [1.0, 5.0, 10.0, 20.0, 40.0] {
            let n = 4000;
            let t: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
            let w = 2.0 * std::f64::consts::PI * f;
            let mut x: Vec<f64> = t.iter().map(|t| (w * t).sin()).collect();
            lp.filtfilt(&mut x, &mut scratch);
            // Fit a sin + b cos on the middle half: amplitude and phase.
            let (mut ss, mut sc, mut cc, mut xs, mut xc) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for k in n / 4..3 * n / 4 {
                let (s, c) = (w * t[k]).sin_cos();
                ss += s * s;
                sc += s * c;
                cc += c * c;
                xs += x[k] * s;
                xc += x[k] * c;
            }
            let det = ss * cc - sc * sc;
            let (a, b) = ((xs * cc - xc * sc) / det, (xc * ss - xs * sc) / det);
            let want = LowPass::gain(cutoff, rate, f);
            assert!(
                (a - want).abs() < 1e-6 + 1e-4 * want,
                "{f} Hz: gain {a}, want {want}"
            );
            assert!(b.abs() < 1e-6 + 1e-4 * want, "{f} Hz: phase term {b}");
        }
    }

    #[test]
    fn a_constant_and_a_ramp_pass_unchanged() {
        let lp = LowPass::new(5.0, 200.0);
        let mut scratch = Vec::new();
        let mut x: Vec<f64> = (0..1000).map(|k| 0.5 + 0.01 * k as f64).collect();
        let want = x.clone();
        lp.filtfilt(&mut x, &mut scratch);
        for (a, b) in x.iter().zip(&want) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn derivative_is_exact_for_parabolas_on_uneven_steps() {
        let t = [0.0, 0.1, 0.25, 0.3, 0.42, 0.5];
        let x: Vec<f64> = t.iter().map(|t| 3.0 * t * t - 2.0 * t + 1.0).collect();
        let mut d = vec![0.0; t.len()];
        derivative(&t, &x, &mut d);
        for (k, t) in t.iter().enumerate() {
            assert!((d[k] - (6.0 * t - 2.0)).abs() < 1e-12, "{k}: {}", d[k]);
        }
        // Two samples: the chord's slope at both.
        let mut d2 = [0.0; 2];
        derivative(&[0.0, 0.5], &[1.0, 2.0], &mut d2);
        assert_eq!(d2, [2.0, 2.0]);
    }
}
