//! Solving the closure for one sample: passive positions by Newton's method, then velocities and
//! accelerations from the constraint Jacobian, and W.

use nalgebra::DMatrix;

use super::{ClosureError, Coupled};
use crate::dynamics::workspace::world_axis;
use crate::dynamics::{Workspace, forward_kinematics};
use crate::linalg::Lstsq;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::Motion;

const MAX_ITER: usize = 50;
/// Residual (m, rad) below which the loops count as closed at once (rounding level)...
const CLOSED: f64 = 1e-14;
/// ... and below which they do after one more Newton step (which squares it).
const NEARLY_CLOSED: f64 = 1e-10;
/// Largest Newton step (rad or m): keeps a poor start from jumping to another assembly branch.
const MAX_STEP: f64 = 0.5;
/// Largest change of an actuated joint per continuation step from the reference configuration.
const CONTINUATION_STEP: f64 = 0.2;

/// Where Newton starts.
#[derive(Clone, Copy, Debug)]
pub enum Guess<'a> {
    /// From the previous sample of this workspace, extrapolated along W (a stream), or, for the
    /// first sample, by continuation from the configuration found closed at load.
    Stream,
    /// From these passive positions (a full joint vector; only passive entries are read).
    Passive(&'a [f64]),
    /// From a solution already found: for `S = Dual`, Newton's steps then carry the tangent.
    Exact(&'a [f64]),
    /// At a solution already found whose positions carry no tangent (only velocities or
    /// accelerations are seeded): no Newton step at all, the constraint Jacobian is evaluated
    /// there once.
    Solved(&'a [f64]),
}

/// Scratch and results of [`solve`]; holds the previous sample of a stream.
#[derive(Clone, Debug)]
pub struct ClosureWorkspace<S: Scalar = f64> {
    /// Every tree joint's position, velocity and acceleration.
    pub q: Vec<S>,
    pub qd: Vec<S>,
    pub qdd: Vec<S>,
    /// W = ∂q/∂q_a (n × n_a), the paper's eq. 6.
    pub w: DMatrix<S>,
    /// W's nonzeros row by row, gathered wherever W is set: (actuated index, value). An
    /// actuated, mimic or parallelogram joint's row has one or two, so W q̇_a, Wᵀτ and every
    /// inertial η cost that rather than n × n_a. Capacity n × n_a from the start.
    w_row_start: Vec<usize>,
    w_rows: Vec<(usize, S)>,
    /// Whether `w` (with its rows and ∂q_p/∂q_a) holds a constant W — explicit couplings
    /// only, or an affine closure — that later samples keep without rebuilding it.
    w_fixed: bool,
    /// ‖closure residual‖∞ at the solution (m or rad).
    pub residual: f64,
    pub iterations: usize,
    x_pa: DMatrix<S>,
    jac: DMatrix<S>,
    r: DMatrix<S>,
    jp: DMatrix<S>,
    ja: DMatrix<S>,
    neg_ja: DMatrix<S>,
    delta: DMatrix<S>,
    bias: DMatrix<S>,
    y: DMatrix<S>,
    ls: Lstsq<S>,
    ls_vel: Lstsq<S>,
    axis_w: Vec<Motion<S>>,
    vel_w: Vec<Motion<S>>,
    acc_w: Vec<Motion<S>>,
    /// The previous sample of the stream: its q, its ∂q_p/∂q_a, and whether there is one.
    prev_q: Vec<f64>,
    prev_x: DMatrix<f64>,
    has_prev: bool,
    qa_step: Vec<S>,
}

impl<S: Scalar> ClosureWorkspace<S> {
    pub fn new(model: &Model<S>) -> Self {
        let c = &model.closure;
        let (n, na, np) = (model.n(), c.actuated.len(), c.passive.len());
        let rows: usize = c.loops.iter().map(|l| l.rows()).sum();
        ClosureWorkspace {
            q: vec![S::zero(); n],
            qd: vec![S::zero(); n],
            qdd: vec![S::zero(); n],
            w: DMatrix::zeros(n, na),
            w_row_start: vec![0; n + 1],
            w_rows: Vec::with_capacity(n * na),
            w_fixed: false,
            residual: 0.0,
            iterations: 0,
            x_pa: DMatrix::zeros(np, na),
            jac: DMatrix::zeros(rows, n),
            r: DMatrix::zeros(rows, 1),
            jp: DMatrix::zeros(rows, np),
            ja: DMatrix::zeros(rows, na),
            neg_ja: DMatrix::zeros(rows, na),
            delta: DMatrix::zeros(np, 1),
            bias: DMatrix::zeros(rows, 1),
            y: DMatrix::zeros(np, 1),
            ls: Lstsq::new(rows, np, 1),
            ls_vel: Lstsq::new(rows, np, na.max(1)),
            axis_w: vec![Motion::zero(); n + 1],
            vel_w: vec![Motion::zero(); n + 1],
            acc_w: vec![Motion::zero(); n + 1],
            prev_q: vec![0.0; n],
            prev_x: DMatrix::zeros(np, na),
            has_prev: false,
            qa_step: vec![S::zero(); na],
        }
    }

    /// Forgets the stream: the next [`Guess::Stream`] starts again from the reference.
    pub fn reset(&mut self) {
        self.has_prev = false;
    }

    /// ∂q_p/∂q_a (n_p × n_a) at the last solution.
    pub fn passive_jacobian(&self) -> &DMatrix<S> {
        &self.x_pa
    }

    /// The nonzeros (actuated index, value) of row `i` of W (tree joint `i + 1`).
    pub fn w_row(&self, i: usize) -> &[(usize, S)] {
        &self.w_rows[self.w_row_start[i]..self.w_row_start[i + 1]]
    }

    /// τ_c = Wᵀ τ_tree (eq. 7).
    pub fn project(&self, tau_tree: &[S], tau_c: &mut [S]) {
        tau_c.fill(S::zero());
        for (i, t) in tau_tree.iter().enumerate() {
            for &(a, w) in self.w_row(i) {
                tau_c[a] += w * *t;
            }
        }
    }

    fn gather_w_rows(&mut self) {
        self.w_rows.clear();
        for i in 0..self.w.nrows() {
            self.w_row_start[i] = self.w_rows.len();
            for a in 0..self.w.ncols() {
                let x = self.w[(i, a)];
                if x.re() != 0.0 || x.tangent() != 0.0 {
                    self.w_rows.push((a, x));
                }
            }
        }
        self.w_row_start[self.w.nrows()] = self.w_rows.len();
    }
}

fn set_coupled<S: Scalar>(coupled: &[Coupled], independent: &[usize], q: &mut [S]) {
    for c in coupled {
        let mut v = S::from_f64(c.offset);
        for (k, &j) in independent.iter().enumerate() {
            if c.coef[k] != 0.0 {
                v += q[j - 1] * c.coef[k];
            }
        }
        q[c.joint - 1] = v;
    }
}

/// `q` = `q0` (every tree joint), with the actuated joints at `qa`.
fn start_at<S: Scalar>(actuated: &[usize], q0: &[f64], qa: &[S], q: &mut [S]) {
    for (v, x) in q.iter_mut().zip(q0) {
        *v = S::from_f64(*x);
    }
    for (k, &j) in actuated.iter().enumerate() {
        q[j - 1] = qa[k];
    }
}

/// Keeps this sample (its q and ∂q_p/∂q_a) as the start of the stream's next one.
fn remember<S: Scalar>(cws: &mut ClosureWorkspace<S>) {
    for (p, v) in cws.prev_q.iter_mut().zip(&cws.q) {
        *p = v.re();
    }
    for (p, v) in cws.prev_x.iter_mut().zip(cws.x_pa.iter()) {
        *p = v.re();
    }
    cws.has_prev = true;
}

/// Solves the closure at actuated positions `qa`, velocities `qda`, accelerations `qdda`
/// (URDF order of the actuated joints). Results are in `cws`; `ws` is left with the tree's
/// poses at the solution, which the RNEA that follows reuses.
pub fn solve<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    qa: &[S],
    qda: &[S],
    qdda: &[S],
    guess: Guess,
) -> Result<(), ClosureError> {
    let c = &model.closure;
    let na = c.actuated.len();
    let independent = &c.independent[..];

    if c.loops.is_empty() {
        for (k, &j) in c.actuated.iter().enumerate() {
            cws.q[j - 1] = qa[k];
        }
        set_coupled(&c.coupled, independent, &mut cws.q);
        forward_kinematics(model, ws, &cws.q);
        cws.residual = 0.0;
        cws.iterations = 0;
    } else if affine_sample(model, cws, ws, qa, qda, qdda) {
        // Whatever the guess: the affine solution is exact, tangents of q_a included.
        return Ok(());
    } else {
        match guess {
            Guess::Exact(q0) | Guess::Passive(q0) => {
                start_at(&c.actuated, q0, qa, &mut cws.q);
                // From a converged value, one Newton step makes the tangent exact:
                // x' = −J⁺ ∂r/∂p up to the (rounding-level) residual.
                let polish = if matches!(guess, Guess::Exact(_)) {
                    1
                } else {
                    0
                };
                let r = newton(model, cws, ws, independent, polish);
                match r {
                    Err(_) if matches!(guess, Guess::Passive(_)) => {
                        continuation(model, cws, ws, independent, &c.reference_q, None, qa)?;
                    }
                    r => r?,
                }
            }
            Guess::Solved(q0) => {
                start_at(&c.actuated, q0, qa, &mut cws.q);
                set_coupled(&c.coupled, independent, &mut cws.q);
                cws.residual = jacobian(model, cws, ws, independent);
                cws.iterations = 0;
            }
            Guess::Stream if cws.has_prev => {
                // Moved out and back (no allocation) so that `cws` can be borrowed mutably.
                let (q_prev, x_prev) = (
                    std::mem::take(&mut cws.prev_q),
                    std::mem::replace(&mut cws.prev_x, DMatrix::zeros(0, 0)),
                );
                let r = continuation(model, cws, ws, independent, &q_prev, Some(&x_prev), qa);
                (cws.prev_q, cws.prev_x) = (q_prev, x_prev);
                r?
            }
            Guess::Stream => continuation(model, cws, ws, independent, &c.reference_q, None, qa)?,
        }
    }

    velocity_map(model, cws)?;
    for i in 0..model.n() {
        let mut v = S::zero();
        let mut a = S::zero();
        for &(k, w) in cws.w_row(i) {
            v += w * qda[k];
            a += w * qdda[k];
        }
        cws.qd[i] = v;
        cws.qdd[i] = a;
    }
    if !c.loops.is_empty() {
        // q̈ = W q̈_a plus the part that keeps the loops closed: J_p q̈_p = −J̇q̇.
        bias_acceleration(model, cws, ws);
        for i in 0..cws.bias.nrows() {
            cws.bias[(i, 0)] = -cws.bias[(i, 0)];
        }
        // J_p is the matrix `velocity_map` just factored.
        cws.ls_vel.solve_again(&cws.bias, &mut cws.y);
        for (k, &j) in c.passive.iter().enumerate() {
            cws.qdd[j - 1] += cws.y[(k, 0)];
        }
        for cp in &c.coupled {
            let mut a = S::zero();
            for k in 0..c.passive.len() {
                a += cws.y[(k, 0)] * cp.coef[na + k];
            }
            cws.qdd[cp.joint - 1] += a;
        }
    }
    remember(cws);
    Ok(())
}

/// From a closed configuration `start` (with ∂q_p/∂q_a there, if known) to `qa` in steps no
/// larger than [`CONTINUATION_STEP`], each predicted along W and corrected by Newton, so that the
/// solution stays on the assembly branch of `start`. A stream's next sample is one step.
fn continuation<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    independent: &[usize],
    start: &[f64],
    x_start: Option<&DMatrix<f64>>,
    qa: &[S],
) -> Result<(), ClosureError> {
    let c = &model.closure;
    let span = c
        .actuated
        .iter()
        .enumerate()
        .map(|(k, &j)| (qa[k].re() - start[j - 1]).abs())
        .fold(0.0, f64::max);
    let steps = ((span / CONTINUATION_STEP).ceil() as usize).max(1);
    for (v, x) in cws.q.iter_mut().zip(start) {
        *v = S::from_f64(*x);
    }
    match x_start {
        Some(x) => {
            for (d, v) in cws.x_pa.iter_mut().zip(x.iter()) {
                *d = S::from_f64(*v);
            }
        }
        None => {
            jacobian(model, cws, ws, independent);
            velocity_map(model, cws)?;
        }
    }
    for s in 1..=steps {
        let t = s as f64 / steps as f64;
        for (k, &j) in c.actuated.iter().enumerate() {
            cws.qa_step[k] = S::from_f64(start[j - 1]) + (qa[k] - S::from_f64(start[j - 1])) * t;
        }
        if s > 1 {
            velocity_map(model, cws)?;
        }
        for (k, &j) in c.passive.iter().enumerate() {
            let mut dv = S::zero();
            for (l, &a) in c.actuated.iter().enumerate() {
                dv += cws.x_pa[(k, l)] * (cws.qa_step[l] - cws.q[a - 1]);
            }
            cws.q[j - 1] += dv;
        }
        for (k, &j) in c.actuated.iter().enumerate() {
            cws.q[j - 1] = cws.qa_step[k];
        }
        newton(model, cws, ws, independent, 0)?;
    }
    Ok(())
}

