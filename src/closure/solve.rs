//! The closure at one sample: passive positions by Newton's method (or the affine solution),
//! then velocities and accelerations from the constraint Jacobian, and W.

use nalgebra::DMatrix;

use super::constraint::{Part, write_rows};
use super::{Assembly, ClosureError, ClosureWorkspace};
use crate::kinematics::{Poses, forward_kinematics, forward_kinematics_of, turn_joints_of};
use crate::linalg::RankDeficient;
use crate::model::{Coupled, Model};
use crate::scalar::Scalar;
use crate::spatial::Motion;

const MAX_ITER: usize = 50;
/// Residual (m, rad) below which the loops count as closed at once, if the Newton step that
/// would follow is below [`ROUNDING_STEP`] too (a well-conditioned loop)...
pub(super) const CLOSED: f64 = 1e-14;
/// ... else Newton goes on while its steps shrink, and the loops count as closed where they
/// stop shrinking (rounding error dominates), if the residual is below this...
const NEARLY_CLOSED: f64 = 1e-10;
/// ... or, when the loops have more rows than passive joints (Gauss–Newton), below this (m or
/// rad): a real file's loop over-constrained by joints that disagree slightly (axes parallel to
/// 1e-6 rad) closes only in the least-squares sense, and its residual is reported. Square
/// systems (planar loops) keep [`NEARLY_CLOSED`]: a residual left there means the loop cannot
/// close.
const LEAST_SQUARES: f64 = 1e-6;
/// Residual (m or rad) above which the loops close only in the least-squares sense: `solve`
/// warns and the node's diagnostics say so. Exact loops close to rounding, 1e-14 or so.
pub const INEXACT_RESIDUAL: f64 = 1e-11;
/// A Newton step (rad or m) below which the passive positions are as exact as doubles make them:
/// a loop's residual is a sum of several link offsets, each rounded, so a step estimated from
/// it is noise below some 20 ulp of an angle or length of order one.
const ROUNDING_STEP: f64 = 4e-15;
/// Residual (m or rad) below which a stream's first Newton step reuses the previous sample's
/// factorization of J_p (a chord step): J_p has moved by about |Δq| since, so the step is
/// exact to |Δq| × 1e-12, rounding at 1 kHz; the next iteration checks it.
const CHORD: f64 = 1e-10;
/// Condition number of J_p above which the loop counts as singular: τ_c would carry a relative
/// error of about condition² × 1e-16 = 1e-2 or more (a few 1e-15 rad from where two assembly
/// branches meet).
pub const SINGULAR_CONDITION: f64 = 1e7;
/// Condition number above which `solve` and the node warn: a relative error of τ_c of 1e-8.
pub const WARN_CONDITION: f64 = 1e4;
/// Largest Newton step (rad or m): keeps a poor start from jumping to another assembly branch.
const MAX_STEP: f64 = 0.5;
/// Largest change of an actuated joint per continuation step from the reference configuration.
const CONTINUATION_STEP: f64 = 0.2;
/// Farthest (m, or rad modulo 2π) one solve walks by continuation: 500 steps.
const MAX_SPAN: f64 = 100.0;
/// Beyond this a double resolves an angle to no better than 1e-7 rad.
pub(super) const MAX_ANGLE: f64 = 1e9;

