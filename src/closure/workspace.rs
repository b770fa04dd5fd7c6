//! The closure's per-sample results and scratch, and the projection τ_c = Wᵀ τ (eq. 7).

use nalgebra::DMatrix;

use super::constraint::LoopPose;
use crate::linalg::{Lstsq, zeros};
use crate::model::{JointType, Model};
use crate::scalar::Scalar;
use crate::spatial::Motion;

/// Results and scratch of [`super::solve`]; holds the previous sample of a stream.
#[derive(Clone, Debug)]
pub(crate) struct ClosureWorkspace<S: Scalar = f64> {
    /// Every tree joint's position, velocity and acceleration.
    pub(crate) q: Vec<S>,
    pub(crate) qd: Vec<S>,
    pub(crate) qdd: Vec<S>,
    /// W = ∂q/∂q_a (n × n_a), the paper's eq. 6.
    pub(crate) w: DMatrix<S>,
    /// W's nonzeros row by row, gathered wherever W is set: (actuated index, value). An
    /// actuated, mimic or parallelogram joint's row has one or two, so W q̇_a, Wᵀτ and every
    /// inertial η cost that rather than n × n_a. Capacity n × n_a from the start.
    w_row_start: Vec<usize>,
    w_rows: Vec<(usize, S)>,
    /// The entries of `w_rows` that change from sample to sample: (place in `w_rows`, row,
    /// column of W). Those of the passive rows, and of coupled rows that depend on passive
    /// joints, in the loop columns; every other entry of W is a constant of the model.
    w_live: Vec<(usize, usize, usize)>,
    /// Whether W's constant entries, `w_rows`' pattern and `w_live` are in place, so that a
    /// sample only updates the loop columns.
    pub(super) w_layout: bool,
    /// The actuated joints (indices into q_a) that move a loop: the columns of J_a, ∂q_p/∂q_a
    /// and W that the loops make nonzero. A long tree with one small loop has few.
    pub(super) loop_cols: Vec<usize>,
    /// Whether `w` (with its rows and ∂q_p/∂q_a) holds a constant W — explicit couplings
    /// only, or an affine closure — that later samples keep without rebuilding it.
    pub(super) w_fixed: bool,
    /// ‖closure residual‖∞ at the solution (m or rad).
    pub(crate) residual: f64,
    pub(crate) iterations: usize,
    /// Estimated condition number of the passive joints' constraint Jacobian J_p at the
    /// solution (1 without loops). Near a singular configuration τ_c carries a relative
    /// error of about condition² × 1e-16, however exactly it is computed.
    pub(crate) condition: f64,
    /// ∂q_p/∂q_a (n_p × n_a; zero outside the loop columns).
    pub(super) x_pa: DMatrix<S>,
    /// ∂q_p/∂q_a in the loop columns only (n_p × loop columns), as solved.
    pub(super) x_lc: DMatrix<S>,
    pub(super) jac: DMatrix<S>,
    pub(super) r: DMatrix<S>,
    /// The constraint Jacobian's passive columns and actuated loop columns, couplings
    /// substituted.
    pub(super) jp: DMatrix<S>,
    pub(super) ja: DMatrix<S>,
    pub(super) neg_ja: DMatrix<S>,
    pub(super) delta: DMatrix<S>,
    pub(super) bias: DMatrix<S>,
    pub(super) y: DMatrix<S>,
    pub(super) ls: Lstsq<S>,
    pub(super) ls_vel: Lstsq<S>,
    /// Whether `ls` holds the factorization of the current `jp` (Newton's last, at the
    /// Jacobian the loops counted as closed at), from which W is then solved.
    pub(super) ls_final: bool,
    /// Whether `ls_vel` holds J_p factored at the previous sample's solution (which the next
    /// sample's first Newton step may reuse, see [`super::solve`]'s `newton`).
    pub(super) ls_vel_current: bool,
    /// Per loop, the tree joints that move its frame P or C (ascending): `(joint, moves P,
    /// moves C)`, the Jacobian's nonzero columns.
    pub(super) paths: Vec<Vec<(usize, bool, bool)>>,
    /// Every joint on some loop's path, ascending (fathers first): where the closure needs
    /// world axes and velocities.
    pub(super) support: Vec<usize>,
    /// The other joints, ascending: turned once the loops are closed, their links placed only
    /// when asked (`ClosedChain::place_every_link`).
    pub(crate) rest: Vec<usize>,
    /// The links of `support` a passive joint carries (or a joint coupled to one): all that a
    /// Newton step moves.
    pub(super) moved: Vec<usize>,
    /// The world axes of `support`'s joints and each loop's frames where the Jacobian was
    /// last evaluated: J̇q̇ is taken there too.
    pub(super) axis_w: Vec<Motion<S>>,
    pub(super) loop_poses: Vec<LoopPose<S>>,
    pub(super) vel_w: Vec<Motion<S>>,
    pub(super) acc_w: Vec<Motion<S>>,
    /// The previous sample of the stream: its q, its ∂q_p/∂q_a, and whether there is one.
    pub(super) prev_q: Vec<f64>,
    pub(super) prev_x: DMatrix<f64>,
    pub(super) has_prev: bool,
    /// ... its q̇_a, and the passive accelerations its q̇_a alone makes (q̈_a = 0), the
    /// second derivative of q_p along q̇_a: ∂²q_p/∂q_a² [q̇_a, q̇_a] (zero where unknown).
    pub(super) prev_qda: Vec<f64>,
    pub(super) prev_curvature: Vec<f64>,
    /// ... how far its passive positions were from their prediction, and the step `dt` of that
    /// prediction (0 without one), see `predict` in [`super::solve`].
    pub(super) prev_miss: Vec<f64>,
    pub(super) prev_dt: f64,
    /// This sample's prediction of the passive positions and its `dt`, if it made one.
    pub(super) predicted: Vec<f64>,
    pub(super) predicted_dt: Option<f64>,
    /// Whether the last prediction closed the loops to rounding by itself: the next sample's
    /// Newton method then starts with the Jacobian there, not with a chord step.
    pub(super) prediction_closes: bool,
    pub(super) qa_step: Vec<S>,
    /// Per actuated joint: a revolute one whose angle no explicit relation turns into another
    /// joint's, so that q and q + 2π are one configuration to it.
    pub(super) wraps: Vec<bool>,
    /// Whole turns (2π k) continuation leaves out of each actuated joint's way.
    pub(super) qa_turns: Vec<f64>,
}

