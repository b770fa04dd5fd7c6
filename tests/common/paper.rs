//! The paper's printed equations, typed in (1-based arrays for the five-link robot).

use super::G;
use std::f64::consts::PI;

/// Table 2.
pub const M: [f64; 6] = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0];
pub const L: [f64; 6] = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0];

/// Eq. 3: the two-link arm of Fig. 1 (point masses at the tips, q1 from the downward vertical).
pub fn eq3(q: &[f64], dq: &[f64], ddq: &[f64], m1: f64, m2: f64) -> [f64; 2] {
    let (a1, a2, g) = (1.0, 0.8, G);
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let t1 = (a1 * a1 * m1 + a1 * a1 * m2 + a2 * a2 * m2 + 2.0 * a1 * a2 * m2 * c2) * ddq[0]
        + a2 * m2 * (a2 + a1 * c2) * ddq[1]
        - 2.0 * a1 * a2 * m2 * dq[0] * dq[1] * s2
        - a1 * a2 * m2 * dq[1] * dq[1] * s2
        + g * (a1 * m1 * q[0].sin() + a1 * m2 * q[0].sin() + a2 * m2 * (q[0] + q[1]).sin());
    let t2 = a2 * m2 * (a2 + a1 * c2) * ddq[0]
        + a2 * a2 * m2 * ddq[1]
        + a1 * a2 * m2 * dq[0] * dq[0] * s2
        + g * a2 * m2 * (q[0] + q[1]).sin();
    [t1, t2]
}

/// Eq. 16: ∂(eq. 3)/∂m2.
pub fn eq16(q: &[f64], dq: &[f64], ddq: &[f64]) -> [f64; 2] {
    let (a1, a2, g) = (1.0, 0.8, G);
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let e1 = (a1 * a1 + a2 * a2 + 2.0 * a1 * a2 * c2) * ddq[0] + a2 * (a2 + a1 * c2) * ddq[1]
        - 2.0 * a1 * a2 * dq[0] * dq[1] * s2
        - a1 * a2 * dq[1] * dq[1] * s2
        + g * (a1 * q[0].sin() + a2 * (q[0] + q[1]).sin());
    let e2 = a2 * (a2 + a1 * c2) * ddq[0]
        + a2 * a2 * ddq[1]
        + a1 * a2 * dq[0] * dq[0] * s2
        + g * a2 * (q[0] + q[1]).sin();
    [e1, e2]
}

/// The appendix's T[4] = τ4c = τ3 + τ4 − τ5 of the tree, all five joints independent symbols.
pub fn t4(q: &[f64; 6], dq: &[f64; 6], ddq: &[f64; 6], m: &[f64; 6], l: &[f64; 6]) -> f64 {
    let g = G;
    let (c, s) = (f64::cos, f64::sin);
    (g * l[3] * m[3] * c(q[2] + q[3])) / 2.0
        + (g * l[4] * m[4] * c(q[4])) / 2.0
        + g * l[4] * m[5] * c(q[4])
        + (l[3].powi(2) * m[3] * ddq[2]) / 4.0
        + (l[2] * l[3] * m[3] * c(q[3]) * ddq[2]) / 2.0
        + (l[3].powi(2) * m[3] * ddq[3]) / 4.0
        + (l[4].powi(2) * m[4] * ddq[4]) / 4.0
        + l[4].powi(2) * m[5] * ddq[4]
        + (l[4] * l[5] * m[5] * c(q[5]) * ddq[4]) / 2.0
        + (l[4] * l[5] * m[5] * c(q[5]) * ddq[5]) / 2.0
        + (l[2] * l[3] * m[3] * dq[1].powi(2) * s(q[3])) / 4.0
        + (l[2] * l[3] * m[3] * dq[2].powi(2) * s(q[3])) / 2.0
        + (l[3].powi(2) * m[3] * dq[1].powi(2) * s(2.0 * (q[2] + q[3]))) / 8.0
        + (l[2] * l[3] * m[3] * dq[1].powi(2) * s(2.0 * q[2] + q[3])) / 4.0
        + (l[4].powi(2) * m[4] * dq[1].powi(2) * s(2.0 * q[4])) / 8.0
        + (l[4].powi(2) * m[5] * dq[1].powi(2) * s(2.0 * q[4])) / 2.0
        - (l[4] * l[5] * m[5] * dq[1].powi(2) * s(q[5])) / 4.0
        - (l[4] * l[5] * m[5] * dq[4].powi(2) * s(q[5])) / 2.0
        - l[4] * l[5] * m[5] * dq[4] * dq[5] * s(q[5])
        - (l[4] * l[5] * m[5] * dq[5].powi(2) * s(q[5])) / 2.0
        + (l[4] * l[5] * m[5] * dq[1].powi(2) * s(2.0 * q[4] + q[5])) / 4.0
}

/// A closed-chain state of the five-link robot (1-based arrays), passive joints from eq. 8.
pub struct State {
    pub q: [f64; 6],
    pub dq: [f64; 6],
    pub ddq: [f64; 6],
}

pub fn eq8(qa: [f64; 3], dqa: [f64; 3], ddqa: [f64; 3]) -> State {
    let full =
        |x: [f64; 3], offset: f64| [0.0, x[0], x[1], offset - x[1] + x[2], x[2], x[1] - x[2]];
    State {
        q: full(qa, 2.0 * PI),
        dq: full(dqa, 0.0),
        ddq: full(ddqa, 0.0),
    }
}