/// Where Newton starts.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Guess<'a> {
    /// From the previous sample of this workspace, extrapolated along W (a stream), or, for the
    /// first sample, by continuation from the configuration found closed at load.
    Stream,
    /// From a solution already found: for `S = Dual`, Newton's steps then carry the tangent.
    Exact(&'a [f64]),
    /// At a solution already found whose positions carry no tangent (only velocities or
    /// accelerations are seeded): no Newton step at all, the constraint Jacobian is evaluated
    /// there once.
    Solved(&'a [f64]),
}

pub(super) fn set_coupled<S: Scalar>(coupled: &[Coupled], independent: &[usize], q: &mut [S]) {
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

/// Solves the closure at actuated positions `qa`, velocities `qda`, accelerations `qdda`
/// (URDF order of the actuated joints). Results are in `cws`; `poses` is left with every joint's
/// turn at the solution, which the RNEA that follows reuses, and the world poses of the loops'
/// links (Newton's steps move only those; the rest are placed when asked,
/// `ClosedChain::place_every_link`).
pub(crate) fn solve<S: Scalar>(
    model: &Model<S>,
    assembly: &Assembly,
    cws: &mut ClosureWorkspace<S>,
    poses: &mut Poses<S>,
    (qa, qda, qdda): (&[S], &[S], &[S]),
    guess: Guess,
) -> Result<(), ClosureError> {
    let na = model.actuated.len();
    let independent = &model.independent[..];
    cws.predicted_dt = None;
    // Until the links off the loops are turned at the solution (an error may stop short).
    poses.world_pending = true;

    if model.loop_joints.is_empty() {
        for (k, &j) in model.actuated.iter().enumerate() {
            cws.q[j - 1] = qa[k];
        }
        set_coupled(&model.coupled, independent, &mut cws.q);
        forward_kinematics(model, poses, &cws.q);
        cws.residual = 0.0;
        cws.iterations = 0;
    } else if affine_sample(model, assembly, cws, poses, (qa, qda, qdda)) {
        // Whatever the guess: the affine solution is exact, tangents of q_a included.
        turn_joints_of(model, poses, &cws.q, &cws.rest);
        return Ok(());
    } else {
        match guess {
            Guess::Exact(q0) => {
                start_at(&model.actuated, q0, qa, &mut cws.q);
                // From a converged value, one Newton step makes the tangent exact:
                // x' = −J⁺ ∂r/∂p up to the (rounding-level) residual.
                newton(model, cws, poses, 1, First::Newton)?;
            }
            Guess::Solved(q0) => {
                start_at(&model.actuated, q0, qa, &mut cws.q);
                set_coupled(&model.coupled, independent, &mut cws.q);
                cws.residual = jacobian(model, cws, poses);
                cws.iterations = 0;
            }
            Guess::Stream if cws.has_prev => {
                // Moved out and back (no allocation) so that `cws` can be borrowed mutably.
                let (q_prev, x_prev) = (
                    std::mem::take(&mut cws.prev_q),
                    std::mem::replace(&mut cws.prev_x, DMatrix::zeros(0, 0)),
                );
                let r = continuation(model, cws, poses, &q_prev, Some(&x_prev), qa);
                (cws.prev_q, cws.prev_x) = (q_prev, x_prev);
                r?
            }
            Guess::Stream => continuation(model, cws, poses, &assembly.reference_q, None, qa)?,
        }
        // The joints off the loops, where the closed passive positions turn them (their links'
        // world poses only when asked: `ClosedChain::place_every_link`).
        turn_joints_of(model, poses, &cws.q, &cws.rest);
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
    if !model.loop_joints.is_empty() {
        // q̈ = W q̈_a plus the part that keeps the loops closed: J_p q̈_p = −J̇q̇.
        bias_acceleration(model, cws);
        for i in 0..cws.bias.nrows() {
            cws.bias[(i, 0)] = -cws.bias[(i, 0)];
        }
        // J_p is the matrix `velocity_map` just factored.
        cws.ls_vel.solve_again(&cws.bias, &mut cws.y);
        for (k, &j) in model.passive.iter().enumerate() {
            cws.qdd[j - 1] += cws.y[(k, 0)];
        }
        for cp in &model.coupled {
            let mut a = S::zero();
            for k in 0..model.passive.len() {
                a += cws.y[(k, 0)] * cp.coef[na + k];
            }
            cws.qdd[cp.joint - 1] += a;
        }
    }
    cws.remember(model, qda, !model.loop_joints.is_empty());
    Ok(())
}

/// From a closed configuration `start` (with ∂q_p/∂q_a there, if known) to `qa` in steps no
/// larger than [`CONTINUATION_STEP`], each predicted along W and corrected by Newton, so that the
/// solution stays on the assembly branch of `start`. A stream's next sample is one step.
fn continuation<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    poses: &mut Poses<S>,
    start: &[f64],
    x_start: Option<&DMatrix<f64>>,
    qa: &[S],
) -> Result<(), ClosureError> {
    // A revolute joint's q and q + 2π are one configuration: the walk takes the short way round,
    // unless an explicit relation turns that joint's angle into another's (a gear ratio).
    let mut span = 0.0f64;
    for (k, &j) in model.actuated.iter().enumerate() {
        let d = qa[k].re() - start[j - 1];
        let turns = if cws.wraps[k] {
            if qa[k].re().abs() > MAX_ANGLE {
                return Err(ClosureError::AngleTooLarge {
                    joint: j,
                    value: qa[k].re(),
                });
            }
            let turns = d / std::f64::consts::TAU;
            // (Rounding, a library call, only when there are turns to take.)
            if turns.abs() < 0.5 {
                0.0
            } else {
                std::f64::consts::TAU * turns.round()
            }
        } else {
            0.0
        };
        cws.qa_turns[k] = turns;
        span = span.max((d - turns).abs());
    }
    if span > MAX_SPAN {
        return Err(ClosureError::TooFar { span });
    }
    let steps = ((span / CONTINUATION_STEP).ceil() as usize).max(1);
    for (v, x) in cws.q.iter_mut().zip(start) {
        *v = S::from_f64(*x);
    }
    match x_start {
        Some(x) => {
            for (d, v) in cws.x_pa.as_mut_slice().iter_mut().zip(x.as_slice()) {
                *d = S::from_f64(*v);
            }
        }
        None => {
            jacobian(model, cws, poses);
            velocity_map(model, cws)?;
        }
    }
    for s in 1..=steps {
        let t = s as f64 / steps as f64;
        for (k, &j) in model.actuated.iter().enumerate() {
            let to = qa[k] - S::from_f64(cws.qa_turns[k]);
            cws.qa_step[k] = if s == steps {
                to
            } else {
                let from = S::from_f64(start[j - 1]);
                from + (to - from) * t
            };
        }
        if s > 1 {
            velocity_map(model, cws)?;
        }
        let stream = x_start.is_some() && steps == 1;
        predict(model, cws, stream);
        let first = if !stream || !cws.ls_vel_current || S::TANGENT {
            First::Newton
        } else if cws.prediction_closes {
            First::Jacobian
        } else if cws.condition <= WARN_CONDITION {
            First::Chord
        } else {
            // Near a singular configuration J_p changes fast and its inverse is large: a
            // chord step could land on the other assembly branch.
            First::Newton
        };
        newton(model, cws, poses, 0, first)?;
    }
    if cws.qa_turns.iter().any(|&t| t != 0.0) {
        // At the angles given, whole turns away: closed again to rounding.
        for (k, &j) in model.actuated.iter().enumerate() {
            cws.q[j - 1] = qa[k];
        }
        newton(model, cws, poses, 0, First::Newton)?;
    }
    Ok(())
}

/// The passive positions of `cws.q` (closed at the previous step, with ∂q_p/∂q_a in `cws.x_pa`)
/// moved by this step Δ of the actuated ones (`cws.qa_step` − their `cws.q`), which `cws.q`
/// then takes: q_p + XΔ, and for a stream's next sample two more orders:
/// - ½ H[Δ, Δ], H = ∂²q_p/∂q_a², known from the last sample along its q̇_a only (its
///   velocity-product accelerations): Δ ≈ q̇_a dt, so H[Δ, Δ] ≈ dt² H[q̇_a, q̇_a], dt the
///   least-squares fit of Δ to q̇_a;
/// - the last sample's miss (its solution minus that second-order prediction), of third order in dt and
///   changing slowly along the stream, scaled by (dt / its dt)³.
///
/// At 1 kHz a four-bar's prediction then closes its loop to rounding, and a ten-link loop's is
/// about 1e-12 rad away (2e-7 to first order).
fn predict<S: Scalar>(model: &Model<S>, cws: &mut ClosureWorkspace<S>, stream: bool) {
    let (mut curve, mut miss) = (0.0, 0.0);
    if stream {
        let (mut dv, mut vv) = (0.0, 0.0);
        for &l in &cws.loop_cols {
            let v = cws.prev_qda[l];
            dv += v * (cws.qa_step[l].re() - cws.q[model.actuated[l] - 1].re());
            vv += v * v;
        }
        let dt = dv / vv;
        if dt.is_finite() {
            curve = 0.5 * dt * dt;
            // Only between steps of about the same size and direction: the remainder of a
            // step twice as long is eight times larger, of one reversed (a Runge–Kutta
            // stage back in time) of the other sign, and extrapolating either is a guess.
            let ratio = dt / cws.prev_dt;
            if (0.5..=2.0).contains(&ratio) {
                miss = ratio * ratio * ratio;
            }
            cws.predicted_dt = Some(dt);
        }
    }
    for (k, &j) in model.passive.iter().enumerate() {
        let mut dv = S::from_f64(curve * cws.prev_curvature[k]);
        for &l in &cws.loop_cols {
            let a = model.actuated[l];
            dv += cws.x_pa[(k, l)] * (cws.qa_step[l] - cws.q[a - 1]);
        }
        cws.q[j - 1] += dv;
        // The miss is measured from the second-order prediction, the remainder itself.
        cws.predicted[k] = cws.q[j - 1].re();
        cws.q[j - 1] += S::from_f64(miss * cws.prev_miss[k]);
    }
    for (k, &j) in model.actuated.iter().enumerate() {
        cws.q[j - 1] = cws.qa_step[k];
    }
}

/// How Newton's method begins.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum First {
    /// With the Jacobian at the start and a step from its factorization.
    Newton,
    /// A stream whose last prediction closed its loops: with the Jacobian, most likely
    /// closed already.
    Jacobian,
    /// A stream whose last prediction did not, its loops well conditioned (below
    /// [`WARN_CONDITION`]): with the residual alone and, if it is below [`CHORD`], a step from
    /// the factorization of J_p at the last sample (`cws.ls_vel`).
    Chord,
}

/// Newton's method on the passive positions in `cws.q` (actuated entries already set), to
/// machine precision: near a singular configuration the loops close to a residual of 1e-13
/// long before the positions are exact (the residual is the position error times the
/// Jacobian's smallest singular value), so convergence is judged by the steps, not by the
/// residual alone. `polish`: Newton steps to take whatever the residual (for the tangents).
/// `first`: how the first iteration goes.
pub(super) fn newton<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    poses: &mut Poses<S>,
    polish: usize,
    first: First,
) -> Result<(), ClosureError> {
    let np = model.passive.len();
    let tolerance = if cws.r.nrows() > np {
        LEAST_SQUARES
    } else {
        NEARLY_CLOSED
    };
    let mut res = f64::INFINITY;
    let mut last_step = f64::INFINITY;
    for iter in 0..MAX_ITER {
        set_coupled(&model.coupled, &model.independent, &mut cws.q);
        if iter == 0 && first == First::Chord {
            res = residual(model, cws, poses);
            // Would the Jacobian here have closed the loops at once? Then the next sample
            // starts with it.
            let pivot = cws.ls_vel.smallest_pivot();
            cws.prediction_closes = res <= CLOSED && res <= ROUNDING_STEP * pivot;
            if res <= CHORD {
                for i in 0..cws.r.nrows() {
                    cws.r[(i, 0)] = -cws.r[(i, 0)];
                }
                cws.ls_vel.solve_again(&cws.r, &mut cws.delta);
                for (k, &j) in model.passive.iter().enumerate() {
                    cws.q[j - 1] += cws.delta[(k, 0)];
                }
                // The next iteration evaluates the Jacobian W needs, and judges the step.
                last_step = largest(&cws.delta);
                continue;
            }
            res = jacobian_at_poses(model, cws, poses);
        } else if iter == 0 {
            res = jacobian(model, cws, poses);
        } else {
            // Since the last evaluation only the passive joints (and those coupled to them)
            // moved: only the links they carry are placed again.
            forward_kinematics_of(model, poses, &cws.q, &cws.moved);
            res = jacobian_at_poses(model, cws, poses);
        }
        if !res.is_finite() {
            break;
        }
        // J_p's QR here: its smallest pivot is about σ_min, and the step that would follow
        // about res / σ_min; if the loops count as closed, W is solved from it.
        cws.ls.factor(&cws.jp).map_err(rank_lost(np))?;
        cws.ls_final = true;
        if iter >= polish && res <= CLOSED && res <= ROUNDING_STEP * cws.ls.smallest_pivot() {
            if first == First::Jacobian {
                cws.prediction_closes = iter == 0;
            }
            cws.residual = res;
            cws.iterations = iter;
            return closed_tangent(cws);
        }
        for i in 0..cws.r.nrows() {
            cws.r[(i, 0)] = -cws.r[(i, 0)];
        }
        cws.ls.solve_again(&cws.r, &mut cws.delta);
        let big = (0..np)
            .map(|k| cws.delta[(k, 0)].re().abs())
            .fold(0.0, f64::max);
        let scale = if big > MAX_STEP {
            S::from_f64(MAX_STEP / big)
        } else {
            S::one()
        };
        for (k, &j) in model.passive.iter().enumerate() {
            cws.q[j - 1] += cws.delta[(k, 0)] * scale;
        }
        let rounding = big < ROUNDING_STEP && res <= tolerance.max(1e-9);
        let stalled = big >= last_step && res <= tolerance;
        if (rounding || stalled) && iter >= polish {
            // The step is rounding noise: the positions are as exact as this scale of robot
            // and this conditioning allow. The Jacobian (evaluated a noise-sized step away)
            // stays, and so does its factorization.
            forward_kinematics_of(model, poses, &cws.q, &cws.moved);
            cws.residual = res;
            cws.iterations = iter + 1;
            return closed_tangent(cws);
        }
        last_step = big;
        cws.ls_final = false;
    }
    Err(ClosureError::NoConvergence {
        residual: res,
        iterations: MAX_ITER,
    })
}

