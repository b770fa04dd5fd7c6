//! Parameter values from measured torques: the stacked regressor of the samples, and three
//! estimators of θ.
//!
//! * `ols`: least squares on the base parameters, Y_b β = τ.
//! * `wls`: the same with each actuator's rows weighted by the inverse of its residual
//!   standard deviation (from an `ols` pass), as Gautier does.
//! * `physical`: the weighted fit over all of θ with every body's own pseudo-inertia
//!   J = [[½ tr(I)·𝟙 − I, h], [hᵀ, m]] positive semi-definite (Wensing, Kim & Slotine 2017)
//!   and friction and armature ≥ 0, plus a pull toward the description's values (each
//!   parameter's by `prior_weight` of its own column energy), which holds the combinations the
//!   data leave free. A convex problem, solved by ADMM ([`physical`]); a conic solver crate
//!   (clarabel) takes semidefinite cones only with a system LAPACK.
//!
//! A body's estimate is of the link its joint moves; links fixed to it keep their
//! description's values.

use std::fmt;

use nalgebra::{DMatrix, DVector, Matrix4};

use super::base::BaseParameters;
use super::standard::{ClosedRegressor, StandardParameter, fixed_to_body, moving_link};
use crate::closed_chain::ClosedChain;
use crate::closure::Guess;
use crate::dynamics::COULOMB_VELOCITY;
use crate::model::Model;

/// How `identify` estimates (docs/identification.md "Estimation").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// Ordinary least squares on the base parameters.
    Ols,
    /// Least squares weighted by each actuator's residual.
    Wls,
    /// The weighted fit with every link physically consistent and drive terms ≥ 0.
    Physical,
}

impl Method {
    /// The name `--method` takes and the report writes.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ols => "ols",
            Method::Wls => "wls",
            Method::Physical => "physical",
        }
    }
}

/// Samples of the actuated joints: positions, velocities, accelerations, measured torques
/// (one row per sample, [`Model::actuated`] order).
#[derive(Clone, Debug, Default)]
pub struct Samples {
    pub t: Vec<f64>,
    pub qa: Vec<Vec<f64>>,
    pub qda: Vec<Vec<f64>>,
    pub qdda: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
    /// Where each file's samples start: the closure restarts from the reference there.
    pub starts: Vec<usize>,
}

impl Samples {
    /// `other`'s samples after these, as a new file.
    pub fn append(&mut self, other: &Samples) {
        self.starts.push(self.t.len());
        self.t.extend_from_slice(&other.t);
        self.qa.extend_from_slice(&other.qa);
        self.qda.extend_from_slice(&other.qda);
        self.qdda.extend_from_slice(&other.qdda);
        self.tau.extend_from_slice(&other.tau);
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum EstimateError {
    /// Fewer usable samples than base parameters need.
    TooFewSamples { used: usize, needed: usize },
    /// The data do not excite these base parameters (their combination has a relative
    /// singular value below 1e-8).
    NotExcited { parameters: Vec<String>, ratio: f64 },
    /// An ordinary or weighted estimate that no rigid body has (for a description): the link
    /// and why.
    Unphysical { link: String, why: String },
    /// The solver stopped without a result.
    Solver(String),
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EstimateError::TooFewSamples { used, needed } => write!(
                f,
                "{used} usable samples: at least {needed} are needed (samples closing no loop, or with a joint near a velocity reversal, are left out)"
            ),
            EstimateError::NotExcited { parameters, ratio } => write!(
                f,
                "the data do not excite every base parameter (singular value ratio {ratio:.1e}): move the robot so that these change the torques: {}",
                parameters.join(", ")
            ),
            EstimateError::Unphysical { link, why } => write!(
                f,
                "{}the estimate is no rigid body ({why}); --method physical keeps every link physical",
                if link.is_empty() {
                    String::new()
                } else {
                    format!("link '{link}': ")
                }
            ),
            EstimateError::Solver(why) => write!(f, "the physical fit failed: {why}"),
        }
    }
}