/// Newton's method on the passive positions in `cws.q` (actuated entries already set).
fn newton<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    independent: &[usize],
    polish: usize,
) -> Result<(), ClosureError> {
    let np = model.closure.passive.len();
    let mut res = f64::INFINITY;
    let mut extra = 0;
    for iter in 0..MAX_ITER {
        set_coupled(&model.closure.coupled, independent, &mut cws.q);
        res = jacobian(model, cws, ws, independent);
        if !res.is_finite() {
            break;
        }
        if (res <= CLOSED || (res <= NEARLY_CLOSED && extra > 0)) && iter >= polish {
            cws.residual = res;
            cws.iterations = iter;
            return closed_tangent(cws);
        }
        if res <= NEARLY_CLOSED {
            extra += 1;
        }
        for i in 0..cws.r.nrows() {
            cws.r[(i, 0)] = -cws.r[(i, 0)];
        }
        cws.ls
            .solve(&cws.jp, &cws.r, &mut cws.delta)
            .map_err(|e| ClosureError::Singular {
                rank: e.rank,
                needed: np,
                ratio: e.ratio,
            })?;
        let big = (0..np)
            .map(|k| cws.delta[(k, 0)].re().abs())
            .fold(0.0, f64::max);
        let scale = if big > MAX_STEP {
            S::from_f64(MAX_STEP / big)
        } else {
            S::one()
        };
        for (k, &j) in model.closure.passive.iter().enumerate() {
            cws.q[j - 1] += cws.delta[(k, 0)] * scale;
        }
        if big < 1e-15 && res <= 1e-9 && iter >= polish {
            // Converged to rounding: the residual is as small as this scale of robot allows.
            forward_kinematics(model, ws, &cws.q);
            cws.residual = res;
            cws.iterations = iter + 1;
            return closed_tangent(cws);
        }
    }
    Err(ClosureError::NoConvergence {
        residual: res,
        iterations: MAX_ITER,
    })
}

