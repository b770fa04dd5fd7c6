//! Base parameters of a closed chain (Gautier's numerical method): Y_c stacked over random
//! assembled states; its columns taken in θ's order ([`super::standard`]), each kept when its
//! part outside the span of those kept before is above [`DEPENDENT`] of its norm (classical
//! Gram–Schmidt, twice), regrouped into them otherwise; a column that is zero everywhere is a
//! parameter no torque depends on. Each base parameter is a kept standard parameter plus the
//! regrouped ones it absorbs, with the coefficients of least squares on the stack
//! (`link1/Iyy + 1·link2/mass`: the geometry's numbers, here l² = 1 m²).
//!
//! θ's order (inertias, first moments, then mass, link by link from the base) keeps the
//! proximal links' inertias and regroups the distal links' masses into them, as the symbolic
//! rules do (Khalil & Bennis).

use std::fmt;

use nalgebra::DMatrix;

use super::standard::{ClosedRegressor, StandardParameters};
use crate::closed_chain::ClosedChain;
use crate::closure::{AssemblyError, Guess};
use crate::model::{JointType, Model};

/// A column is dependent on the kept ones when its residual is below this fraction of its norm.
pub const DEPENDENT: f64 = 1e-7;
/// A column is zero (its parameter moves no torque) below this fraction of the largest norm.
const ZERO: f64 = 1e-10;
/// Coefficients of a regrouping below this are rounding.
const COEFFICIENT: f64 = 1e-9;
/// How far from the reference the random states go: rad for a revolute joint, m for a
/// prismatic one.
const SPREAD_REVOLUTE: f64 = 0.6;
const SPREAD_PRISMATIC: f64 = 0.05;

#[derive(Clone, Debug, PartialEq)]
pub enum BaseError {
    Assembly(AssemblyError),
    /// Fewer states closed than needed (the loops stay singular or open near the reference).
    TooFewStates {
        closed: usize,
        wanted: usize,
    },
}

impl fmt::Display for BaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BaseError::Assembly(e) => write!(f, "{e}"),
            BaseError::TooFewStates { closed, wanted } => write!(
                f,
                "only {closed} of {wanted} random states near the reference configuration close the loops: the base parameters need the mechanism to move"
            ),
        }
    }
}

impl std::error::Error for BaseError {}

/// One base parameter: standard parameter `kept` plus `coefficient × θ[regrouped]` for each of
/// `regrouped`.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameter {
    pub kept: usize,
    pub regrouped: Vec<(usize, f64)>,
}

impl BaseParameter {
    /// Its value for standard parameters `theta`.
    pub fn value(&self, theta: &[f64]) -> f64 {
        theta[self.kept]
            + self
                .regrouped
                .iter()
                .map(|&(j, k)| k * theta[j])
                .sum::<f64>()
    }
}

/// The base parameters of a model and what they are made of.
#[derive(Clone, Debug)]
pub struct BaseParameters {
    pub theta: StandardParameters,
    pub base: Vec<BaseParameter>,
    /// Standard parameters no torque depends on.
    pub unidentifiable: Vec<usize>,
    /// How many random states the stack has.
    pub states: usize,
}

/// xorshift64*: a deterministic stream (the random states, and `excite`'s starts, are the
/// same at every run).
pub(super) struct Rng(pub(super) u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [−1, 1).
    pub(super) fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }
}

impl BaseParameters {
    pub fn of(model: &Model) -> Result<BaseParameters, BaseError> {
        let theta = StandardParameters::of(model);
        if model.n_actuated() == 0 {
            // Nothing moves: no torque, no parameter it determines.
            return Ok(BaseParameters {
                unidentifiable: (0..theta.len()).collect(),
                theta,
                base: Vec::new(),
                states: 0,
            });
        }
        let mut chain = ClosedChain::check(model.clone()).map_err(BaseError::Assembly)?;
        let na = model.n_actuated();
        let p = theta.len();
        let wanted = (4 * p).max(200).div_ceil(na);
        let y = stack(&mut chain, &theta, wanted)?;
        Ok(Self::from_stack(theta, &y, wanted))
    }