impl std::error::Error for EstimateError {}

/// The samples' closed-chain regressor, stacked.
pub struct Stack {
    /// Y_c of every usable sample (rows: sample-major, actuators within), all of θ.
    pub y: DMatrix<f64>,
    pub tau: DVector<f64>,
    /// The samples used (indices into [`Samples`]).
    pub used: Vec<usize>,
    /// Samples left out: the loops did not close there.
    pub unclosed: usize,
    /// Samples left out: some joint near a velocity reversal ([`near_reversal`]).
    pub slow: usize,
}

/// Whether a joint at velocity `qd` and acceleration `qdd` is near a reversal: within three
/// Coulomb zones of rest, or reaching rest within `window` (s), the filter's reach. There
/// real friction is stiction rather than the model's smooth sign, and a filtered torque has
/// its jump smeared over the window while the model's follows the filtered velocity.
pub fn near_reversal(qd: f64, qdd: f64, window: f64) -> bool {
    qd.abs() < 3.0 * COULOMB_VELOCITY + qdd.abs() * window
}

/// Y_c at every sample (reached from the previous one, the closure warm-started); samples
/// with a joint [`near_reversal`] within `window` are left out.
pub fn stack(model: &Model, base: &BaseParameters, samples: &Samples, window: f64) -> Stack {
    let na = model.n_actuated();
    let mut chain = ClosedChain::check(model.clone()).expect("the model's loops were checked");
    let mut reg = ClosedRegressor::new(model, &base.theta);
    let p = base.theta.len();
    // Rows for every sample, cut to those used at the end.
    let mut y = DMatrix::zeros(samples.t.len() * na, p);
    let (mut tau, mut used) = (Vec::new(), Vec::new());
    let (mut unclosed, mut slow) = (0, 0);
    for k in 0..samples.t.len() {
        if samples.starts.contains(&k) {
            chain.cws.reset();
        }
        let x = (
            &samples.qa[k][..],
            &samples.qda[k][..],
            &samples.qdda[k][..],
        );
        if chain.inverse_dynamics(x, Guess::Stream).is_err() {
            unclosed += 1;
            chain.cws.reset();
            continue;
        }
        if chain
            .cws
            .qd
            .iter()
            .zip(&chain.cws.qdd)
            .any(|(v, a)| near_reversal(*v, *a, window))
        {
            slow += 1;
            continue;
        }
        reg.compute_at(&mut chain);
        y.view_mut((used.len() * na, 0), (na, p)).copy_from(&reg.y);
        tau.extend_from_slice(&samples.tau[k][..na]);
        used.push(k);
    }
    let y = y.resize_vertically(used.len() * na, 0.0);
    Stack {
        y,
        tau: DVector::from_vec(tau),
        used,
        unclosed,
        slow,
    }
}

/// An estimate and how well the data determine it.
#[derive(Clone, Debug)]
pub struct Fit {
    /// θ estimated (for `ols` and `wls`: the description's values moved the least, in units of
    /// each parameter's scale, to give the estimated base parameters).
    pub theta: Vec<f64>,
    /// The base parameters of `theta`, and their standard deviations (from the weighted
    /// least-squares covariance).
    pub beta: Vec<f64>,
    pub beta_std: Vec<f64>,
    /// The residual standard deviation of each actuator's torque under the ordinary fit (the
    /// inverse of its weight in the others).
    pub sigma: Vec<f64>,
    /// The base regressor's condition number, its columns scaled to unit norm.
    pub condition: f64,
}

/// The weighted base least squares of `stack` (rows of actuator `a` weighted by `w[a]`): β,
/// its covariance (unit weight variance from the residual), the residual per actuator, the
/// condition number.
struct Weighted {
    beta: DVector<f64>,
    cov: DMatrix<f64>,
    sigma: Vec<f64>,
    condition: f64,
}

