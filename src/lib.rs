//! # loopdyn — inverse dynamics and sensitivities of robots with closed kinematic chains
//!
//! After Song & Lee, "Dynamic Equations of Robots and Sensitivity Analysis":
//!
//! 1. The robot is a tree numbered from the base (link 0); its topology is the **FATHER array**,
//!    `father[i]` being the link next to link `i` toward the base ([`model::Topology`]).
//! 2. A closed chain is **virtually cut** at passive joints; the open tree's torques
//!    τ = D(q) q̈ + C(q, q̇) + G(q) (eq. 2) come from RNEA ([`dynamics::rnea`]).
//! 3. The cut is put back through **W = ∂q/∂q_a** (eq. 6): q_p follows from q_a by explicit
//!    relations (eq. 8) or by solving the loop-closure constraint ([`closure::solve`]), and the
//!    actuated torques of the real mechanism are **τ_c = Wᵀ τ** (eq. 7).
//! 4. **Torque sensitivity** η = ∂τ_c/∂p (eq. 14) for any named parameter p
//!    ([`sensitivity::torque`]): exactly through the regressor for inertial parameters, by
//!    forward-mode differentiation ([`scalar::Dual`]) for geometric ones.
//!
//! The math knows nothing of ROS. A [`model::Model`] is constant; every per-sample algorithm
//! writes into a preallocated workspace.

pub mod closure;
pub mod dynamics;
pub mod io;
pub mod linalg;
pub mod model;
pub mod node;
pub mod ode;
pub mod pipeline;
pub mod scalar;
pub mod sensitivity;
pub mod simulation;
pub mod spatial;
