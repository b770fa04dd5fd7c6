//! Excitation trajectories for identification (Swevers, Ganseman, Tükel, De Schutter,
//! Van Brussel 1997): per actuated joint a finite Fourier series whose coefficients minimize
//! the condition number of the stacked base regressor ([`condition`]), within the joints'
//! limits and away from the loops' singular configurations.
//!
//! With ω = 2π f (f the base frequency) and harmonics l = 1..N, joint j moves as
//!
//! q_j(t) = q_j(0) + Σ_l a_jl/(lω) sin(lωt) + b_jl/(lω) (1 − cos(lωt)),
//! q̇_j(t) = Σ_l a_jl cos(lωt) + b_jl sin(lωt),
//!
//! and Σ_l a_jl = 0, Σ_l l b_jl = 0 make q̇_j(0) = q̈_j(0) = 0: the motion starts at rest at the
//! reference configuration and, periodic, is back there at rest after every whole period.
//! a_j1 and b_j1 follow from the others, so a joint has 2(N − 1) free coefficients.
//!
//! The search (Nelder–Mead, argmin) is over the coefficients' direction; their size is the
//! largest that keeps every constraint ([`Excitation`]): the limits that scale with it
//! (actuated positions, velocities, accelerations) are met exactly on the samples, the others
//! (passive and coupled joints' ranges and speeds, the loops' margin, loops that close) by
//! shrinking until they hold.

use std::cell::RefCell;
use std::fmt;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DMatrix;

use super::base::{BaseError, BaseParameters, Rng};
use super::standard::ClosedRegressor;
use crate::closed_chain::ClosedChain;
use crate::closure::{Assembly, Guess};
use crate::model::{JointType, Model};

/// Range of a joint without a position `<limit>` about its reference (the default of
/// [`Options::range`]): rad for a revolute joint, m for a prismatic one.
pub const RANGE_REVOLUTE: f64 = 1.0;
pub const RANGE_PRISMATIC: f64 = 0.1;
/// The loops' default margin: this fraction of J_p's smallest singular value at the reference.
pub const MARGIN_FRACTION: f64 = 0.25;
/// Samples per period per harmonic on which the search evaluates a trajectory.
const SAMPLES_PER_HARMONIC: usize = 20;
/// The largest motion of a joint between two samples written (rad or m).
const MAX_STEP: f64 = 0.5;
/// How much a trajectory shrinks per try when a constraint that does not scale with it fails.
const SHRINK: f64 = 0.7;
/// Smaller than this, a trajectory barely moves: none is found in that direction.
const MIN_SHRINK: f64 = 1e-4;
/// The most harmonics a joint's series may have (its search variables grow with it).
pub const MAX_HARMONICS: usize = 50;
/// Random directions the search picks its start from.
const STARTS: usize = 20;
/// The cost of a trajectory no constraint-keeping size was found for (a log condition number
/// no real one reaches).
const INFEASIBLE: f64 = 1e3;

/// What `loopdyn excite` is asked for.
#[derive(Clone, Debug)]
pub struct Options {
    /// Seconds; a whole number of periods of the base frequency.
    pub duration: f64,
    /// N ≥ 2.
    pub harmonics: usize,
    /// Hz (`None`: one period in `duration`).
    pub base_frequency: Option<f64>,
    /// rad/s or m/s, on top of the URDF's `<limit velocity>`.
    pub max_velocity: Option<f64>,
    /// rad/s² or m/s².
    pub max_acceleration: Option<f64>,
    /// For joints without a position `<limit>`: how far from the reference they may go.
    pub range: Option<f64>,
    /// J_p's smallest singular value kept above this (`None`: [`MARGIN_FRACTION`] of its
    /// value at the reference).
    pub loop_margin: Option<f64>,
    /// Nelder–Mead iterations.
    pub iterations: u64,
    pub seed: u64,
    /// Samples per second of the trajectory written: every constraint is checked on these.
    pub rate: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExciteError {
    /// An option out of its domain.
    Option(String),
    Base(BaseError),
    /// The reference configuration puts an actuated joint outside (or on the edge of) its range.
    NoRoom {
        joint: String,
        value: f64,
        range: (f64, f64),
    },
    /// The reference configuration is outside a passive joint's range, or no trajectory closes
    /// the loops with the margin.
    Infeasible(String),
    Optimizer(String),
}

impl fmt::Display for ExciteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExciteError::Option(why) => f.write_str(why),
            ExciteError::Base(e) => write!(f, "the base parameters: {e}"),
            ExciteError::NoRoom {
                joint,
                value,
                range: (lo, hi),
            } => write!(
                f,
                "joint '{joint}' is at {value} in the reference configuration, which leaves it no room in its range [{lo}, {hi}]: give a <loop:reference> inside the limits"
            ),
            ExciteError::Infeasible(why) => f.write_str(why),
            ExciteError::Optimizer(why) => write!(f, "the optimizer failed: {why}"),
        }
    }
}