fn weighted_base(
    base: &BaseParameters,
    stack: &Stack,
    na: usize,
    w: &[f64],
) -> Result<Weighted, EstimateError> {
    let m = stack.tau.len();
    let r = base.base.len();
    let mut yb = DMatrix::zeros(m, r);
    for (c, b) in base.base.iter().enumerate() {
        yb.set_column(c, &stack.y.column(b.kept));
    }
    let mut tau = stack.tau.clone();
    for row in 0..m {
        let k = w[row % na];
        yb.row_mut(row).scale_mut(k);
        tau[row] *= k;
    }
    // Columns at unit norm: the condition number and the rank test see the excitation, not
    // the units.
    let norms: Vec<f64> = yb
        .column_iter()
        .map(|c| c.norm().max(f64::MIN_POSITIVE))
        .collect();
    let mut scaled = yb.clone();
    for (c, n) in norms.iter().enumerate() {
        scaled.column_mut(c).unscale_mut(*n);
    }
    if scaled.iter().chain(tau.iter()).any(|v| !v.is_finite()) {
        return Err(EstimateError::Solver(
            "the regressor or the torques are not finite at some sample".into(),
        ));
    }
    let svd = scaled.clone().svd(true, true);
    let (smax, smin) = svd
        .singular_values
        .iter()
        .fold((0.0f64, f64::INFINITY), |(hi, lo), &s| {
            (hi.max(s), lo.min(s))
        });
    if smin.is_nan() || smin <= 1e-8 * smax {
        // The least-excited combinations: the right singular vectors of the small values.
        let v_t = svd.v_t.as_ref().expect("asked for V");
        // Those the data never move first, then the least-excited combinations.
        let top = norms.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut names: Vec<String> = (0..r)
            .filter(|&c| norms[c] <= 1e-9 * top)
            .map(|c| base.expression(c))
            .collect();
        for (i, &s) in svd.singular_values.iter().enumerate() {
            if s <= 1e-8 * smax {
                let row = v_t.row(i);
                let big = row.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                for (c, v) in row.iter().enumerate() {
                    let name = base.expression(c);
                    if v.abs() > 0.3 * big && !names.contains(&name) {
                        names.push(name);
                    }
                }
            }
        }
        return Err(EstimateError::NotExcited {
            parameters: names,
            ratio: smin / smax,
        });
    }
    let z = svd.solve(&tau, 0.0).expect("full rank");
    let beta = DVector::from_iterator(r, (0..r).map(|c| z[c] / norms[c]));
    let residual = &tau - &yb * &beta;
    let dof = (m - r).max(1) as f64;
    let s2 = residual.norm_squared() / dof;
    // (Ybᵀ Yb)⁻¹ through the scaled SVD: D⁻¹ V Σ⁻² Vᵀ D⁻¹.
    let v = svd.v_t.as_ref().expect("asked for V").transpose();
    let mut cov = DMatrix::zeros(r, r);
    for i in 0..r {
        for j in 0..r {
            let mut sum = 0.0;
            for k in 0..svd.singular_values.len() {
                let s = svd.singular_values[k];
                sum += v[(i, k)] * v[(j, k)] / (s * s);
            }
            cov[(i, j)] = s2 * sum / (norms[i] * norms[j]);
        }
    }
    // The unweighted residual of each actuator.
    let mut sigma = vec![0.0; na];
    let mut count = vec![0usize; na];
    for row in 0..m {
        let a = row % na;
        sigma[a] += (residual[row] / w[a]).powi(2);
        count[a] += 1;
    }
    for a in 0..na {
        sigma[a] = (sigma[a] / count[a].max(1) as f64 * m as f64 / dof).sqrt();
    }
    Ok(Weighted {
        beta,
        cov,
        sigma,
        condition: smax / smin,
    })
}

