//! Sensitivities of the closed chain to model parameters (the paper's §3).

pub mod dual_chain;
pub mod torque;
pub mod trajectory;

pub use torque::TorqueSensitivity;
pub use trajectory::{ClosedChainDerivatives, TrajectorySensitivity};