/// With a seeded parameter, the loops must stay closed to first order too.
fn closed_tangent<S: Scalar>(cws: &ClosureWorkspace<S>) -> Result<(), ClosureError> {
    let rate = (0..cws.r.nrows())
        .map(|i| cws.r[(i, 0)].tangent().abs())
        .fold(0.0, f64::max);
    if rate > 1e-8 {
        Err(ClosureError::OpensLoop { rate })
    } else {
        Ok(())
    }
}

/// Residual `cws.r` and the reduced Jacobians `cws.jp` (passive) and `cws.ja` (actuated), with
/// coupled joints substituted, at `cws.q`; returns the residual's largest entry.
fn jacobian<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    independent: &[usize],
) -> f64 {
    let c = &model.closure;
    let n = model.n();
    let res = residual(model, cws, ws);
    for i in 1..=n {
        cws.axis_w[i] = world_axis(model, &ws.x_world[i], i);
    }
    let zero = Motion::zero();
    let mut row = 0;
    for l in &c.loops {
        let xp = ws.x_world[l.parent.0].compose(&l.parent.1);
        let xc = ws.x_world[l.child.0].compose(&l.child.1);
        let pose = l.pose(&xp, &xc);
        let rows = l.rows();
        for j in 1..=n {
            let on_p = l.parent.0 > 0 && model.topology.supports(j, l.parent.0);
            let on_c = l.child.0 > 0 && model.topology.supports(j, l.child.0);
            if !on_p && !on_c {
                for e in 0..rows {
                    cws.jac[(row + e, j - 1)] = S::zero();
                }
                continue;
            }
            let mp = if on_p { cws.axis_w[j] } else { zero };
            let mc = if on_c { cws.axis_w[j] } else { zero };
            let col = l.residual::<false>(&pose, &mp, &zero, &mc, &zero);
            for (k, jet) in col.iter().enumerate().take(rows / 3) {
                for e in 0..3 {
                    cws.jac[(row + 3 * k + e, j - 1)] = jet.d[e];
                }
            }
        }
        row += rows;
    }
    let na = c.actuated.len();
    for r in 0..row {
        for (k, &j) in independent.iter().enumerate() {
            let mut v = cws.jac[(r, j - 1)];
            for cp in &c.coupled {
                if cp.coef[k] != 0.0 {
                    v += cws.jac[(r, cp.joint - 1)] * cp.coef[k];
                }
            }
            if k < na {
                cws.ja[(r, k)] = v;
            } else {
                cws.jp[(r, k - na)] = v;
            }
        }
    }
    res
}