impl std::error::Error for ExciteError {}

/// Per actuated joint, the finite Fourier series of the module's header.
#[derive(Clone, Debug, PartialEq)]
pub struct FourierSeries {
    /// ω = 2π f (rad/s).
    pub omega: f64,
    /// q_a(0): the reference configuration's actuated positions.
    pub start: Vec<f64>,
    /// a_jl and b_jl (rad/s or m/s), joint-major: `a[j][l - 1]`.
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
}

impl FourierSeries {
    /// The series of free coefficients `x` (per joint a_2..a_N then b_2..b_N; any further
    /// entries are ignored).
    fn from_free(omega: f64, start: &[f64], harmonics: usize, x: &[f64]) -> Self {
        let free = harmonics - 1;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for j in 0..start.len() {
            let xa = &x[2 * free * j..2 * free * j + free];
            let xb = &x[2 * free * j + free..2 * free * (j + 1)];
            let mut aj = vec![0.0; harmonics];
            let mut bj = vec![0.0; harmonics];
            aj[1..].copy_from_slice(xa);
            bj[1..].copy_from_slice(xb);
            aj[0] = -aj[1..].iter().sum::<f64>();
            bj[0] = -(2..=harmonics).map(|l| l as f64 * bj[l - 1]).sum::<f64>();
            a.push(aj);
            b.push(bj);
        }
        FourierSeries {
            omega,
            start: start.to_vec(),
            a,
            b,
        }
    }

    /// Each joint's displacement from the start scaled by its `s[j]`.
    fn scaled(&self, s: &[f64]) -> Self {
        let scale = |c: &Vec<Vec<f64>>| {
            c.iter()
                .zip(s)
                .map(|(r, s)| r.iter().map(|v| s * v).collect())
                .collect()
        };
        FourierSeries {
            omega: self.omega,
            start: self.start.clone(),
            a: scale(&self.a),
            b: scale(&self.b),
        }
    }

    /// q_a, q̇_a, q̈_a at `t`.
    pub fn state(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        for j in 0..self.start.len() {
            let (mut p, mut v, mut acc) = (self.start[j], 0.0, 0.0);
            for l in 1..=self.a[j].len() {
                let w = l as f64 * self.omega;
                let (s, c) = (w * t).sin_cos();
                let (a, b) = (self.a[j][l - 1], self.b[j][l - 1]);
                p += a / w * s + b / w * (1.0 - c);
                v += a * c + b * s;
                acc += w * (b * c - a * s);
            }
            q[j] = p;
            qd[j] = v;
            qdd[j] = acc;
        }
    }
}

/// What limits each actuated joint, and each joint the closure moves that has a `<limit>`.
#[derive(Clone, Debug)]
struct Bounds {
    /// Per actuated joint: position range, largest |q̇|, largest |q̈| (∞: none).
    actuated: Vec<((f64, f64), f64, f64)>,
    /// (tree joint, range, largest |q̇|) of each passive or coupled joint with a `<limit>`
    /// (an unbounded range or speed where it states none).
    passive: Vec<(usize, (f64, f64), f64)>,
    /// J_p's smallest singular value is kept above this.
    margin: f64,
}

/// An excitation trajectory and how it was found.
#[derive(Clone, Debug)]
pub struct Excitation {
    pub series: FourierSeries,
    /// The trajectory's [`condition`] number on the samples written (`Options::rate`).
    pub condition: f64,
    /// The same for the search's starting trajectory, for comparison.
    pub start_condition: f64,
    /// Trajectories the search evaluated.
    pub evaluations: u64,
    /// The loops' margin kept (J_p's smallest singular value), and the smallest reached.
    pub margin: f64,
    pub smallest_margin: f64,
    /// Sample times written: 0, 1/rate, ..., duration.
    pub times: Vec<f64>,
}

