//! Turns a stream of stamped joint positions (and maybe velocities) into q, q̇, q̈ of the
//! actuated joints, with the stream rules of the node: the first sample of a stream, and the
//! first after a gap or a jump back in time, only prime the estimator.

/// How q̈ (and q̇, when the input has no velocities) is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelerationSource {
    /// Backward difference over the header stamps: no lag, first order.
    Backward,
    /// Central difference on non-uniform stamps: one sample of lag, second order.
    Central,
    /// q̈ = 0 (quasi-static use): nothing is estimated, every sample is published.
    Zero,
}

impl AccelerationSource {
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "backward" => Ok(Self::Backward),
            "central" => Ok(Self::Central),
            "zero" => Ok(Self::Zero),
            other => Err(format!("'{other}' is not one of backward, central, zero")),
        }
    }
}

/// A stamp step longer than this many times the previous one (and than [`GAP_MIN`]) is a gap;
/// right after a (re)start, a step longer than `GAP_FACTOR · GAP_MIN` is.
pub(crate) const GAP_FACTOR: f64 = 10.0;
pub(crate) const GAP_MIN: f64 = 0.1;
/// Stamps closer than this (a 100 kHz stream's step) cannot be differentiated: such a sample is
/// refused, not divided by.
pub(crate) const MIN_STEP: f64 = 1e-5;
/// A step back in time at least this long restarts the stream (a replayed bag looping);
/// a shorter one, or a repeated stamp, is a bad sample.
pub(crate) const RESTART_BACK: f64 = 1.0;

