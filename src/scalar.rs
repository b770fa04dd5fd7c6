//! The number type the kinematics and dynamics are written over.
//!
//! Every algorithm is generic over [`Scalar`] so that the same code runs on `f64` (the hot path)
//! and on [`Dual`] numbers, whose tangent part carries the exact first derivative with respect to
//! one model parameter (forward-mode automatic differentiation). That is how geometric
//! sensitivities — a joint origin moving the loop solution, W and the torques — are obtained
//! exactly, without finite differences.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use num_traits::{One, Zero};

/// A real number, or a real number with a derivative attached.
pub trait Scalar:
    nalgebra::Scalar
    + Copy
    + Debug
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Mul<f64, Output = Self>
    + Send
    + Sync
{
    fn from_f64(x: f64) -> Self;
    /// The value `x` of the parameter derivatives are taken with respect to (tangent 1).
    fn seeded(x: f64) -> Self;
    /// The value part; every branch (pivoting, convergence, rank) decides on it alone, so that
    /// derivatives flow through the same computation as the values.
    fn re(self) -> f64;
    /// The derivative part (0 for `f64`).
    fn tangent(self) -> f64;
    /// Whether values carry a derivative part at all.
    const TANGENT: bool;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `(sin, cos)`, sharing one argument reduction.
    fn sin_cos(self) -> (Self, Self);
    /// [`Scalar::sin_cos`] of every element of `x` into `out` (same length): all of a sample's
    /// joint angles at once (the CRBA's first pass).
    fn sin_cos_each(x: &[Self], out: &mut [(Self, Self)]) {
        sin_cos_one_by_one(x, out);
    }
    fn sqrt(self) -> Self;
    fn tanh(self) -> Self;
    fn abs(self) -> Self {
        if self.re() < 0.0 { -self } else { self }
    }
}