/// The closed chain walked along a trajectory: constraints checked, regressor rows stacked.
struct Walker<'a> {
    base: &'a BaseParameters,
    bounds: Bounds,
    chain: ClosedChain,
    reg: ClosedRegressor,
    /// Y_bᵀ Y_b of the samples walked (p × p: memory independent of their number).
    gram: DMatrix<f64>,
    /// The smallest loop margin of the last walk.
    smallest_margin: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl<'a> Walker<'a> {
    fn new(model: &Model, base: &'a BaseParameters, bounds: Bounds) -> Result<Self, ExciteError> {
        let assembly = Assembly::check(model)
            .map_err(|e| ExciteError::Base(BaseError::Assembly(e)))?
            .without_affine();
        let na = model.n_actuated();
        Ok(Walker {
            base,
            bounds,
            chain: ClosedChain::new(model.clone(), assembly),
            reg: ClosedRegressor::new(model, &base.theta),
            gram: DMatrix::zeros(base.base.len(), base.base.len()),
            smallest_margin: f64::INFINITY,
            q: vec![0.0; na],
            qd: vec![0.0; na],
            qdd: vec![0.0; na],
        })
    }

    /// Per actuated joint, the largest factor (≤ `cap[j]`) by which its displacement in
    /// `series` stays in its range and below its velocity and acceleration limits at `times`:
    /// each joint's own limits bound only its own coefficients.
    fn linear_scale(&mut self, series: &FourierSeries, times: &[f64], cap: &[f64]) -> Vec<f64> {
        let mut s = cap.to_vec();
        for &t in times {
            series.state(t, &mut self.q, &mut self.qd, &mut self.qdd);
            for (j, &((lo, hi), v, a)) in self.bounds.actuated.iter().enumerate() {
                let d = self.q[j] - series.start[j];
                if d > 0.0 {
                    s[j] = s[j].min((hi - series.start[j]) / d);
                } else if d < 0.0 {
                    s[j] = s[j].min((lo - series.start[j]) / d);
                }
                if self.qd[j] != 0.0 {
                    s[j] = s[j].min(v / self.qd[j].abs());
                }
                if self.qdd[j] != 0.0 {
                    s[j] = s[j].min(a / self.qdd[j].abs());
                }
            }
        }
        s
    }

    /// Walks `series` along `times`: whether the loops close with their margin and the passive
    /// joints stay in range; with `rows`, Y_bᵀ Y_b of the samples in `self.gram`.
    fn walk(&mut self, series: &FourierSeries, times: &[f64], rows: bool) -> bool {
        let na = self.q.len();
        self.gram.fill(0.0);
        self.chain.cws.reset();
        self.smallest_margin = f64::INFINITY;
        for &t in times {
            series.state(t, &mut self.q, &mut self.qd, &mut self.qdd);
            let x = (&self.q[..], &self.qd[..], &self.qdd[..]);
            if self.chain.inverse_dynamics(x, Guess::Stream).is_err() {
                return false;
            }
            let margin = self.chain.cws.loop_margin();
            self.smallest_margin = self.smallest_margin.min(margin);
            if margin < self.bounds.margin {
                return false;
            }
            let (q, qd) = (&self.chain.cws.q, &self.chain.cws.qd);
            if self
                .bounds
                .passive
                .iter()
                .any(|&(i, (lo, hi), v)| !(lo..=hi).contains(&q[i - 1]) || qd[i - 1].abs() > v)
            {
                return false;
            }
            if rows {
                self.reg.compute_at(&mut self.chain);
                let y = &self.reg.y;
                for (c, bc) in self.base.base.iter().enumerate() {
                    for (r, br) in self.base.base.iter().enumerate().skip(c) {
                        let g: f64 = (0..na).map(|a| y[(a, bc.kept)] * y[(a, br.kept)]).sum();
                        self.gram[(r, c)] += g;
                    }
                }
            }
        }
        true
    }

    /// `series` with each joint at `fraction` of the largest size its own limits allow at
    /// `times` (and at most `cap`), all shrunk together if a constraint across joints fails;
    /// its sizes and condition number (`None`: none found, or a joint that cannot move).
    fn fit(
        &mut self,
        series: &FourierSeries,
        times: &[f64],
        cap: &[f64],
        fraction: &[f64],
    ) -> Option<(Vec<f64>, f64)> {
        let s: Vec<f64> = self
            .linear_scale(series, times, cap)
            .iter()
            .zip(fraction)
            .map(|(s, f)| s * f)
            .collect();
        if !s.iter().all(|s| *s > 0.0 && s.is_finite()) {
            return None;
        }
        let at = |f: f64| s.iter().map(|s| f * s).collect::<Vec<_>>();
        if self.walk(&series.scaled(&s), times, true) {
            return Some((s, gram_condition(&self.gram)));
        }
        // Shrunk until the constraints hold, then grown back by bisection to near where they
        // stop holding (within 1 %).
        let (mut good, mut bad) = (SHRINK, 1.0);
        while !self.walk(&series.scaled(&at(good)), times, false) {
            bad = good;
            good *= SHRINK;
            if good < MIN_SHRINK {
                return None;
            }
        }
        while bad - good > 0.01 * good {
            let mid = 0.5 * (good + bad);
            if self.walk(&series.scaled(&at(mid)), times, false) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        let s = at(good);
        self.walk(&series.scaled(&s), times, true);
        Some((s, gram_condition(&self.gram)))
    }
}

/// The condition number of `y` with its columns scaled to unit norm (∞ for a zero column or
/// a rank-deficient `y`).
fn scaled_condition(y: &DMatrix<f64>) -> f64 {
    let mut y = y.clone();
    for mut c in y.column_iter_mut() {
        let n = c.norm();
        if !(n > 0.0 && n.is_finite()) {
            return f64::INFINITY;
        }
        c.unscale_mut(n);
    }
    let s = y.singular_values();
    let (hi, lo) = (s.max(), s.min());
    if lo > 0.0 { hi / lo } else { f64::INFINITY }
}

/// [`scaled_condition`] of Y from G = YᵀY (its lower triangle): the square root of the scaled
/// G's eigenvalue ratio (exact to rounding for condition numbers up to ~1e7; beyond, it is
/// large either way).
fn gram_condition(gram: &DMatrix<f64>) -> f64 {
    let p = gram.nrows();
    let d: Vec<f64> = (0..p).map(|i| gram[(i, i)].sqrt()).collect();
    if d.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
        return f64::INFINITY;
    }
    let g = DMatrix::from_fn(p, p, |i, j| {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        gram[(r, c)] / (d[i] * d[j])
    });
    let e = g.symmetric_eigenvalues();
    let (hi, lo) = (e.max(), e.min());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// The condition number (columns at unit norm) of the base regressor stacked over the
/// closed-chain states (q_a, q̇_a, q̈_a) given, each reached from the one before: the measure
/// `excite` minimizes and `identify` reports. `None` if some state does not close the loops.
pub fn condition(
    model: &Model,
    base: &BaseParameters,
    states: &[(Vec<f64>, Vec<f64>, Vec<f64>)],
) -> Option<f64> {
    let mut chain = ClosedChain::check(model.clone()).ok()?;
    let mut reg = ClosedRegressor::new(model, &base.theta);
    let na = model.n_actuated();
    let mut y = DMatrix::zeros(states.len() * na, base.base.len());
    for (k, (q, qd, qdd)) in states.iter().enumerate() {
        chain.inverse_dynamics((q, qd, qdd), Guess::Stream).ok()?;
        reg.compute_at(&mut chain);
        for (c, b) in base.base.iter().enumerate() {
            for a in 0..na {
                y[(k * na + a, c)] = reg.y[(a, b.kept)];
            }
        }
    }
    Some(scaled_condition(&y))
}

/// The smallest loop margin (J_p's smallest singular value, ∞ without loops) over the
/// closed-chain states given, each reached from the one before: what `excite` keeps above
/// [`Options::loop_margin`]. `None` if some state does not close the loops.
pub fn loop_margin(model: &Model, states: &[(Vec<f64>, Vec<f64>, Vec<f64>)]) -> Option<f64> {
    let assembly = Assembly::check(model).ok()?.without_affine();
    let mut chain = ClosedChain::new(model.clone(), assembly);
    let mut smallest = f64::INFINITY;
    for (q, qd, qdd) in states {
        chain.inverse_dynamics((q, qd, qdd), Guess::Stream).ok()?;
        smallest = smallest.min(chain.cws.loop_margin());
    }
    Some(smallest)
}

/// The series of the search's variables `x` and each joint's size as a fraction of its largest
/// (the last n_a entries of `x`, z ↦ e^−|z|: a joint need not move as much as its limits allow,
/// since the condition number of unit-norm columns depends on the motion's size).
fn sized(omega: f64, start: &[f64], harmonics: usize, x: &[f64]) -> (FourierSeries, Vec<f64>) {
    let na = start.len();
    let series = FourierSeries::from_free(omega, start, harmonics, x);
    let size = x[x.len() - na..].iter().map(|z| (-z.abs()).exp()).collect();
    (series, size)
}

/// The search's objective: ln of the condition number of the trajectory of free coefficients
/// `x` at its largest constraint-keeping size.
struct Objective<'a, 'b> {
    walker: &'b RefCell<Walker<'a>>,
    omega: f64,
    start: &'b [f64],
    harmonics: usize,
    grid: &'b [f64],
    evaluations: std::cell::Cell<u64>,
}

impl CostFunction for Objective<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        self.evaluations.set(self.evaluations.get() + 1);
        let (series, size) = sized(self.omega, self.start, self.harmonics, x);
        let cap = vec![f64::INFINITY; size.len()];
        let fitted = self
            .walker
            .borrow_mut()
            .fit(&series, self.grid, &cap, &size);
        Ok(match fitted {
            Some((_, c)) if c.is_finite() => c.ln(),
            _ => INFEASIBLE,
        })
    }
}