/// The scale of each standard parameter, for the prior and the least change: its own size,
/// or a hundredth of the largest of its kind.
fn scales(base: &BaseParameters) -> Vec<f64> {
    let theta = &base.theta;
    // Kinds of one unit: rotational inertia, first moment, mass, then each drive term.
    let kind = |p: &StandardParameter| match *p {
        StandardParameter::Inertial { kind, .. } => [0, 0, 0, 0, 0, 0, 1, 1, 1, 2][kind],
        StandardParameter::Armature { .. } => 3,
        StandardParameter::Viscous { .. } => 4,
        StandardParameter::Coulomb { .. } => 5,
        StandardParameter::Offset { .. } => 6,
    };
    let mut largest = [0.0f64; 7];
    for (p, v) in theta.parameters.iter().zip(&theta.values) {
        let k = kind(p);
        largest[k] = largest[k].max(v.abs());
    }
    theta
        .parameters
        .iter()
        .zip(&theta.values)
        .map(|(p, v)| {
            let floor = match *p {
                StandardParameter::Inertial { .. } => 1e-6,
                _ => 1e-3,
            };
            v.abs().max(1e-2 * largest[kind(p)]).max(floor)
        })
        .collect()
}

pub fn fit(
    model: &Model,
    base: &BaseParameters,
    stack: &Stack,
    method: Method,
    prior_weight: f64,
) -> Result<Fit, EstimateError> {
    let na = model.n_actuated();
    let r = base.base.len();
    let samples = stack.used.len();
    let needed = (r + 1).div_ceil(na.max(1)).max(2);
    if na == 0 || samples < needed {
        return Err(EstimateError::TooFewSamples {
            used: samples,
            needed,
        });
    }
    let ones = vec![1.0; na];
    let mut weighted = weighted_base(base, stack, na, &ones)?;
    if method != Method::Ols {
        let w: Vec<f64> = weighted.sigma.iter().map(|s| 1.0 / s.max(1e-12)).collect();
        let sigma = weighted.sigma.clone();
        weighted = weighted_base(base, stack, na, &w)?;
        weighted.sigma = sigma;
    }
    let s = scales(base);
    let theta0 = &base.theta.values;
    let theta = match method {
        Method::Ols | Method::Wls => least_change(base, theta0, &s, weighted.beta.as_slice()),
        Method::Physical => {
            let w: Vec<f64> = weighted.sigma.iter().map(|s| 1.0 / s.max(1e-12)).collect();
            // From the weighted estimate made physical: the nearest start to the optimum.
            let start = least_change(base, theta0, &s, weighted.beta.as_slice());
            physical(model, base, stack, &w, prior_weight, &start)?
        }
    };
    let beta = base.values(&theta);
    Ok(Fit {
        theta,
        beta,
        beta_std: (0..r)
            .map(|k| weighted.cov[(k, k)].max(0.0).sqrt())
            .collect(),
        sigma: weighted.sigma,
        condition: weighted.condition,
    })
}

/// θ₀ moved the least (in units of `s`) to have base parameters `beta`:
/// θ = θ₀ + S² Bᵀ (B S² Bᵀ)⁻¹ (β − B θ₀).
fn least_change(base: &BaseParameters, theta0: &[f64], s: &[f64], beta: &[f64]) -> Vec<f64> {
    let (r, p) = (base.base.len(), theta0.len());
    let mut b = DMatrix::zeros(r, p);
    for (k, bp) in base.base.iter().enumerate() {
        b[(k, bp.kept)] = 1.0;
        for &(j, c) in &bp.regrouped {
            b[(k, j)] = c;
        }
    }
    let s2 = DMatrix::from_diagonal(&DVector::from_iterator(p, s.iter().map(|x| x * x)));
    let bs = &b * &s2;
    let gram = &bs * b.transpose();
    let now = &b * DVector::from_column_slice(theta0);
    let d = DVector::from_column_slice(beta) - now;
    let y = gram.lu().solve(&d).expect("B has full row rank");
    let step = bs.transpose() * y;
    theta0.iter().zip(step.iter()).map(|(t, d)| t + d).collect()
}