/// J_p's QR lost rank: a singular loop, `needed` the passive joints it should fix.
fn rank_lost(needed: usize) -> impl Fn(RankDeficient) -> ClosureError {
    move |e| ClosureError::Singular {
        rank: e.rank,
        needed,
        ratio: e.ratio,
    }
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
    poses: &mut Poses<S>,
) -> f64 {
    forward_kinematics_of(model, poses, &cws.q, &cws.support);
    jacobian_at_poses(model, cws, poses)
}

/// [`jacobian`] with the loops' links already placed at `cws.q`.
fn jacobian_at_poses<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    poses: &Poses<S>,
) -> f64 {
    // A new J_p: the last factorization is not of it.
    cws.ls_final = false;
    for &i in &cws.support {
        cws.axis_w[i] = model.world_axis(i, &poses.x_world[i]);
    }
    let zero = Motion::zero();
    let mut row = 0;
    for ((l, path), at) in model
        .loop_joints
        .iter()
        .zip(&cws.paths)
        .zip(&mut cws.loop_poses)
    {
        let pose = l.pose(poses);
        *at = pose;
        let value = l.residual::<false>(&pose, &zero, &zero, &zero, &zero);
        write_rows(l, &pose, &value, Part::Value, &mut cws.r, row, 0);
        // Joints off the loop's paths: their columns stay as made, zero.
        for &(j, on_p, on_c) in path {
            let col = l.column(&pose, &cws.axis_w[j], on_p, on_c);
            write_rows(l, &pose, &col, Part::Rate, &mut cws.jac, row, j - 1);
        }
        row += l.rows();
    }
    let res = largest(&cws.r);
    // Column k of q_a's and q_p's Jacobian: the joint's own column plus those of the joints
    // coupled to it.
    let substituted = |jac: &DMatrix<S>, r: usize, k: usize| {
        let mut v = jac[(r, model.independent[k] - 1)];
        for cp in &model.coupled {
            if cp.coef[k] != 0.0 {
                v += jac[(r, cp.joint - 1)] * cp.coef[k];
            }
        }
        v
    };
    let na = model.actuated.len();
    for r in 0..row {
        for (c, &k) in cws.loop_cols.iter().enumerate() {
            cws.ja[(r, c)] = substituted(&cws.jac, r, k);
        }
        for k in 0..model.passive.len() {
            cws.jp[(r, k)] = substituted(&cws.jac, r, na + k);
        }
    }
    res
}

