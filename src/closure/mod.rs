//! Putting the virtual cut back (the paper's §2.3).
//!
//! The tree's joints are **actuated** (q_a, given), **coupled** (explicit relations, eq. 8, and
//! `<mimic>`) or **passive** (q_p, fixed by the geometric loop-closure constraints and solved
//! numerically); the model says which (`model/loops.rs`). From q_a, q̇_a, q̈_a, the closure gives
//! every tree joint's q, q̇, q̈ and W = ∂q/∂q_a (eq. 6), and projects tree torques onto the
//! actuated joints, τ_c = Wᵀ τ (eq. 7).
//!
//! By lifetime: `assembly.rs` is checked once, when a closed chain is set up; `solve.rs` runs
//! per sample; `workspace.rs` holds its results; `constraint.rs` is one loop joint's residual.

mod assembly;
mod constraint;
mod solve;
mod workspace;

pub(crate) use assembly::Assembly;
pub use assembly::{AssemblyError, AssemblyErrorKind};
pub(crate) use solve::{Guess, solve};
pub use solve::{INEXACT_RESIDUAL, SINGULAR_CONDITION, WARN_CONDITION};
pub(crate) use workspace::ClosureWorkspace;

use std::fmt;

/// Why a closed-chain state could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ClosureError {
    /// The passive joints' constraint Jacobian lost rank: the loop is at a singular configuration.
    Singular {
        rank: usize,
        needed: usize,
        ratio: f64,
    },
    /// Newton's method did not close the loops.
    NoConvergence { residual: f64, iterations: usize },
    /// The seeded parameter cannot change without opening a loop (say, an out-of-plane offset
    /// of a planar loop): ∂r/∂p is not in the span of the passive joints' constraint Jacobian.
    OpensLoop { rate: f64 },
    /// The actuated joints are further from the last closed configuration than continuation
    /// walks in one sample (m, or rad with angles modulo 2π).
    TooFar { span: f64 },
    /// An actuated angle beyond ±1e9 rad, where a double no longer resolves it to 1e-7 rad
    /// (tree joint `joint`).
    AngleTooLarge { joint: usize, value: f64 },
}

impl fmt::Display for ClosureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClosureError::Singular {
                rank,
                needed,
                ratio,
            } => write!(
                f,
                "the loop is singular here: the passive joints' constraint Jacobian has rank {rank} < {needed} (pivot ratio {ratio:.2e})"
            ),
            ClosureError::NoConvergence {
                residual,
                iterations,
            } => write!(
                f,
                "the loops do not close: residual {residual:.3e} after {iterations} Newton iterations"
            ),
            ClosureError::TooFar { span } => write!(
                f,
                "the actuated joints are {span:.3e} (m, or rad modulo 2π) from the last closed configuration: further than one sample may move (100)"
            ),
            ClosureError::AngleTooLarge { joint, value } => write!(
                f,
                "tree joint {joint}'s angle {value:e} rad is beyond ±1e9 rad, where a double no longer resolves an angle to 1e-7 rad"
            ),
            ClosureError::OpensLoop { rate } => write!(
                f,
                "changing this parameter opens a loop (the closure residual changes at {rate:.3e} per unit, and no passive joint can take it up)"
            ),
        }
    }
}

impl std::error::Error for ClosureError {}