/// The loops' residual `cws.r` at `cws.q` (poses into `ws`); returns its largest entry.
fn residual<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
) -> f64 {
    forward_kinematics(model, ws, &cws.q);
    let zero = Motion::zero();
    let mut row = 0;
    for l in &model.closure.loops {
        let xp = ws.x_world[l.parent.0].compose(&l.parent.1);
        let xc = ws.x_world[l.child.0].compose(&l.child.1);
        let value = l.residual::<false>(&l.pose(&xp, &xc), &zero, &zero, &zero, &zero);
        for (k, jet) in value.iter().enumerate().take(l.rows() / 3) {
            for e in 0..3 {
                cws.r[(row + 3 * k + e, 0)] = jet.x[e];
            }
        }
        row += l.rows();
    }
    (0..row)
        .map(|i| cws.r[(i, 0)].re().abs())
        .fold(0.0, f64::max)
}

/// The whole sample from [`crate::closure::Affine`], if the model has one and the loops are
/// closed at its prediction; false (nothing to use) otherwise.
fn affine_sample<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    qa: &[S],
    qda: &[S],
    qdda: &[S],
) -> bool {
    let c = &model.closure;
    let Some(af) = &c.affine else { return false };
    let na = c.actuated.len();
    for i in 0..model.n() {
        let (mut q, mut v, mut a) = (S::from_f64(af.q0[i]), S::zero(), S::zero());
        for k in 0..na {
            let w = af.w[(i, k)];
            q += (qa[k] - S::from_f64(af.qa0[k])) * w;
            v += qda[k] * w;
            a += qdda[k] * w;
        }
        (cws.q[i], cws.qd[i], cws.qdd[i]) = (q, v, a);
    }
    let res = residual(model, cws, ws);
    if res.is_nan() || res > CLOSED {
        return false;
    }
    cws.residual = res;
    cws.iterations = 0;
    if !cws.w_fixed {
        for (x, w) in cws.w.iter_mut().zip(af.w.iter()) {
            *x = S::from_f64(*w);
        }
        cws.gather_w_rows();
        for (k, &j) in c.passive.iter().enumerate() {
            for l in 0..na {
                cws.x_pa[(k, l)] = cws.w[(j - 1, l)];
            }
        }
        cws.w_fixed = true;
    }
    remember(cws);
    true
}

