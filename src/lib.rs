//! # loopdyn — inverse dynamics and sensitivities of robots with closed kinematic chains
//!
//! After Song & Lee, "Dynamic Equations of Robots and Sensitivity Analysis":
//!
//! 1. The robot is a tree numbered from the base (link 0); its topology is the **FATHER array**,
//!    `father[i]` being the link next to link `i` toward the base ([`Model::father`]).
//! 2. A closed chain is **virtually cut** at passive joints; the open tree's torques
//!    τ = D(q) q̈ + C(q, q̇) + G(q) (eq. 2) come from RNEA ([`dynamics::rnea`]).
//! 3. The cut is put back through **W = ∂q/∂q_a** (eq. 6): q_p follows from q_a by explicit
//!    relations (eq. 8) or by solving the loop-closure constraint ([`closure`]), and the
//!    actuated torques of the real mechanism are **τ_c = Wᵀ τ** (eq. 7).
//! 4. **Torque sensitivity** η = ∂τ_c/∂p (eq. 14) for any named parameter p: exactly through
//!    the regressor for inertial parameters, by forward-mode differentiation
//!    ([`scalar::Dual`]) for geometric ones. **Trajectory sensitivity** σ = ∂q_a/∂p (eq. 13)
//!    integrates D_c σ̈ + (∂τ_c/∂q̇_a) σ̇ + (∂τ_c/∂q_a) σ = −η along a motion.
//!
//! The layers import one way: [`model`] (constant) → `kinematics` → [`closure`] and
//! [`dynamics`] (the open tree; neither knows the other) → [`closed_chain`] → [`sensitivity`]
//! and [`identification`] → [`pipeline`] → [`simulation`] → `node` → `io` → `cli` (`tests/layers.rs` checks it). The
//! math knows nothing of ROS: without its default features (`cli`, `ros`) the crate is the
//! dynamics alone.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/five_link.urdf");
//! let mut p = loopdyn::Pipeline::from_urdf_file(urdf, &["link2/mass", "joint3/origin_x"])?;
//! // q_a, q̇_a, q̈_a of the actuated joints (joint1, joint2, joint4), one sample of a stream.
//! p.step(&[0.3, 1.9, 0.2], &[1.0, 2.0, 1.0], &[0.0, 0.0, 0.0])?;
//! let tau_c = p.tau_c(); // N·m, actuated joints in URDF order
//! let eta = p.eta(); // ∂τ_c/∂p: one column per parameter
//! assert_eq!((tau_c.len(), eta.ncols()), (3, 2));
//! assert!((p.w()[(2, 1)] + 1.0).abs() < 1e-12); // W: q3 = 2π − q2 + q4 (the paper's eq. 9)
//! # Ok(()) }
//! ```

pub mod closed_chain;
pub mod closure;
pub mod dynamics;
pub mod identification;
mod interpolation;
mod kinematics;
mod linalg;
pub mod model;
pub mod ode;
pub mod pipeline;
pub mod scalar;
pub mod sensitivity;
pub mod simulation;
mod spatial;

#[cfg(feature = "cli")]
mod io;
#[cfg(any(feature = "cli", feature = "ros"))]
pub mod node;

#[cfg(feature = "cli")]
pub mod cli;

pub use model::{Description, Model, ModelError, ParamId};
pub use pipeline::{Pipeline, SetupError};