/// The loops' residual `cws.r` at `cws.q` (the poses of the loops' links into `poses`);
/// returns its largest entry.
pub(super) fn residual<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
    poses: &mut Poses<S>,
) -> f64 {
    forward_kinematics_of(model, poses, &cws.q, &cws.support);
    let zero = Motion::zero();
    let mut row = 0;
    for l in &model.loop_joints {
        let pose = l.pose(poses);
        let value = l.residual::<false>(&pose, &zero, &zero, &zero, &zero);
        write_rows(l, &pose, &value, Part::Value, &mut cws.r, row, 0);
        row += l.rows();
    }
    largest(&cws.r)
}

/// The largest |entry| of the residual `r` (every row is a loop's).
fn largest<S: Scalar>(r: &DMatrix<S>) -> f64 {
    r.iter().map(|x| x.re().abs()).fold(0.0, f64::max)
}

/// The whole sample from the assembly's affine solution, if it has one and the loops are
/// closed at its prediction; false (nothing to use) otherwise.
fn affine_sample<S: Scalar>(
    model: &Model<S>,
    assembly: &Assembly,
    cws: &mut ClosureWorkspace<S>,
    poses: &mut Poses<S>,
    (qa, qda, qdda): (&[S], &[S], &[S]),
) -> bool {
    let Some(af) = &assembly.affine else {
        return false;
    };
    let na = model.actuated.len();
    if !cws.w_fixed {
        for (x, w) in cws.w.iter_mut().zip(af.w.iter()) {
            *x = S::from_f64(*w);
        }
        cws.gather_w_rows(|_| false);
        for (k, &j) in model.passive.iter().enumerate() {
            for l in 0..na {
                cws.x_pa[(k, l)] = cws.w[(j - 1, l)];
            }
        }
        cws.w_fixed = true;
        // Should Newton's method take over, it lays W out again.
        cws.w_layout = false;
    }
    // Over W's nonzeros: a long tree with one parallelogram has few per row.
    for i in 0..model.n() {
        let (mut q, mut v, mut a) = (S::from_f64(af.q0[i]), S::zero(), S::zero());
        for &(k, w) in cws.w_row(i) {
            q += (qa[k] - S::from_f64(af.qa0[k])) * w;
            v += qda[k] * w;
            a += qdda[k] * w;
        }
        (cws.q[i], cws.qd[i], cws.qdd[i]) = (q, v, a);
    }
    let res = residual(model, cws, poses);
    if res.is_nan() || res > CLOSED {
        return false;
    }
    cws.residual = res;
    cws.iterations = 0;
    cws.condition = af.condition;
    cws.ls_vel_current = false;
    cws.remember(model, qda, false);
    true
}