/// Per loop, the tree joints that move its frame P or C (ascending): `(joint, moves P, moves C)`.
fn loop_paths<S: Scalar>(model: &Model<S>) -> Vec<Vec<(usize, bool, bool)>> {
    let on = |j: usize, link: usize| link > 0 && model.topology.supports(j, link);
    model
        .loop_joints
        .iter()
        .map(|l| {
            (1..=model.n())
                .map(|j| (j, on(j, l.parent.0), on(j, l.child.0)))
                .filter(|&(_, p, c)| p || c)
                .collect()
        })
        .collect()
}

/// The actuated joints (indices into q_a, increasing) that move a loop's ends, directly or
/// through a coupled joint that does; `on_path[j]`: joint j is on some loop's path.
fn loop_columns<S: Scalar>(model: &Model<S>, on_path: &[bool]) -> Vec<usize> {
    (0..model.actuated.len())
        .filter(|&k| {
            on_path[model.actuated[k]]
                || model
                    .coupled
                    .iter()
                    .any(|c| c.coef[k] != 0.0 && on_path[c.joint])
        })
        .collect()
}

impl ClosureWorkspace<f64> {
    /// `out` = Wᵀ X W (n_a × n_a) for the n × n `x`, `xw` (n × n_a) scratch: X W from W's
    /// nonzeros (a row of W has one or two), a column axpy each; Wᵀ (X W) dense, whose sums
    /// stay in registers where a sparse Wᵀ's would go through memory.
    pub(crate) fn project_matrix(
        &self,
        x: &DMatrix<f64>,
        xw: &mut DMatrix<f64>,
        out: &mut DMatrix<f64>,
    ) {
        let n = x.nrows();
        xw.fill(0.0);
        let (xs, xws) = (x.as_slice(), xw.as_mut_slice());
        for s in 0..n {
            let column = &xs[s * n..(s + 1) * n];
            for &(b, w) in self.w_row(s) {
                for (o, v) in xws[b * n..(b + 1) * n].iter_mut().zip(column) {
                    *o += w * v;
                }
            }
        }
        self.w.tr_mul_to(xw, out);
    }
}