/// Whether the closure of `model` (just solved at its reference by `cws`) is affine in the
/// actuated joints: the prediction q_0 + W (q_a − q_a0) closes the loops to rounding at 16
/// configurations spread over ±0.8 rad (or m) around the reference.
pub(crate) fn find_affine(
    model: &Model<f64>,
    cws: &ClosureWorkspace<f64>,
) -> Option<crate::closure::Affine> {
    let c = &model.closure;
    let na = c.actuated.len();
    let af = crate::closure::Affine {
        q0: cws.q.clone(),
        qa0: c.actuated.iter().map(|&j| cws.q[j - 1]).collect(),
        w: cws.w.clone(),
    };
    let mut test = ClosureWorkspace::new(model);
    let mut ws = Workspace::new(model);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..16 {
        for i in 0..model.n() {
            test.q[i] = af.q0[i];
        }
        for k in 0..na {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let d = 1.6 * ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.8;
            for i in 0..model.n() {
                test.q[i] += af.w[(i, k)] * d;
            }
        }
        let res = residual(model, &mut test, &mut ws);
        if res.is_nan() || res > CLOSED {
            return None;
        }
    }
    Some(af)
}

/// W and ∂q_p/∂q_a at `cws.q` (Jacobians must be current, as after [`newton`]).
fn velocity_map<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
) -> Result<(), ClosureError> {
    let c = &model.closure;
    let na = c.actuated.len();
    if c.loops.is_empty() && cws.w_fixed {
        return Ok(());
    }
    if !c.loops.is_empty() {
        for r in 0..cws.ja.nrows() {
            for k in 0..na {
                cws.neg_ja[(r, k)] = -cws.ja[(r, k)];
            }
        }
        cws.ls_vel
            .solve(&cws.jp, &cws.neg_ja, &mut cws.x_pa)
            .map_err(|e| ClosureError::Singular {
                rank: e.rank,
                needed: c.passive.len(),
                ratio: e.ratio,
            })?;
    }
    cws.w.fill(S::zero());
    for (k, &j) in c.actuated.iter().enumerate() {
        cws.w[(j - 1, k)] = S::one();
    }
    for (k, &j) in c.passive.iter().enumerate() {
        for l in 0..na {
            cws.w[(j - 1, l)] = cws.x_pa[(k, l)];
        }
    }
    for cp in &c.coupled {
        for l in 0..na {
            let mut v = S::from_f64(cp.coef[l]);
            for k in 0..c.passive.len() {
                if cp.coef[na + k] != 0.0 {
                    v += cws.x_pa[(k, l)] * cp.coef[na + k];
                }
            }
            cws.w[(cp.joint - 1, l)] = v;
        }
    }
    cws.gather_w_rows();
    // Without loops W is made of the couplings' constant coefficients alone.
    cws.w_fixed = c.loops.is_empty();
    Ok(())
}

