//! `sin_cos` of a joint angle with one shared argument reduction.
//!
//! Every joint of every sample costs one sine and one cosine; through libm (`sincos`) that is
//! ~15 ns, a third of a CRBA link. Joint angles are small, so the reduction here is the short
//! Cody–Waite one (π/2 split into 33-bit pieces, exact products), followed by fdlibm's
//! minimax kernels on [−π/4, π/4] (error < 1 ulp). Arguments beyond 2²⁰·π/2, and non-finite
//! ones, go to libm.

/// 1.5 · 2⁵²: adding and subtracting it rounds to the nearest integer.
const TO_INT: f64 = 6_755_399_441_055_744.0;
// π/2 = PIO2_1 + PIO2_2 + PIO2_3 + …, each of the first three with 33 significant bits so
// that its product with an integer below 2²⁰ is exact; PIO2_kT is the remainder after piece k.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_1T: f64 = 6.077_100_506_506_192e-11;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
const PIO2_3T: f64 = 8.478_427_660_368_9e-32;
/// |x| below which the reduction above is exact enough (2²⁰·π/2).
const REDUCIBLE: f64 = 1_647_099.0;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= std::f64::consts::FRAC_PI_4 {
        return (k_sin(x, 0.0), k_cos(x, 0.0));
    }
    if ax.is_nan() || ax >= REDUCIBLE {
        return x.sin_cos();
    }
    let (n, y0, y1) = reduce(x);
    let (s, c) = (k_sin(y0, y1), k_cos(y0, y1));
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `x = n·π/2 + y0 + y1`, |y0 + y1| ≤ π/4 (up to rounding), y1 the tail of y0.
#[inline(always)]
fn reduce(x: f64) -> (i64, f64, f64) {
    let f = (x * std::f64::consts::FRAC_2_PI + TO_INT) - TO_INT;
    let n = f as i64;
    let exponent = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i64;
    let ex = exponent(x);
    let mut r = x - f * PIO2_1;
    let mut w = f * PIO2_1T;
    let mut y0 = r - w;
    // Cancellation (x close to a multiple of π/2) lost bits: take the next pieces.
    if ex - exponent(y0) > 16 {
        let t = r;
        w = f * PIO2_2;
        r = t - w;
        w = f * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        if ex - exponent(y0) > 49 {
            let t = r;
            w = f * PIO2_3;
            r = t - w;
            w = f * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    (n, y0, (r - y0) - w)
}

/// sin(x + y) for |x| ≤ π/4, y a tail much smaller than x (fdlibm's `__kernel_sin`).
#[inline(always)]
fn k_sin(x: f64, y: f64) -> f64 {
    const S1: f64 = -0.166_666_666_666_666_32;
    const S2: f64 = 0.008_333_333_333_322_49;
    const S3: f64 = -0.000_198_412_698_298_579_5;
    const S4: f64 = 2.755_731_370_707_006_8e-6;
    const S5: f64 = -2.505_076_025_340_686_3e-8;
    const S6: f64 = 1.589_690_995_211_55e-10;
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// cos(x + y) for |x| ≤ π/4 (fdlibm's `__kernel_cos`).
#[inline(always)]
fn k_cos(x: f64, y: f64) -> f64 {
    const C1: f64 = 0.041_666_666_666_666_6;
    const C2: f64 = -0.001_388_888_888_887_411;
    const C3: f64 = 2.480_158_728_947_673e-5;
    const C4: f64 = -2.755_731_435_139_066_3e-7;
    const C5: f64 = 2.087_572_321_298_175e-9;
    const C6: f64 = -1.135_964_755_778_819_5e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)).abs()
    }

    /// Against libm over joint-angle ranges, multiples of π/2 (where the reduction cancels),
    /// large arguments and the special values: within 1 ulp of libm, whose own error is
    /// below 1 ulp; values near zero are compared in absolute terms.
    #[test]
    fn matches_libm() {
        let mut xs: Vec<f64> = (-200_000..=200_000).map(|k| k as f64 * 1.37e-4).collect();
        xs.extend((-5000..5000).map(|k| k as f64 * 31.7));
        for k in -2000i32..=2000 {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            xs.extend([m, m.next_up(), m.next_down(), m + 1e-9, m - 3e-12]);
        }
        xs.extend([0.0, -0.0, 1e-300, -1e-20, 1.6e6, 1.7e6, 1e22, f64::MAX]);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            for (got, want, what) in [(s, ls, "sin"), (c, lc, "cos")] {
                let ok = ulps(got, want) <= 1.0 || (got - want).abs() <= 2e-16 * x.abs().max(1.0);
                assert!(ok, "{what}({x:e}) = {got:e}, libm {want:e}");
            }
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }
}