/// The joints' bounds from the description and `o`; errors for a reference outside them.
fn bounds(model: &Model, chain_q: &[f64], o: &Options, margin: f64) -> Result<Bounds, ExciteError> {
    let d = model.description();
    let mut actuated = Vec::new();
    for &i in model.actuated() {
        let name = &model.joint_names()[i - 1];
        let limit = d.joints[model.description_joint(i)].limit;
        let q0 = chain_q[i - 1];
        let range = o
            .range
            .unwrap_or(if model.joint_type(i) == JointType::Prismatic {
                RANGE_PRISMATIC
            } else {
                RANGE_REVOLUTE
            });
        let (lo, hi) = limit.position.unwrap_or((q0 - range, q0 + range));
        if !(lo < q0 && q0 < hi) {
            return Err(ExciteError::NoRoom {
                joint: name.clone(),
                value: q0,
                range: (lo, hi),
            });
        }
        // Half a radian (or metre) per sample at most: samples further apart would not follow
        // one continuous motion of the loops.
        let v = limit
            .velocity
            .unwrap_or(f64::INFINITY)
            .min(o.max_velocity.unwrap_or(f64::INFINITY))
            .min(MAX_STEP * o.rate);
        let a = o.max_acceleration.unwrap_or(f64::INFINITY);
        actuated.push(((lo, hi), v, a));
    }
    // Every joint the closure moves: passive and coupled (mimic) ones alike.
    let mut passive = Vec::new();
    for i in (1..=model.n()).filter(|i| !model.actuated().contains(i)) {
        let limit = d.joints[model.description_joint(i)].limit;
        if limit.position.is_none() && limit.velocity.is_none() {
            continue;
        }
        let (lo, hi) = limit.position.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let q0 = chain_q[i - 1];
        if !(lo..=hi).contains(&q0) {
            return Err(ExciteError::Infeasible(format!(
                "joint '{}' is at {q0} in the reference configuration, outside its <limit> [{lo}, {hi}]",
                model.joint_names()[i - 1]
            )));
        }
        passive.push((i, (lo, hi), limit.velocity.unwrap_or(f64::INFINITY)));
    }
    Ok(Bounds {
        actuated,
        passive,
        margin,
    })
}