#[derive(Clone, Debug)]
struct Sample {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    has_qd: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Step {
    /// `q`, `qd`, `qdd` hold the state of the sample `lag` samples back (0 or 1).
    Ready { lag: usize },
    /// Stored; nothing to publish yet.
    Primed,
    /// The stamp does not increase (and is not a restart).
    NotIncreasing,
    /// The stamp is less than [`MIN_STEP`] after the last one.
    TooClose,
}

/// Keeps the last three samples (preallocated) and estimates derivatives.
#[derive(Clone, Debug)]
pub(crate) struct Estimator {
    pub(crate) source: AccelerationSource,
    hist: [Sample; 3],
    len: usize,
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
    pub(crate) qdd: Vec<f64>,
    /// Number of restarts (gaps, jumps back).
    pub(crate) restarts: u64,
    /// After a gap forward: the length of the stream before it, whose last two samples are
    /// still in the history behind the sample that jumped.
    before_jump: Option<usize>,
    /// Whether the last push dropped the sample before it as stamped from the future.
    pub(crate) dropped_outlier: bool,
}

impl Estimator {
    pub(crate) fn new(n: usize, source: AccelerationSource) -> Self {
        let s = Sample {
            t: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            has_qd: false,
        };
        Estimator {
            source,
            hist: [s.clone(), s.clone(), s],
            len: 0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            restarts: 0,
            before_jump: None,
            dropped_outlier: false,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.len = 0;
        self.before_jump = None;
    }

    /// Feeds one sample; `qd` is `None` when the message had no velocities.
    pub(crate) fn push(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>) -> Step {
        self.dropped_outlier = false;
        // (length before, `before_jump`) of a drop made below, to undo if this sample is refused.
        let mut dropped = None;
        if let Some(old) = self.before_jump.take() {
            // The sample after a gap forward. Back before the jump, but continuing the stream
            // from before it: the jump was one sample stamped from the future. Drop it.
            let (jump, last) = (self.hist[0].t, self.hist[1].t);
            let step = if old > 1 {
                last - self.hist[2].t
            } else {
                GAP_MIN
            };
            if t < jump && t > last && t - last <= GAP_MIN.max(GAP_FACTOR * step) {
                self.hist.rotate_left(1);
                dropped = Some((self.len, old));
                self.len = old.min(2);
                self.dropped_outlier = true;
            }
        }
        // A refused sample leaves everything as it was: the outlier is still the one to drop
        // when the next sample comes.
        let refuse = |e: &mut Self, step: Step| {
            if let Some((len, old)) = dropped {
                e.hist.rotate_right(1);
                e.len = len;
                e.before_jump = Some(old);
                e.dropped_outlier = false;
            }
            step
        };
        if self.len > 0 {
            let last = &self.hist[0];
            let dt = t - last.t;
            if dt <= -RESTART_BACK {
                self.restarts += 1;
                self.len = 0;
            } else if dt <= 0.0 {
                return refuse(self, Step::NotIncreasing);
            } else if dt < MIN_STEP {
                return refuse(self, Step::TooClose);
            } else {
                let limit = if self.len > 1 {
                    GAP_MIN.max(GAP_FACTOR * (last.t - self.hist[1].t))
                } else {
                    GAP_MIN * GAP_FACTOR
                };
                if dt > limit {
                    self.restarts += 1;
                    self.before_jump = Some(self.len);
                    self.len = 0;
                }
            }
        }
        // Shift the history (no allocation: rotate the buffers).
        self.hist.rotate_right(1);
        let s = &mut self.hist[0];
        s.t = t;
        s.q.copy_from_slice(q);
        s.has_qd = qd.is_some();
        if let Some(v) = qd {
            s.qd.copy_from_slice(v);
        }
        self.len = (self.len + 1).min(3);
        self.estimate()
    }

    fn estimate(&mut self) -> Step {
        let [s0, s1, s2] = &self.hist;
        let n = self.q.len();
        match self.source {
            AccelerationSource::Zero => {
                if !s0.has_qd && self.len < 2 {
                    return Step::Primed;
                }
                for j in 0..n {
                    self.q[j] = s0.q[j];
                    self.qd[j] = if s0.has_qd {
                        s0.qd[j]
                    } else {
                        (s0.q[j] - s1.q[j]) / (s0.t - s1.t)
                    };
                    self.qdd[j] = 0.0;
                }
                Step::Ready { lag: 0 }
            }
            AccelerationSource::Backward => {
                let measured = self.len >= 2 && s0.has_qd && s1.has_qd;
                if self.len < if measured { 2 } else { 3 } {
                    return Step::Primed;
                }
                let h = s0.t - s1.t;
                for j in 0..n {
                    let (v0, v1) = if measured {
                        (s0.qd[j], s1.qd[j])
                    } else {
                        ((s0.q[j] - s1.q[j]) / h, (s1.q[j] - s2.q[j]) / (s1.t - s2.t))
                    };
                    self.q[j] = s0.q[j];
                    self.qd[j] = v0;
                    self.qdd[j] = (v0 - v1) / h;
                }
                Step::Ready { lag: 0 }
            }
            AccelerationSource::Central => {
                if self.len < 3 {
                    return Step::Primed;
                }
                // Three-point formulas at the middle sample on non-uniform steps h1, h2.
                let (h1, h2) = (s1.t - s2.t, s0.t - s1.t);
                let d = h1 * h2 * (h1 + h2);
                for j in 0..n {
                    self.q[j] = s1.q[j];
                    if s1.has_qd && s0.has_qd && s2.has_qd {
                        self.qd[j] = s1.qd[j];
                        self.qdd[j] = (h1 * h1 * s0.qd[j] - h2 * h2 * s2.qd[j]
                            + (h2 * h2 - h1 * h1) * s1.qd[j])
                            / d;
                    } else {
                        self.qd[j] = if s1.has_qd {
                            s1.qd[j]
                        } else {
                            (h1 * h1 * s0.q[j] - h2 * h2 * s2.q[j] + (h2 * h2 - h1 * h1) * s1.q[j])
                                / d
                        };
                        self.qdd[j] = 2.0 * (h1 * s0.q[j] - (h1 + h2) * s1.q[j] + h2 * s2.q[j]) / d;
                    }
                }
                Step::Ready { lag: 1 }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(source: AccelerationSource, with_qd: bool) -> Vec<(f64, f64, f64, f64)> {
        // q = sin t sampled unevenly.
        let ts: [f64; 7] = [0.0, 0.011, 0.019, 0.03, 0.042, 0.05, 0.061];
        let mut e = Estimator::new(1, source);
        let mut out = Vec::new();
        for (k, &t) in ts.iter().enumerate() {
            let qd = [t.cos()];
            if let Step::Ready { lag } =
                e.push(t, &[t.sin()], if with_qd { Some(&qd) } else { None })
            {
                out.push((ts[k - lag], e.q[0], e.qd[0], e.qdd[0]));
            }
        }
        out
    }

    #[test]
    fn derivatives_are_consistent_with_their_order() {
        for with_qd in [true, false] {
            let b = run(AccelerationSource::Backward, with_qd);
            assert_eq!(b.len(), if with_qd { 6 } else { 5 });
            for (t, q, qd, qdd) in &b {
                assert!((q - t.sin()).abs() < 1e-15);
                assert!((qd - t.cos()).abs() < 0.02, "qd {qd} at {t}");
                assert!((qdd + t.sin()).abs() < 0.6, "qdd {qdd} at {t}");
            }
            let c = run(AccelerationSource::Central, with_qd);
            assert_eq!(c.len(), 5);
            for (t, q, qd, qdd) in &c {
                assert!((q - t.sin()).abs() < 1e-15);
                assert!((qd - t.cos()).abs() < 1e-4, "qd {qd} at {t}");
                assert!(
                    (qdd + t.sin()).abs() < 2e-2,
                    "qdd {qdd} vs {} at {t}",
                    -t.sin()
                );
            }
        }
    }

    #[test]
    fn gaps_and_jumps_back_restart_and_repeats_are_refused() {
        let mut e = Estimator::new(1, AccelerationSource::Backward);
        assert_eq!(e.push(0.0, &[0.0], Some(&[0.0])), Step::Primed);
        assert_eq!(e.push(0.001, &[0.0], Some(&[0.0])), Step::Ready { lag: 0 });
        assert_eq!(e.push(0.001, &[0.0], Some(&[0.0])), Step::NotIncreasing);
        assert_eq!(e.push(0.0005, &[0.0], Some(&[0.0])), Step::NotIncreasing);
        assert_eq!(
            e.push(0.5, &[0.0], Some(&[0.0])),
            Step::Primed,
            "a gap restarts"
        );
        assert_eq!(e.push(0.501, &[0.0], Some(&[0.0])), Step::Ready { lag: 0 });
        assert_eq!(
            e.push(-3.0, &[0.0], Some(&[0.0])),
            Step::Primed,
            "a jump back restarts"
        );
        assert_eq!(e.restarts, 2);
    }

    #[test]
    fn stamps_too_close_are_refused() {
        let mut e = Estimator::new(1, AccelerationSource::Backward);
        assert_eq!(e.push(1.0, &[0.0], Some(&[0.0])), Step::Primed);
        assert_eq!(e.push(1.0 + 1e-9, &[0.0], Some(&[1.0])), Step::TooClose);
        assert_eq!(e.push(1.001, &[0.0], Some(&[1.0])), Step::Ready { lag: 0 });
        assert!((e.qdd[0] - 1000.0).abs() < 1e-6, "{}", e.qdd[0]);
    }

    /// One sample stamped 0.5 s ahead: the next one, continuing the stream, drops it, and the
    /// stream goes on as if it had not come (no run of refused samples).
    #[test]
    fn one_sample_from_the_future_is_dropped() {
        for source in [AccelerationSource::Backward, AccelerationSource::Central] {
            let mut e = Estimator::new(1, source);
            let q = |t: f64| [t * t];
            let v = |t: f64| [2.0 * t];
            let mut ready = 0;
            for k in 0..10 {
                let t = 1.0 + 1e-3 * k as f64;
                if let Step::Ready { .. } = e.push(t, &q(t), Some(&v(t))) {
                    ready += 1;
                }
            }
            assert_eq!(
                e.push(1.5, &[7.0], Some(&[0.0])),
                Step::Primed,
                "a gap restarts"
            );
            for k in 10..20 {
                let t = 1.0 + 1e-3 * k as f64;
                let step = e.push(t, &q(t), Some(&v(t)));
                assert!(
                    matches!(step, Step::Ready { .. }),
                    "{source:?} at {t}: {step:?}"
                );
                assert!(
                    (e.qdd[0] - 2.0).abs() < 1e-6,
                    "{source:?} at {t}: {}",
                    e.qdd[0]
                );
                ready += 1;
            }
            assert!(ready >= 18, "{source:?}");
            assert_eq!(e.restarts, 1);
        }
    }
}
