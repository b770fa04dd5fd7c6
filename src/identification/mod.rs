//! From torques to parameter values: the closed chain's regressor and its identifiable
//! combinations.
//!
//! τ_c is linear in every body's ten inertial parameters and every joint's drive terms:
//! τ_c = Wᵀ (Y π + Y_drive δ) + f_o = Y_c θ, where θ is the **standard parameter** vector
//! ([`standard`]). Not every standard parameter moves τ_c on its own: some never do, others
//! only in fixed combinations. [`base`] finds the combinations, the **base parameters**, which
//! are what torque data can determine.

pub mod base;
pub mod estimate;
pub mod excitation;
pub mod signals;
pub mod standard;

pub use base::{BaseError, BaseParameter, BaseParameters};
pub use standard::{ClosedRegressor, StandardParameter, StandardParameters};