fn check_options(o: &Options) -> Result<f64, ExciteError> {
    let bad = |why: String| Err(ExciteError::Option(why));
    if !(o.duration > 0.0 && o.duration.is_finite()) {
        return bad(format!(
            "--duration {}: must be a positive time (s)",
            o.duration
        ));
    }
    if o.harmonics < 2 {
        return bad(format!(
            "--harmonics {}: must be at least 2 (starting and ending at rest takes two coefficients of every joint)",
            o.harmonics
        ));
    }
    if o.harmonics > MAX_HARMONICS {
        return bad(format!(
            "--harmonics {}: at most {MAX_HARMONICS}",
            o.harmonics
        ));
    }
    if !(o.rate > 0.0 && o.rate.is_finite()) {
        return bad(format!(
            "--rate {}: must be a positive frequency (Hz)",
            o.rate
        ));
    }
    let samples = o.duration * o.rate;
    if (samples - samples.round()).abs() > 1e-9 * samples.max(1.0) {
        return bad(format!(
            "--duration {} s at --rate {} Hz is {samples} samples: it must be a whole number of them, so that the last sample is the end at rest",
            o.duration, o.rate
        ));
    }
    let f = o.base_frequency.unwrap_or(1.0 / o.duration);
    if !(f > 0.0 && f.is_finite()) {
        return bad(format!(
            "--base-frequency {f}: must be a positive frequency (Hz)"
        ));
    }
    let periods = o.duration * f;
    if periods < 0.5 || (periods - periods.round()).abs() > 1e-9 * periods.max(1.0) {
        return bad(format!(
            "--duration {} s is {periods} periods of the base frequency {f} Hz: it must be a whole number of them, so that the motion ends at rest",
            o.duration
        ));
    }
    let top = o.harmonics as f64 * f;
    if top >= o.rate / 2.0 {
        return bad(format!(
            "the highest harmonic ({top} Hz) is not below half the rate ({} Hz)",
            o.rate
        ));
    }
    for (name, v) in [
        ("--max-velocity", o.max_velocity),
        ("--max-acceleration", o.max_acceleration),
        ("--range", o.range),
        ("--loop-margin", o.loop_margin),
    ] {
        if let Some(v) = v
            && !(v > 0.0 && v.is_finite())
        {
            return bad(format!("{name} {v}: must be a positive number"));
        }
    }
    if samples > 1e8 {
        return bad(format!(
            "--duration × --rate = {samples} samples: more than the 1e8 a trajectory file may have"
        ));
    }
    Ok(f)
}