impl Scalar for f64 {
    const TANGENT: bool = false;
    fn from_f64(x: f64) -> Self {
        x
    }
    fn seeded(x: f64) -> Self {
        x
    }
    fn re(self) -> f64 {
        self
    }
    fn tangent(self) -> f64 {
        0.0
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    /// [`sin_cos_kernel`] (a fifth of glibc's `sincos` instructions, within 2 ulp of it, tested)
    /// for |x| < 8192 rad, where its two-part reduction keeps every bit; glibc beyond, and for
    /// a value that is not finite.
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        if self.abs() < KERNEL_RANGE {
            sin_cos_kernel(self)
        } else {
            f64::sin_cos(self)
        }
    }
    /// The same kernel, branch-free, which the compiler vectorises across the elements: twice
    /// glibc's speed per element; a batch with an angle beyond ±8192 rad or not finite takes
    /// glibc's path.
    fn sin_cos_each(x: &[f64], out: &mut [(f64, f64)]) {
        if x.iter().all(|x| x.abs() < KERNEL_RANGE) {
            for (x, o) in x.iter().zip(out) {
                *o = sin_cos_kernel(*x);
            }
        } else {
            sin_cos_one_by_one(x, out);
        }
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// [`Scalar::sin_cos`] element by element (the default of [`Scalar::sin_cos_each`], and f64's
/// path for an out-of-range batch).
fn sin_cos_one_by_one<S: Scalar>(x: &[S], out: &mut [(S, S)]) {
    for (x, o) in x.iter().zip(out) {
        *o = x.sin_cos();
    }
}

/// Angles (rad) within which [`sin_cos_kernel`]'s two-part reduction keeps every bit.
const KERNEL_RANGE: f64 = 8192.0;

/// `(sin x, cos x)` for |x| < 8192: x = k·π/2 + r with |r| ≤ π/4 (Cody–Waite, π/2 in two parts,
/// the first with 33 bits so that k·part is exact), fdlibm's minimax polynomials for sin r and
/// cos r (`__kernel_sin`, `__kernel_cos`), then the quadrant k mod 4 swaps and negates them.
/// No branch: the quadrant is applied with bit masks.
#[inline(always)]
fn sin_cos_kernel(x: f64) -> (f64, f64) {
    const PIO2_HI: f64 = 1.5707963267341256;
    const PIO2_LO: f64 = 6.077100506506192e-11;
    // Adding 1.5·2^52 rounds to an integer, which then sits in the low bits of the sum.
    const ROUND: f64 = 6755399441055744.0;
    let t = x * std::f64::consts::FRAC_2_PI + ROUND;
    let k = t - ROUND;
    let quadrant = t.to_bits();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let sin_r = r + r
        * z
        * (-0.16666666666666632
            + z * (0.00833333333332249
                + z * (-0.0001984126982985795
                    + z * (2.7557313707070068e-06
                        + z * (-2.5050760253406863e-08 + z * 1.58969099521155e-10)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let tail = z
        * z
        * (0.0416666666666666
            + z * (-0.001388888888887411
                + z * (2.480158728947673e-05
                    + z * (-2.7557314351390663e-07
                        + z * (2.087572321298175e-09 + z * -1.1359647557788195e-11)))));
    let cos_r = w + (((1.0 - w) - hz) + tail);
    // Quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
    let swap = (quadrant & 1).wrapping_neg();
    let (sb, cb) = (sin_r.to_bits(), cos_r.to_bits());
    let first = (sb & !swap) | (cb & swap);
    let second = (cb & !swap) | (sb & swap);
    (
        f64::from_bits(first ^ ((quadrant & 2) << 62)),
        f64::from_bits(second ^ (((quadrant + 1) & 2) << 62)),
    )
}

/// `re + eps·ε` with ε² = 0: `eps` is the derivative of `re` with respect to the seeded parameter.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dual {
    pub re: f64,
    pub eps: f64,
}

impl Dual {
    pub const fn new(re: f64, eps: f64) -> Self {
        Dual { re, eps }
    }
}

impl Scalar for Dual {
    const TANGENT: bool = true;
    fn from_f64(x: f64) -> Self {
        Dual::new(x, 0.0)
    }
    fn seeded(x: f64) -> Self {
        Dual::new(x, 1.0)
    }
    fn re(self) -> f64 {
        self.re
    }
    fn tangent(self) -> f64 {
        self.eps
    }
    fn sin(self) -> Self {
        Dual::new(self.re.sin(), self.eps * self.re.cos())
    }
    fn cos(self) -> Self {
        Dual::new(self.re.cos(), -self.eps * self.re.sin())
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = Scalar::sin_cos(self.re);
        (Dual::new(s, self.eps * c), Dual::new(c, -self.eps * s))
    }
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        Dual::new(t, self.eps * (1.0 - t * t))
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        // d sqrt(x) = dx / (2 sqrt x); at x = 0 the value is exact and the tangent is taken as 0.
        let d = if s > 0.0 { self.eps / (2.0 * s) } else { 0.0 };
        Dual::new(s, d)
    }
}

impl Zero for Dual {
    fn zero() -> Self {
        Dual::new(0.0, 0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0 && self.eps == 0.0
    }
}
impl One for Dual {
    fn one() -> Self {
        Dual::new(1.0, 0.0)
    }
}
impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let r = self.re / o.re;
        Dual::new(r, (self.eps - r * o.eps) / o.re)
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.re, -self.eps)
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, k: f64) -> Dual {
        Dual::new(self.re * k, self.eps * k)
    }
}
impl AddAssign for Dual {
    fn add_assign(&mut self, o: Dual) {
        *self = *self + o;
    }
}
impl SubAssign for Dual {
    fn sub_assign(&mut self, o: Dual) {
        *self = *self - o;
    }
}
impl MulAssign for Dual {
    fn mul_assign(&mut self, o: Dual) {
        *self = *self * o;
    }
}
impl DivAssign for Dual {
    fn div_assign(&mut self, o: Dual) {
        *self = *self / o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_derivatives_match_calculus() {
        let x = Dual::new(0.7, 1.0);
        let y = (x.sin() * x.cos() + x.sqrt()) / (x * x + Dual::from_f64(1.0));
        let f = |x: f64| (x.sin() * x.cos() + x.sqrt()) / (x * x + 1.0);
        let h = 1e-6;
        let fd = (f(0.7 + h) - f(0.7 - h)) / (2.0 * h);
        assert!((y.re - f(0.7)).abs() < 1e-15);
        assert!((y.eps - fd).abs() < 1e-8, "{} vs {}", y.eps, fd);
    }

    /// The batch kernel against glibc: within 2 ulp of |result| or of 1 wherever it runs
    /// (dense on ±20 rad, near multiples of π/2, tiny and signed-zero angles, up to its ±8192
    /// bound) and with its sign, and glibc itself for a batch holding a larger or non-finite angle.
    #[test]
    fn batch_sin_cos_matches_glibc() {
        let pio2 = std::f64::consts::FRAC_PI_2;
        let mut x: Vec<f64> = (0..400_001).map(|i| -20.0 + i as f64 * 1e-4).collect();
        for k in [-5000.0, -7.0, -1.0, 1.0, 2.0, 3.0, 4.0, 1001.0, 5214.0] {
            x.extend([k * pio2, k * pio2 + 1e-9, k * pio2 - 3e-12]);
        }
        x.extend([0.0, -0.0, 1e-300, -2e-12, 8191.9, -8191.9]);
        let mut got = vec![(0.0, 0.0); x.len()];
        f64::sin_cos_each(&x, &mut got);
        for (x, (s, c)) in x.iter().zip(&got) {
            let (s0, c0) = x.sin_cos();
            let ulp2 = |v: f64| {
                2.0 * f64::EPSILON * v.abs().max(if x.abs() < 1e-3 { v.abs() } else { 1.0 })
            };
            assert!(
                (s - s0).abs() <= ulp2(s0) && (c - c0).abs() <= ulp2(c0),
                "sin_cos({x:e}) = ({s:e}, {c:e}), glibc ({s0:e}, {c0:e})"
            );
            // (sin(−0) comes out +0, which nothing here can tell from −0.)
            let same_sign = s.is_sign_negative() == s0.is_sign_negative();
            assert!(s0 == 0.0 || same_sign, "sign of sin({x:e})");
        }
        for odd in [1e6, f64::NAN, f64::INFINITY] {
            let x = [0.3, odd];
            let mut got = [(0.0, 0.0); 2];
            f64::sin_cos_each(&x, &mut got);
            for (x, (s, c)) in x.iter().zip(got) {
                let (s0, c0) = x.sin_cos();
                assert!(
                    s.to_bits() == s0.to_bits() && c.to_bits() == c0.to_bits(),
                    "{x}"
                );
            }
        }
    }
}