    /// The base parameters of the stacked regressor `y` (rows: samples × actuators; columns: θ).
    fn from_stack(theta: StandardParameters, y: &DMatrix<f64>, states: usize) -> BaseParameters {
        let norms: Vec<f64> = y.column_iter().map(|c| c.norm()).collect();
        let largest = norms.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
        let (mut kept, mut regrouped, mut unidentifiable) = (Vec::new(), Vec::new(), Vec::new());
        for (j, col) in y.column_iter().enumerate() {
            if norms[j] <= ZERO * largest {
                unidentifiable.push(j);
                continue;
            }
            let mut r = col.into_owned();
            for _ in 0..2 {
                for b in &basis {
                    let d = b.dot(&r);
                    r.axpy(-d, b, 1.0);
                }
            }
            let rn = r.norm();
            if rn > DEPENDENT * norms[j] {
                basis.push(r / rn);
                kept.push(j);
            } else {
                regrouped.push(j);
            }
        }
        // Each regrouped column in the kept ones: Y_r = Y_k K, so Y_k θ_k + Y_r θ_r =
        // Y_k (θ_k + K θ_r).
        let k = if regrouped.is_empty() || kept.is_empty() {
            DMatrix::zeros(kept.len(), regrouped.len())
        } else {
            let yk = DMatrix::from_columns(&kept.iter().map(|&j| y.column(j)).collect::<Vec<_>>());
            let yr =
                DMatrix::from_columns(&regrouped.iter().map(|&j| y.column(j)).collect::<Vec<_>>());
            let svd = yk.svd(true, true);
            let top = svd.singular_values.iter().fold(0.0f64, |a, &b| a.max(b));
            svd.solve(&yr, 1e-12 * top)
                .expect("the SVD has both factors")
        };
        let base = kept
            .iter()
            .enumerate()
            .map(|(b, &j)| BaseParameter {
                kept: j,
                regrouped: regrouped
                    .iter()
                    .enumerate()
                    .filter(|&(r, _)| k[(b, r)].abs() > COEFFICIENT)
                    .map(|(r, &jr)| (jr, k[(b, r)]))
                    .collect(),
            })
            .collect();
        BaseParameters {
            theta,
            base,
            unidentifiable,
            states,
        }
    }

    /// The base parameters' values for standard parameters `theta` (the model's own:
    /// `self.theta.values`).
    pub fn values(&self, theta: &[f64]) -> Vec<f64> {
        self.base.iter().map(|b| b.value(theta)).collect()
    }

    /// Base parameter `k` written out: `link1/Iyy + 1·link2/mass − 0.5·link2/mz`.
    pub fn expression(&self, k: usize) -> String {
        let b = &self.base[k];
        let mut s = self.theta.names[b.kept].clone();
        for &(j, c) in &b.regrouped {
            let sign = if c < 0.0 { '−' } else { '+' };
            s += &format!(" {sign} {}·{}", short(c.abs()), self.theta.names[j]);
        }
        s
    }
}

/// A coefficient with at most 6 significant digits, trailing zeros dropped.
pub fn short(x: f64) -> String {
    let s = format!(
        "{:.*}",
        (5 - x.abs().log10().floor().max(-6.0) as i32).clamp(0, 12) as usize,
        x
    );
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Y_c at `count` random states: actuated positions spread around the reference (each reached
/// from it in four steps, the spread halved where the loops do not close), random velocities
/// and accelerations.
fn stack(
    chain: &mut ClosedChain,
    theta: &StandardParameters,
    count: usize,
) -> Result<DMatrix<f64>, BaseError> {
    let model = chain.model.clone();
    let na = model.n_actuated();
    let mut reg = ClosedRegressor::new(&model, theta);
    let mut y = DMatrix::zeros(count * na, theta.len());
    let reference: Vec<f64> = model
        .actuated
        .iter()
        .map(|&j| chain.assembly.reference_q[j - 1])
        .collect();
    let spread: Vec<f64> = model
        .actuated
        .iter()
        .map(|&j| match model.joint_type(j) {
            JointType::Prismatic => SPREAD_PRISMATIC,
            _ => SPREAD_REVOLUTE,
        })
        .collect();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut closed, mut tries) = (0, 0);
    let zeros = vec![0.0; na];
    while closed < count && tries < 4 * count {
        tries += 1;
        let u: Vec<f64> = (0..na).map(|_| rng.symmetric()).collect();
        let qd: Vec<f64> = (0..na).map(|_| rng.symmetric()).collect();
        let qdd: Vec<f64> = (0..na).map(|_| 2.0 * rng.symmetric()).collect();
        let mut scale = 1.0;
        let reached = loop {
            chain.cws.reset();
            let at = |s: f64| -> Vec<f64> {
                (0..na)
                    .map(|a| reference[a] + s * scale * spread[a] * u[a])
                    .collect()
            };
            let path_ok = (1..4).all(|k| {
                chain
                    .inverse_dynamics((&at(k as f64 / 4.0), &zeros, &zeros), Guess::Stream)
                    .is_ok()
            });
            if path_ok
                && chain
                    .inverse_dynamics((&at(1.0), &qd, &qdd), Guess::Stream)
                    .is_ok()
            {
                break true;
            }
            scale /= 2.0;
            if scale < 0.1 {
                break false;
            }
        };
        if !reached {
            continue;
        }
        reg.compute_at(chain);
        y.view_mut((closed * na, 0), (na, theta.len()))
            .copy_from(&reg.y);
        closed += 1;
    }
    if closed < count {
        return Err(BaseError::TooFewStates {
            closed,
            wanted: count,
        });
    }
    Ok(y)
}