/// J̇q̇ into `cws.bias`, at `cws.q`, `cws.qd` (world axes must be current).
fn bias_acceleration<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &Workspace<S>,
) {
    let n = model.n();
    cws.vel_w[0] = Motion::zero();
    cws.acc_w[0] = Motion::zero();
    for i in 1..=n {
        let f = model.father[i];
        let s = cws.axis_w[i];
        cws.vel_w[i] = cws.vel_w[f].add(&s.scale(cws.qd[i - 1]));
        cws.acc_w[i] = cws.acc_w[f].add(&cws.vel_w[i].cross_motion(&s).scale(cws.qd[i - 1]));
    }
    let mut row = 0;
    for l in &model.closure.loops {
        let xp = ws.x_world[l.parent.0].compose(&l.parent.1);
        let xc = ws.x_world[l.child.0].compose(&l.child.1);
        let (p, c) = (l.parent.0, l.child.0);
        let jets = l.residual::<true>(
            &l.pose(&xp, &xc),
            &cws.vel_w[p],
            &cws.acc_w[p],
            &cws.vel_w[c],
            &cws.acc_w[c],
        );
        for (k, jet) in jets.iter().enumerate().take(l.rows() / 3) {
            for e in 0..3 {
                cws.bias[(row + 3 * k + e, 0)] = jet.dd[e];
            }
        }
        row += l.rows();
    }
}