/// W and ∂q_p/∂q_a at `cws.q` (Jacobians must be current, as after [`newton`]).
fn velocity_map<S: Scalar>(
    model: &Model<S>,
    cws: &mut ClosureWorkspace<S>,
) -> Result<(), ClosureError> {
    let na = model.actuated.len();
    let no_loops = model.loop_joints.is_empty();
    if no_loops && cws.w_fixed {
        return Ok(());
    }
    let np = model.passive.len();
    if !no_loops {
        for (n, a) in cws.neg_ja.as_mut_slice().iter_mut().zip(cws.ja.as_slice()) {
            *n = -*a;
        }
        if cws.ls_final {
            // Newton's last factorization is of this J_p.
            std::mem::swap(&mut cws.ls, &mut cws.ls_vel);
            cws.ls_final = false;
            cws.ls_vel.solve_again(&cws.neg_ja, &mut cws.x_lc);
        } else {
            cws.ls_vel
                .solve(&cws.jp, &cws.neg_ja, &mut cws.x_lc)
                .map_err(rank_lost(np))?;
        }
        cws.ls_vel_current = true;
        cws.condition = cws.ls_vel.condition();
        if cws.condition > SINGULAR_CONDITION {
            return Err(ClosureError::Singular {
                rank: np - 1,
                needed: np,
                ratio: 1.0 / cws.condition,
            });
        }
        if !cws.w_layout {
            cws.x_pa.fill(S::zero());
        }
        // Column-major: column l of ∂q_p/∂q_a is column c of the loop columns' solution.
        let (x_pa, x_lc) = (cws.x_pa.as_mut_slice(), cws.x_lc.as_slice());
        for (c, &l) in cws.loop_cols.iter().enumerate() {
            x_pa[l * np..(l + 1) * np].copy_from_slice(&x_lc[c * np..(c + 1) * np]);
        }
    } else {
        cws.condition = 1.0;
    }
    // A coupled joint's row of W: its coefficients, plus those of the passive joints it
    // follows times their rows.
    let coupled_entry = |x_pa: &DMatrix<S>, cp: &Coupled, l: usize| {
        let mut v = S::from_f64(cp.coef[l]);
        for k in 0..np {
            if cp.coef[na + k] != 0.0 {
                v += x_pa[(k, l)] * cp.coef[na + k];
            }
        }
        v
    };
    if cws.w_layout {
        // Only the loop columns of the passive rows (and of the coupled rows that follow
        // passive joints) change.
        for (k, &j) in model.passive.iter().enumerate() {
            for &l in &cws.loop_cols {
                cws.w[(j - 1, l)] = cws.x_pa[(k, l)];
            }
        }
        for cp in model.coupled.iter().filter(|cp| cp.follows_passive(na)) {
            for &l in &cws.loop_cols {
                cws.w[(cp.joint - 1, l)] = coupled_entry(&cws.x_pa, cp, l);
            }
        }
        cws.refresh_w_rows();
        return Ok(());
    }
    cws.w.fill(S::zero());
    for (k, &j) in model.actuated.iter().enumerate() {
        cws.w[(j - 1, k)] = S::one();
    }
    for (k, &j) in model.passive.iter().enumerate() {
        for l in 0..na {
            cws.w[(j - 1, l)] = cws.x_pa[(k, l)];
        }
    }
    for cp in &model.coupled {
        for l in 0..na {
            cws.w[(cp.joint - 1, l)] = coupled_entry(&cws.x_pa, cp, l);
        }
    }
    cws.gather_w_rows(|i| {
        model.passive.contains(&(i + 1))
            || model
                .coupled
                .iter()
                .any(|cp| cp.joint == i + 1 && cp.follows_passive(na))
    });
    // Without loops W is made of the couplings' constant coefficients alone; with loops, its
    // constant part and pattern stay for the next samples.
    cws.w_fixed = no_loops;
    cws.w_layout = !no_loops;
    Ok(())
}

/// J̇q̇ into `cws.bias` at `cws.qd`, where the Jacobian was last evaluated (its world axes and
/// loop frames).
fn bias_acceleration<S: Scalar>(model: &Model<S>, cws: &mut ClosureWorkspace<S>) {
    cws.vel_w[0] = Motion::zero();
    cws.acc_w[0] = Motion::zero();
    for &i in &cws.support {
        let f = model.father[i];
        let s = cws.axis_w[i];
        cws.vel_w[i] = cws.vel_w[f].add(&s.scale(cws.qd[i - 1]));
        cws.acc_w[i] = cws.acc_w[f].add(&cws.vel_w[i].cross_motion(&s).scale(cws.qd[i - 1]));
    }
    let mut row = 0;
    for (l, pose) in model.loop_joints.iter().zip(&cws.loop_poses) {
        let (p, c) = (l.parent.0, l.child.0);
        let jets = l.residual::<true>(
            pose,
            &cws.vel_w[p],
            &cws.acc_w[p],
            &cws.vel_w[c],
            &cws.acc_w[c],
        );
        write_rows(l, pose, &jets, Part::SecondRate, &mut cws.bias, row, 0);
        row += l.rows();
    }
}