/// Each body's own link (θ less the links fixed to it): mass > 0 and pseudo-inertia positive
/// semi-definite; friction and armature ≥ 0. (`physical` estimates are so by construction.)
pub fn check_physical(
    model: &Model,
    base: &BaseParameters,
    theta: &[f64],
) -> Result<(), EstimateError> {
    for i in 1..=model.n() {
        let own = own_link_of(model, base, theta, i);
        let link = moving_link(model, i).to_string();
        let j = pseudo_inertia(&own);
        let ev = j.symmetric_eigenvalues();
        let lo = ev.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        let hi = ev.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        // Mass 0 is a massless link (a PSD J then has h = 0): physical.
        if lo < -1e-9 * hi.max(f64::MIN_POSITIVE) || own[9] < -1e-12 * hi {
            return Err(EstimateError::Unphysical {
                link,
                why: format!(
                    "mass {:.4e} kg, pseudo-inertia's smallest eigenvalue {lo:.3e}",
                    own[9]
                ),
            });
        }
    }
    for (j, (p, v)) in base.theta.parameters.iter().zip(theta).enumerate() {
        if matches!(
            p,
            StandardParameter::Armature { .. }
                | StandardParameter::Viscous { .. }
                | StandardParameter::Coulomb { .. }
        ) && *v < 0.0
        {
            return Err(EstimateError::Unphysical {
                link: String::new(),
                why: format!("{} = {v:.4e} is negative", base.theta.names[j]),
            });
        }
    }
    Ok(())
}

/// Body `i`'s own link's ten parameters in θ's order: the body's less what is fixed to it.
pub(crate) fn own_link_of(
    model: &Model,
    base: &BaseParameters,
    theta: &[f64],
    i: usize,
) -> [f64; 10] {
    let fixed = fixed_to_body(model, i);
    let first = base
        .theta
        .parameters
        .iter()
        .position(|p| *p == StandardParameter::Inertial { body: i, kind: 0 })
        .expect("every body has its ten");
    std::array::from_fn(|k| theta[first + k] - fixed[k])
}

/// J = [[½ tr(I) 𝟙 − I, h], [hᵀ, m]] of ten parameters in θ's order (I about the origin).
fn pseudo_inertia(p: &[f64; 10]) -> Matrix4<f64> {
    let [xx, xy, xz, yy, yz, zz, mx, my, mz, m] = *p;
    let half = (xx + yy + zz) * 0.5;
    Matrix4::new(
        half - xx,
        -xy,
        -xz,
        mx,
        -xy,
        half - yy,
        -yz,
        my,
        -xz,
        -yz,
        half - zz,
        mz,
        mx,
        my,
        mz,
        m,
    )
}

/// J's ten entries as a vector whose Euclidean norm is J's Frobenius norm (off-diagonal
/// entries × √2): in it, the nearest positive semi-definite J is the eigenvalue clip.
const SVEC: [(usize, usize); 10] = [
    (0, 0),
    (1, 1),
    (2, 2),
    (3, 3),
    (0, 1),
    (0, 2),
    (0, 3),
    (1, 2),
    (1, 3),
    (2, 3),
];

fn j_of_svec(y: &[f64]) -> Matrix4<f64> {
    let mut j = Matrix4::zeros();
    for (k, &(r, c)) in SVEC.iter().enumerate() {
        let v = if r == c {
            y[k]
        } else {
            y[k] / std::f64::consts::SQRT_2
        };
        j[(r, c)] = v;
        j[(c, r)] = v;
    }
    j
}

fn svec_of_j(j: &Matrix4<f64>, y: &mut [f64]) {
    for (k, &(r, c)) in SVEC.iter().enumerate() {
        y[k] = if r == c {
            j[(r, c)]
        } else {
            j[(r, c)] * std::f64::consts::SQRT_2
        };
    }
}