/// The closed chain's inverse dynamics at actuated (q_a, q̇_a, q̈_a): the closure, the tree's
/// torques by RNEA on the solved joints, and τ_c = Wᵀ τ_tree (eqs. 4–7).
pub fn closed_chain_torques<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    ws: &mut Workspace<S>,
    (qa, qda, qdda): (&[S], &[S], &[S]),
    guess: Guess,
    tau_tree: &mut [S],
    tau_c: &mut [S],
) -> Result<(), ClosureError> {
    solve(model, cws, ws, qa, qda, qdda, guess)?;
    crate::dynamics::rnea_at_poses(model, ws, &cws.qd, &cws.qdd, &model.gravity, tau_tree);
    cws.project(tau_tree, tau_c);
    Ok(())
}

/// At load: the loops close at the reference configuration, the passive joints are exactly fixed by them
/// and the actuated ones are left free. Records the closed configuration as the reference.
pub fn check_mobility(model: &mut Model<f64>) -> Result<(), String> {
    let c = &model.closure;
    if c.loops.is_empty() {
        return Ok(());
    }
    let na = c.actuated.len();
    let names = |js: &[usize]| {
        js.iter()
            .map(|&j| model.joint_names[j].clone())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut ws = Workspace::new(model);
    let mut cws = ClosureWorkspace::new(model);
    let zeros = vec![0.0; na];
    let start = c.reference_q.clone();
    let qa: Vec<f64> = c.actuated.iter().map(|&j| start[j - 1]).collect();
    solve(model, &mut cws, &mut ws, &qa, &zeros, &zeros, Guess::Exact(&start)).map_err(|e| match e {
        ClosureError::Singular { rank, needed, .. } => format!(
            "the loops cannot fix the passive joints ({}) at the zero configuration: their constraint Jacobian has rank {rank} < {needed} \
             (too many passive joints for these loops, or the reference configuration is a singular one: give an assembled one in <loop:reference>)",
            names(&c.passive)
        ),
        ClosureError::NoConvergence { residual, .. } => format!(
            "the loops ({}) do not close near the reference configuration (residual {residual:.3e} m/rad): \
             the loop frames must (nearly) meet there; give an assembled configuration in <loop:reference>",
            c.loops.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    })?;
    // The actuated joints must be free: their constraint columns lie in the passive ones' span.
    let jp = &cws.jp;
    let lhs = jp * &cws.x_pa + &cws.ja;
    let scale = cws.ja.norm().max(1.0);
    if lhs.norm() > 1e-8 * scale {
        return Err(format!(
            "the loops also constrain the actuated joints ({}): the passive joints ({}) cannot follow every actuated motion, so the actuated set is not independent",
            names(&c.actuated),
            names(&c.passive)
        ));
    }
    model.closure.reference_q = cws.q.clone();
    model.closure.affine = find_affine(model, &cws);
    Ok(())
}
