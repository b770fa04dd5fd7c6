//! Sensitivities of the closed chain to model parameters (the paper's §3): the torques' η
//! (eq. 14) and the motion's σ (eq. 13), offline along a nominal function or along a stream.

mod derivatives;
mod dual_chain;
mod streaming;
mod torque;
mod trajectory;

pub use streaming::StreamingTrajectory;
pub(crate) use torque::TorqueSensitivity;
pub use torque::{Unusable, UnusableParameter};
pub use trajectory::{Integration, Nominal, TrajectorySensitivity};