/// The excitation trajectory for `model` (its gravity included): see the module's header.
pub fn excite(model: &Model, o: &Options) -> Result<Excitation, ExciteError> {
    excite_observed(model, o, |_| {})
}

/// Calls its function with the search's iteration count after every iteration.
struct Progress<F>(F);

impl<F: FnMut(u64), I: State> argmin::core::observers::Observe<I> for Progress<F> {
    fn observe_iter(&mut self, state: &I, _: &argmin::core::KV) -> Result<(), argmin::core::Error> {
        (self.0)(state.get_iter());
        Ok(())
    }
}

/// [`excite`], telling `on_iteration` how many search iterations are done (of
/// [`Options::iterations`]) as it goes.
pub fn excite_observed(
    model: &Model,
    o: &Options,
    on_iteration: impl FnMut(u64) + 'static,
) -> Result<Excitation, ExciteError> {
    let f = check_options(o)?;
    let na = model.n_actuated();
    if na == 0 {
        return Err(ExciteError::Option(
            "the robot has no actuated joint: nothing to excite".into(),
        ));
    }
    let base = BaseParameters::of(model).map_err(ExciteError::Base)?;
    let omega = std::f64::consts::TAU * f;
    // The reference, and the loops' margin there.
    let mut probe = Walker::new(
        model,
        &base,
        Bounds {
            actuated: Vec::new(),
            passive: Vec::new(),
            margin: 0.0,
        },
    )?;
    let start: Vec<f64> = model
        .actuated()
        .iter()
        .map(|&i| probe.chain.assembly.reference_q[i - 1])
        .collect();
    let zero = vec![0.0; na];
    probe
        .chain
        .inverse_dynamics((&start, &zero, &zero), Guess::Stream)
        .map_err(|e| ExciteError::Infeasible(format!("the reference configuration: {e}")))?;
    let reference_q = probe.chain.cws.q.clone();
    let at_reference = probe.chain.cws.loop_margin();
    // Without loops (∞) there is nothing to keep away from.
    let margin = match o.loop_margin {
        Some(m) => m,
        None if at_reference.is_finite() => MARGIN_FRACTION * at_reference,
        None => 0.0,
    };
    if margin >= at_reference && at_reference.is_finite() {
        return Err(ExciteError::Infeasible(format!(
            "--loop-margin {margin}: the loops' margin (J_p's smallest singular value) is only {at_reference:.3e} at the reference configuration"
        )));
    }
    let bounds = bounds(model, &reference_q, o, margin)?;
    let walker = RefCell::new(Walker::new(model, &base, bounds)?);

    let period = 1.0 / f;
    let m = (SAMPLES_PER_HARMONIC * o.harmonics).max(60);
    let grid: Vec<f64> = (0..m).map(|k| period * k as f64 / m as f64).collect();
    let dim = 2 * (o.harmonics - 1) * na;
    let objective = Objective {
        walker: &walker,
        omega,
        start: &start,
        harmonics: o.harmonics,
        grid: &grid,
        evaluations: Default::default(),
    };
    // The search starts from the best of a few directions: each joint on a harmonic of its
    // own (a multi-sine, which keeps the joints' motions apart), and random ones with
    // coefficients falling off as 1/l (smooth motions).
    let mut rng = Rng(o.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let free = o.harmonics - 1;
    // Coefficients, then each joint's size variable (0: as large as its limits allow).
    let mut multi_sine = vec![0.0; dim + na];
    for j in 0..na {
        multi_sine[2 * free * j + j % free] = 1.0;
    }
    let mut x0 = Vec::new();
    let mut x0_cost = f64::INFINITY;
    for k in 0..STARTS {
        let x: Vec<f64> = if k == 0 {
            multi_sine.clone()
        } else {
            (0..dim + na)
                .map(|k| {
                    if k < dim {
                        rng.symmetric() / (2 + k % free) as f64
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let c = objective
            .cost(&x)
            .map_err(|e| ExciteError::Optimizer(e.to_string()))?;
        if x0.is_empty() || c < x0_cost {
            (x0, x0_cost) = (x, c);
        }
    }
    let mut simplex = vec![x0.clone()];
    for k in 0..dim + na {
        let mut x = x0.clone();
        x[k] += if k < dim {
            0.5 / (2 + k % free) as f64
        } else {
            0.5
        };
        simplex.push(x);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| ExciteError::Optimizer(e.to_string()))?;
    let result = Executor::new(objective, solver)
        .configure(|s| s.max_iters(o.iterations))
        .add_observer(
            Progress(on_iteration),
            argmin::core::observers::ObserverMode::Always,
        )
        .run()
        .map_err(|e| ExciteError::Optimizer(e.to_string()))?;
    let best = result
        .state()
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| x0.clone());
    let evaluations = result
        .problem()
        .problem
        .as_ref()
        .map_or(0, |p| p.evaluations.get());

    // The samples written: every constraint at each of them.
    let samples = (o.duration * o.rate).round() as usize;
    let times: Vec<f64> = (0..=samples).map(|k| k as f64 / o.rate).collect();
    let mut w = walker.borrow_mut();
    let (unbounded, whole) = (vec![f64::INFINITY; na], vec![1.0; na]);
    let mut final_fit = |x: &[f64]| {
        let (unit, size) = sized(omega, &start, o.harmonics, x);
        let (s, _) = w.fit(&unit, &grid, &unbounded, &size)?;
        let (s, c) = w.fit(&unit, &times, &s, &whole)?;
        Some((unit.scaled(&s), c, w.smallest_margin))
    };
    let (start_series, start_condition, _) = final_fit(&x0).ok_or_else(|| {
        ExciteError::Infeasible(
            "no trajectory about the reference configuration keeps the loops closed with their margin and the passive joints within their limits".into(),
        )
    })?;
    let (series, condition, smallest_margin) = match final_fit(&best) {
        Some(found) if found.1 <= start_condition => found,
        _ => (start_series, start_condition, f64::NAN),
    };
    if !condition.is_finite() {
        return Err(ExciteError::Infeasible(
            "no motion within these limits excites every base parameter (the base regressor stays rank deficient): allow more motion".into(),
        ));
    }
    let smallest_margin = if smallest_margin.is_nan() {
        w.walk(&series, &times, false);
        w.smallest_margin
    } else {
        smallest_margin
    };
    Ok(Excitation {
        series,
        condition,
        start_condition,
        evaluations,
        margin,
        smallest_margin,
        times,
    })
}
