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
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `(sin, cos)`, sharing one argument reduction (glibc's `sincos`).
    fn sin_cos(self) -> (Self, Self);
    fn sqrt(self) -> Self;
    fn abs(self) -> Self {
        if self.re() < 0.0 { -self } else { self }
    }
}

impl Scalar for f64 {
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
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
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
        let (s, c) = self.re.sin_cos();
        (Dual::new(s, self.eps * c), Dual::new(c, -self.eps * s))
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
}