impl<S: Scalar> ClosureWorkspace<S> {
    pub(crate) fn new(model: &Model<S>) -> Self {
        let (n, na, np) = (model.n(), model.actuated.len(), model.passive.len());
        let rows: usize = model.loop_joints.iter().map(|l| l.rows()).sum();
        let paths = loop_paths(model);
        let mut on_path = vec![false; n + 1];
        for &(j, _, _) in paths.iter().flatten() {
            on_path[j] = true;
        }
        let (support, rest): (Vec<usize>, Vec<usize>) = (1..=n).partition(|&j| on_path[j]);
        let movers: Vec<usize> = (model.passive.iter().copied())
            .chain(
                (model.coupled.iter())
                    .filter(|c| c.follows_passive(na))
                    .map(|c| c.joint),
            )
            .collect();
        let moved = (support.iter().copied())
            .filter(|&j| movers.iter().any(|&p| model.topology.supports(p, j)))
            .collect();
        let loop_cols = loop_columns(model, &on_path);
        let nl = loop_cols.len();
        ClosureWorkspace {
            q: vec![S::zero(); n],
            qd: vec![S::zero(); n],
            qdd: vec![S::zero(); n],
            w: zeros(n, na),
            w_row_start: vec![0; n + 1],
            w_rows: Vec::with_capacity(n * na),
            w_live: Vec::with_capacity(n * nl),
            w_layout: false,
            loop_cols,
            w_fixed: false,
            residual: 0.0,
            iterations: 0,
            condition: 1.0,
            x_pa: zeros(np, na),
            x_lc: DMatrix::zeros(np, nl),
            jac: DMatrix::zeros(rows, n),
            r: DMatrix::zeros(rows, 1),
            jp: DMatrix::zeros(rows, np),
            ja: DMatrix::zeros(rows, nl),
            neg_ja: DMatrix::zeros(rows, nl),
            delta: DMatrix::zeros(np, 1),
            bias: DMatrix::zeros(rows, 1),
            y: DMatrix::zeros(np, 1),
            ls: Lstsq::new(rows, np, nl.max(1)),
            ls_vel: Lstsq::new(rows, np, nl.max(1)),
            ls_final: false,
            ls_vel_current: false,
            paths,
            support,
            rest,
            moved,
            axis_w: vec![Motion::zero(); n + 1],
            loop_poses: vec![LoopPose::zero(); model.loop_joints.len()],
            vel_w: vec![Motion::zero(); n + 1],
            acc_w: vec![Motion::zero(); n + 1],
            prev_q: vec![0.0; n],
            prev_x: zeros(np, na),
            has_prev: false,
            prev_qda: vec![0.0; na],
            prev_curvature: vec![0.0; np],
            prev_miss: vec![0.0; np],
            prev_dt: 0.0,
            predicted: vec![0.0; np],
            predicted_dt: None,
            prediction_closes: false,
            qa_step: vec![S::zero(); na],
            wraps: (model.actuated.iter().enumerate())
                .map(|(k, &j)| {
                    model.kind[j] == JointType::Revolute
                        && !model.coupled.iter().any(|c| c.coef[k] != 0.0)
                })
                .collect(),
            qa_turns: vec![0.0; na],
        }
    }

