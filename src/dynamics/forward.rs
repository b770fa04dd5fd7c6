//! The closed chain's mass matrix, and what forward dynamics in actuated coordinates needs:
//! D_c q̈_a = τ_c − h_c, with D_c = Wᵀ D W and h_c = Wᵀ (D Ẇq̇_a + C + G), the closed chain's
//! torques at q̈_a = 0 (the closure supplies Ẇq̇_a as the passive accelerations then).

use std::fmt;

use nalgebra::DMatrix;

use super::{Workspace, crba};
use crate::closure::{ClosureError, ClosureWorkspace};
use crate::linalg::{cholesky_in_place, symmetric_eigenvalues};
use crate::model::Model;

/// D_c is treated as singular below this ratio of its smallest to largest eigenvalue.
pub const SINGULAR_RATIO: f64 = 1e-10;

#[derive(Clone, Debug, PartialEq)]
pub enum ForwardError {
    Closure(ClosureError),
    /// D_c lost rank (e.g. every mass on a joint's axis): q̈_a is not determined.
    Singular {
        ratio: f64,
    },
}

impl fmt::Display for ForwardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ForwardError::Closure(e) => write!(f, "{e}"),
            ForwardError::Singular { ratio } => write!(
                f,
                "the closed chain's mass matrix D_c = WᵀDW is singular (eigenvalue ratio {ratio:.2e}): some actuated joint moves no inertia here, so its acceleration is undetermined"
            ),
        }
    }
}

impl std::error::Error for ForwardError {}

/// Scratch for [`crate::pipeline::Pipeline::forward_dynamics`] and [`closed_mass_matrix`].
#[derive(Clone, Debug)]
pub struct ForwardWorkspace {
    d: DMatrix<f64>,
    dw: DMatrix<f64>,
    /// D_c of the last call, and the ratio of its smallest to largest eigenvalue.
    pub dc: DMatrix<f64>,
    pub ratio: f64,
    /// D_c's Cholesky factor (lower triangle) after a forward dynamics or a sensitivity step.
    pub chol: DMatrix<f64>,
    eig_work: DMatrix<f64>,
    eigenvalues: Vec<f64>,
    pub(crate) tau_tree: Vec<f64>,
    /// h_c of the last forward dynamics.
    pub h_c: Vec<f64>,
    pub(crate) zeros: Vec<f64>,
}

impl ForwardWorkspace {
    pub fn new(model: &Model) -> Self {
        let (n, na) = (model.n(), model.closure.n_actuated());
        ForwardWorkspace {
            d: DMatrix::zeros(n, n),
            dw: DMatrix::zeros(n, na),
            dc: DMatrix::zeros(na, na),
            ratio: 0.0,
            chol: DMatrix::zeros(na, na),
            eig_work: DMatrix::zeros(na, na),
            eigenvalues: vec![0.0; na],
            tau_tree: vec![0.0; n],
            h_c: vec![0.0; na],
            zeros: vec![0.0; na],
        }
    }
}

/// D_c = Wᵀ D W at the closure state in `cws` (solved just before), checked for singularity,
/// and its Cholesky factor in `fws.chol`.
pub fn closed_mass_matrix(
    model: &Model,
    ws: &mut Workspace,
    cws: &ClosureWorkspace,
    fws: &mut ForwardWorkspace,
) -> Result<(), ForwardError> {
    crba(model, ws, &cws.q, &mut fws.d);
    fws.d.mul_to(&cws.w, &mut fws.dw);
    cws.w.tr_mul_to(&fws.dw, &mut fws.dc);
    symmetric_eigenvalues(&fws.dc, &mut fws.eig_work, &mut fws.eigenvalues);
    let (lo, hi) = fws
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e.abs()))
        });
    fws.ratio = if hi > 0.0 { lo / hi } else { 0.0 };
    if hi.is_nan() || hi <= 0.0 || lo < SINGULAR_RATIO * hi {
        return Err(ForwardError::Singular { ratio: fws.ratio });
    }
    fws.chol.copy_from(&fws.dc);
    cholesky_in_place(&mut fws.chol).map_err(|_| ForwardError::Singular { ratio: fws.ratio })
}
