//! Sensitivities of the closed chain to model parameters (the paper's §3).

pub mod torque;

pub use torque::TorqueSensitivity;
