//! The torque residual (measured effort − τ_c) of the last published samples, for the rolling
//! RMS on `/diagnostics`: a live check that the model still fits the robot.

/// The residuals of the last `len` samples that had them, per actuated joint, in a ring
/// buffer allocated once.
#[derive(Clone, Debug)]
pub(crate) struct ResidualWindow {
    na: usize,
    len: usize,
    /// Sample `s` is `buf[s * na..(s + 1) * na]`.
    buf: Vec<f64>,
    /// Where the next sample goes.
    next: usize,
    /// Samples held (at most `len`).
    filled: usize,
}

impl ResidualWindow {
    /// A window of `len` ≥ 1 samples of `na` joints.
    pub(crate) fn new(na: usize, len: usize) -> Self {
        let len = len.max(1);
        ResidualWindow {
            na,
            len,
            buf: vec![0.0; na * len],
            next: 0,
            filled: 0,
        }
    }

    /// Samples in the window now.
    pub(crate) fn filled(&self) -> usize {
        self.filled
    }

    /// Adds one sample (`na` finite values), replacing the oldest once the window is full.
    pub(crate) fn push(&mut self, residual: &[f64]) {
        let at = self.next * self.na;
        self.buf[at..at + self.na].copy_from_slice(residual);
        self.next = (self.next + 1) % self.len;
        self.filled = (self.filled + 1).min(self.len);
    }

    /// The RMS of joint `a` over the window; `None` while it is empty. Summed from the buffer
    /// each time (it is read once a second): no running sum to drift.
    pub(crate) fn rms(&self, a: usize) -> Option<f64> {
        if self.filled == 0 {
            return None;
        }
        // Until the window is full, the samples are the first `filled` slots.
        let sum: f64 = (0..self.filled)
            .map(|s| self.buf[s * self.na + a].powi(2))
            .sum();
        Some((sum / self.filled as f64).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_rolls() {
        let mut w = ResidualWindow::new(2, 3);
        assert_eq!(w.rms(0), None);
        w.push(&[1.0, -2.0]);
        assert_eq!(w.rms(0), Some(1.0));
        assert_eq!(w.rms(1), Some(2.0));
        w.push(&[3.0, 0.0]);
        w.push(&[5.0, 0.0]);
        w.push(&[7.0, 4.0]);
        assert_eq!(w.filled(), 3);
        let want = ((9.0 + 25.0 + 49.0) / 3.0f64).sqrt();
        assert!((w.rms(0).unwrap() - want).abs() < 1e-15);
        assert!((w.rms(1).unwrap() - (16.0 / 3.0f64).sqrt()).abs() < 1e-15);
    }
}
