//! Adaptive Dormand–Prince 5(4) integration (the embedded pair of `ode45`), for forward
//! dynamics and trajectory sensitivities.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    /// Smallest step allowed before giving up.
    pub h_min: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-9,
            atol: 1e-12,
            h_min: 1e-12,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum OdeError<E> {
    /// The right-hand side failed (e.g. a singular mass matrix) at time `t`.
    Rhs {
        t: f64,
        error: E,
    },
    StepTooSmall {
        t: f64,
        h: f64,
    },
}

impl<E: fmt::Display> fmt::Display for OdeError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OdeError::Rhs { t, error } => write!(f, "at t = {t:.6}: {error}"),
            OdeError::StepTooSmall { t, h } => write!(
                f,
                "at t = {t:.6}: the step size fell to {h:.3e} (stiff or non-smooth input)"
            ),
        }
    }
}

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// The fifth-order weights are A's last row (first same as last); these are the error weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// The right-hand side y' = f(t, y), written into its third argument.
pub(crate) type Rhs<'a, E> = dyn FnMut(f64, &[f64], &mut [f64]) -> Result<(), E> + 'a;

/// Dormand–Prince 5(4) with its stage buffers, sized once for a state of `n` values.
///
/// Its last stage is f at the end point (first same as last), so a call that starts where the
/// previous one ended, at the same state, does not evaluate f there again: the right-hand side
/// must then be the same function at that point (as when one trajectory is integrated window
/// by window); otherwise call [`Dopri5::forget`] first.
#[derive(Clone, Debug, Default)]
pub(crate) struct Dopri5 {
    k: Vec<Vec<f64>>,
    tmp: Vec<f64>,
    /// Where the last call ended, and whether `k[0]` holds f there.
    end: Option<f64>,
    y_end: Vec<f64>,
}

impl Dopri5 {
    pub(crate) fn new(n: usize) -> Self {
        Dopri5 {
            k: vec![vec![0.0; n]; 7],
            tmp: vec![0.0; n],
            end: None,
            y_end: vec![0.0; n],
        }
    }

    /// The right-hand side changed: evaluate it afresh at the next start.
    pub(crate) fn forget(&mut self) {
        self.end = None;
    }

    /// Integrates y' = f(t, y) from `t0` to `t1` in place, starting with step `h` (updated to
    /// the last accepted step, to continue with).
    pub(crate) fn integrate<Err>(
        &mut self,
        f: &mut Rhs<'_, Err>,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        h: &mut f64,
        tol: &Tolerances,
    ) -> Result<(), OdeError<Err>> {
        let n = y.len();
        if self.tmp.len() != n {
            *self = Dopri5::new(n);
        }
        let (k, tmp) = (&mut self.k, &mut self.tmp);
        let mut t = t0;
        let dir = if t1 >= t0 { 1.0 } else { -1.0 };
        if (t1 - t0).abs() == 0.0 {
            return Ok(());
        }
        *h = h.abs().min((t1 - t0).abs()).max(tol.h_min);
        let continues = self.end == Some(t0) && self.y_end[..] == y[..];
        self.end = None;
        if !continues {
            f(t, y, &mut k[0]).map_err(|error| OdeError::Rhs { t, error })?;
        }
        while (t1 - t) * dir > 0.0 {
            let hs = h.min((t1 - t).abs()) * dir;
            for s in 1..7 {
                for i in 0..n {
                    let mut acc = y[i];
                    for j in 0..s {
                        acc += hs * A[s][j] * k[j][i];
                    }
                    tmp[i] = acc;
                }
                let rest = &mut k[s..];
                f(t + C[s] * hs, &tmp[..], &mut rest[0]).map_err(|error| OdeError::Rhs {
                    t: t + C[s] * hs,
                    error,
                })?;
            }
            // tmp now holds the fifth-order solution (stage 7 is evaluated there).
            let mut err = 0.0f64;
            for i in 0..n {
                let mut e = 0.0;
                for s in 0..7 {
                    e += E[s] * k[s][i];
                }
                let sc = tol.atol + tol.rtol * y[i].abs().max(tmp[i].abs());
                err = err.max((hs * e / sc).abs());
            }
            if err <= 1.0 {
                t += hs;
                y.copy_from_slice(tmp);
                k.swap(0, 6);
                let grow = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                *h = hs.abs() * grow;
            } else {
                let shrink = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
                } else {
                    0.1
                };
                *h = hs.abs() * shrink;
                if *h < tol.h_min {
                    return Err(OdeError::StepTooSmall { t, h: *h });
                }
            }
        }
        self.end = Some(t1);
        self.y_end.copy_from_slice(y);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_that_continues_reuses_the_last_stage() {
        let tol = Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
            h_min: 1e-12,
        };
        let calls = std::cell::Cell::new(0);
        let mut f = |_t: f64, y: &[f64], d: &mut [f64]| -> Result<(), ()> {
            calls.set(calls.get() + 1);
            d[0] = y[1];
            d[1] = -y[0];
            Ok(())
        };
        let (mut ode, mut y, mut h) = (Dopri5::new(2), [1.0, 0.0], 0.1);
        ode.integrate(&mut f, 0.0, 1.0, &mut y, &mut h, &tol)
            .unwrap();
        let first = calls.get();
        ode.integrate(&mut f, 1.0, 2.0, &mut y, &mut h, &tol)
            .unwrap();
        let second = calls.get() - first;
        assert_eq!(second % 6, 0, "no evaluation at the start: {second}");
        assert!((y[0] - 2f64.cos()).abs() < 1e-9 && (y[1] + 2f64.sin()).abs() < 1e-9);
        // After forget(), the start is evaluated again.
        ode.forget();
        let before = calls.get();
        ode.integrate(&mut f, 2.0, 3.0, &mut y, &mut h, &tol)
            .unwrap();
        assert_eq!((calls.get() - before) % 6, 1);
    }

    #[test]
    fn harmonic_oscillator_to_tolerance() {
        let mut f = |_t: f64, y: &[f64], d: &mut [f64]| -> Result<(), ()> {
            d[0] = y[1];
            d[1] = -y[0];
            Ok(())
        };
        let mut y = [1.0, 0.0];
        let mut h = 0.1;
        Dopri5::new(2)
            .integrate(
                &mut f,
                0.0,
                10.0,
                &mut y,
                &mut h,
                &Tolerances {
                    rtol: 1e-12,
                    atol: 1e-14,
                    h_min: 1e-14,
                },
            )
            .unwrap();
        assert!(
            (y[0] - 10f64.cos()).abs() < 1e-10 && (y[1] + 10f64.sin()).abs() < 1e-10,
            "{y:?}"
        );
    }
}