/// The ten parameters (θ's order) of a pseudo-inertia: m = J₃₃, h = J[0..3, 3], I = tr(Σ) 𝟙 − Σ
/// with Σ J's upper 3 × 3 block.
fn params_of_j(j: &Matrix4<f64>) -> [f64; 10] {
    let tr = j[(0, 0)] + j[(1, 1)] + j[(2, 2)];
    [
        tr - j[(0, 0)],
        -j[(0, 1)],
        -j[(0, 2)],
        tr - j[(1, 1)],
        -j[(1, 2)],
        tr - j[(2, 2)],
        j[(0, 3)],
        j[(1, 3)],
        j[(2, 3)],
        j[(3, 3)],
    ]
}

/// The physical fit as a convex problem in y: each body's own pseudo-inertia (svec), the
/// drive terms and offsets as they are; θ = θ_fixed + A y. Solved by ADMM (Boyd et al. 2011):
/// the quadratic step exact through one Cholesky factor (whatever the excitation's condition
/// number), the projection exact (each J's eigenvalue clip, friction and armature clipped at
/// 0), ρ balanced between the residuals.
fn physical(
    model: &Model,
    base: &BaseParameters,
    stack: &Stack,
    w: &[f64],
    prior_weight: f64,
    start: &[f64],
) -> Result<Vec<f64>, EstimateError> {
    let na = model.n_actuated();
    let p = base.theta.len();
    let mut y_data = stack.y.clone();
    let mut tau = stack.tau.clone();
    for row in 0..y_data.nrows() {
        y_data.row_mut(row).scale_mut(w[row % na]);
        tau[row] *= w[row % na];
    }
    let g_mat = y_data.transpose() * &y_data;
    let g_vec = y_data.transpose() * &tau;
    // The prior's weight is relative to the data, parameter by parameter: `prior_weight` of
    // the parameter's own column energy (a millionth of the largest, at least), so that it
    // pulls every estimate alike and holds the combinations the data leave free.
    let top = (0..p).fold(0.0f64, |a, j| a.max(g_mat[(j, j)]));
    let pull: Vec<f64> = (0..p)
        .map(|j| prior_weight * g_mat[(j, j)].max(1e-6 * top))
        .collect();
    // θ = offset + A y.
    let mut a = DMatrix::identity(p, p);
    let mut offset = DVector::zeros(p);
    let mut bodies = Vec::new();
    for i in 1..=model.n() {
        let first = base
            .theta
            .parameters
            .iter()
            .position(|q| *q == StandardParameter::Inertial { body: i, kind: 0 })
            .expect("every body has its ten");
        let fixed = fixed_to_body(model, i);
        for k in 0..10 {
            let mut e = [0.0; 10];
            e[k] = 1.0;
            let col = params_of_j(&j_of_svec(&e));
            for r in 0..10 {
                a[(first + r, first + k)] = col[r];
            }
            offset[first + k] = fixed[k];
        }
        bodies.push(first);
    }
    let nonnegative: Vec<usize> = (0..p)
        .filter(|&j| {
            matches!(
                base.theta.parameters[j],
                StandardParameter::Armature { .. }
                    | StandardParameter::Viscous { .. }
                    | StandardParameter::Coulomb { .. }
            )
        })
        .collect();
    // ½ yᵀ H y − qᵀ y: H = Aᵀ (G + Λ) A, q = Aᵀ (g + Λ θ₀ − (G + Λ) offset), Λ the pulls.
    let mut h_theta = g_mat;
    let mut rhs = g_vec;
    for j in 0..p {
        let k = pull[j];
        h_theta[(j, j)] += k;
        rhs[j] += k * base.theta.values[j];
    }
    rhs -= &h_theta * &offset;
    let h = a.transpose() * &h_theta * &a;
    let q = a.transpose() * rhs;
    // One scale per block (a cone stays a cone under it): unit mean curvature.
    let mut scale = vec![1.0; p];
    let block_of = |j: usize| bodies.iter().find(|&&f| j >= f && j < f + 10).copied();
    for j in 0..p {
        if block_of(j).is_none() {
            scale[j] = 1.0 / h[(j, j)].max(f64::MIN_POSITIVE).sqrt();
        }
    }
    for &f in &bodies {
        let mean = (f..f + 10).map(|j| h[(j, j)]).sum::<f64>() / 10.0;
        let d = 1.0 / mean.max(f64::MIN_POSITIVE).sqrt();
        for j in f..f + 10 {
            scale[j] = d;
        }
    }
    // In v = y / scale: H_v = D H D, q_v = D q.
    let dm = DVector::from_column_slice(&scale);
    let hv = DMatrix::from_fn(p, p, |r, c| h[(r, c)] * scale[r] * scale[c]);
    let qv = q.component_mul(&dm);
    let project = |v: &mut DVector<f64>| {
        for &f in &bodies {
            let d = scale[f];
            let y: Vec<f64> = (f..f + 10).map(|j| v[j] * d).collect();
            let e = j_of_svec(&y).symmetric_eigen();
            let vt = e.eigenvectors.transpose();
            let clipped =
                e.eigenvectors * Matrix4::from_diagonal(&e.eigenvalues.map(|x| x.max(0.0))) * vt;
            let mut out = [0.0; 10];
            svec_of_j(&clipped, &mut out);
            for k in 0..10 {
                v[f + k] = out[k] / d;
            }
        }
        for &j in &nonnegative {
            v[j] = v[j].max(0.0);
        }
    };
    // Start: the weighted estimate's θ, made physical.
    let a_inv = a.clone().try_inverse().expect("A is block-wise invertible");
    let mut z = (&a_inv * (DVector::from_column_slice(start) - &offset)).component_div(&dm);
    project(&mut z);
    let mut u = DVector::zeros(p);
    let mut rho = 1.0;
    let factor = |rho: f64| {
        let mut m = hv.clone();
        for j in 0..p {
            m[(j, j)] += rho;
        }
        nalgebra::Cholesky::new(m)
    };
    let mut chol = factor(rho)
        .ok_or_else(|| EstimateError::Solver("H + ρ𝟙 is not positive definite".into()))?;
    let (eps_abs, eps_rel) = (1e-9, 1e-8);
    let q_norm = qv.norm();
    let mut converged = false;
    for k in 0..ADMM_ITERATIONS {
        let v = chol.solve(&(&qv + (&z - &u) * rho));
        let z_old = z.clone();
        z = &v + &u;
        project(&mut z);
        u += &v - &z;
        let primal = (&v - &z).norm();
        let dual = rho * (&z - &z_old).norm();
        let tol_p = eps_abs * (p as f64).sqrt() + eps_rel * v.norm().max(z.norm());
        // The dual residual against the objective's own gradient scale, as OSQP measures it.
        let tol_d = eps_abs * (p as f64).sqrt() + eps_rel * (rho * u.norm()).max(q_norm);
        if primal < tol_p && dual < tol_d {
            converged = true;
            break;
        }
        if k % 50 == 49 {
            let new_rho = if primal > 10.0 * dual {
                (rho * 2.0).min(1e6)
            } else if dual > 10.0 * primal {
                (rho / 2.0).max(1e-6)
            } else {
                rho
            };
            if new_rho != rho {
                u *= rho / new_rho;
                rho = new_rho;
                chol = factor(rho).ok_or_else(|| {
                    EstimateError::Solver("H + ρ𝟙 is not positive definite".into())
                })?;
            }
        }
    }
    if !converged {
        return Err(EstimateError::Solver(format!(
            "ADMM did not converge in {ADMM_ITERATIONS} iterations (the data may barely excite some combination: see the condition number)"
        )));
    }
    let theta = &offset + &a * z.component_mul(&dm);
    Ok(theta.as_slice().to_vec())
}

/// The most ADMM iterations of the physical fit.
const ADMM_ITERATIONS: usize = 100_000;