    /// The smallest singular value of J_p (the passive joints' constraint Jacobian, couplings
    /// substituted) where Newton's method left it: 0 at a singular configuration of the loops,
    /// where two assembly branches meet (∞ without passive joints). Not kept current by an
    /// affine closure's shortcut: solve with [`super::Assembly::without_affine`] to read it.
    pub(crate) fn loop_margin(&self) -> f64 {
        if self.jp.ncols() == 0 {
            return f64::INFINITY;
        }
        if self.jp.nrows() < self.jp.ncols() {
            return 0.0;
        }
        self.jp.map(|v| v.re()).singular_values().min()
    }

    /// Forgets the stream: the next [`super::Guess::Stream`] starts again from the reference.
    pub(crate) fn reset(&mut self) {
        self.has_prev = false;
        self.ls_vel_current = false;
        self.prediction_closes = false;
    }

    /// The nonzeros (actuated index, value) of row `i` of W (tree joint `i + 1`).
    pub(crate) fn w_row(&self, i: usize) -> &[(usize, S)] {
        &self.w_rows[self.w_row_start[i]..self.w_row_start[i + 1]]
    }

    /// τ_c = Wᵀ τ_tree (eq. 7).
    pub(crate) fn project(&self, tau_tree: &[S], tau_c: &mut [S]) {
        tau_c.fill(S::zero());
        for (i, t) in tau_tree.iter().enumerate() {
            for &(a, w) in self.w_row(i) {
                tau_c[a] += w * *t;
            }
        }
    }

    /// `w_rows` from the whole of W: its nonzeros, and, in the rows `live` marks, every loop
    /// column (which later samples change in place, see [`Self::refresh_w_rows`]).
    pub(super) fn gather_w_rows(&mut self, live: impl Fn(usize) -> bool) {
        self.w_rows.clear();
        self.w_live.clear();
        for i in 0..self.w.nrows() {
            self.w_row_start[i] = self.w_rows.len();
            let changes = live(i);
            for a in 0..self.w.ncols() {
                let x = self.w[(i, a)];
                if changes && self.loop_cols.binary_search(&a).is_ok() {
                    self.w_live.push((self.w_rows.len(), i, a));
                    self.w_rows.push((a, x));
                } else if x.re() != 0.0 || x.tangent() != 0.0 {
                    self.w_rows.push((a, x));
                }
            }
        }
        self.w_row_start[self.w.nrows()] = self.w_rows.len();
    }

    /// The changing entries of `w_rows` from W, after a sample updated W's loop columns.
    pub(super) fn refresh_w_rows(&mut self) {
        for &(at, i, a) in &self.w_live {
            self.w_rows[at].1 = self.w[(i, a)];
        }
    }

    /// Keeps this sample (its q, ∂q_p/∂q_a and q̇_a, and with `curved` the velocity-product
    /// accelerations of the passive joints in `y`; how far it was from its prediction, if it
    /// had one) as the start of the stream's next one.
    pub(super) fn remember(&mut self, model: &Model<S>, qda: &[S], curved: bool) {
        // A miss this small is the prediction's third-order remainder, which changes slowly
        // from sample to sample; a larger one (a jump in the stream) says nothing of the next.
        const SMOOTH_MISS: f64 = 1e-8;
        let dt = self.predicted_dt.take();
        for (k, &j) in model.passive.iter().enumerate() {
            let miss = dt.map_or(0.0, |_| self.q[j - 1].re() - self.predicted[k]);
            self.prev_miss[k] = if miss.abs() <= SMOOTH_MISS { miss } else { 0.0 };
        }
        self.prev_dt = dt.unwrap_or(0.0);
        for (p, v) in self.prev_q.iter_mut().zip(&self.q) {
            *p = v.re();
        }
        for (p, v) in self
            .prev_x
            .as_mut_slice()
            .iter_mut()
            .zip(self.x_pa.as_slice())
        {
            *p = v.re();
        }
        for (p, v) in self.prev_qda.iter_mut().zip(qda) {
            *p = v.re();
        }
        for (k, p) in self.prev_curvature.iter_mut().enumerate() {
            *p = if curved { self.y[(k, 0)].re() } else { 0.0 };
        }
        self.has_prev = true;
    }
}
