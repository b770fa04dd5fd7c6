//! The open tree's dynamics, one algorithm per file, free functions over
//! `(&Model, &mut Workspace)`. Joint vectors (`q`, `tau`, ...) have one entry per tree joint:
//! link `i` ↔ index `i - 1`. Nothing here knows of the loops.
//!
//! The passes that carry the work (`multiversion(targets("x86_64+avx2+fma"))`) are compiled
//! twice, for baseline x86-64 and for x86-64-v3 (AVX2, FMA: every x86 CPU since 2013), and each
//! call runs the build this CPU supports (detected once, cached). The v3 build's three-operand
//! instructions drop most of the register copies that two-operand SSE2 code spends on the small
//! 3 × 3 products. Rust never fuses a multiply and an add on its own, so both builds round
//! alike. Other architectures, and the `portable` feature, get the one baseline build.

mod crba;
mod derivatives;
mod drive;
mod regressor;
mod rnea;
mod workspace;

pub use crba::{Convention, crba, crba_in};
pub(crate) use derivatives::inertia_change_torques_in_base;
pub use derivatives::{RneaDerivatives, rnea_derivatives};
pub(crate) use drive::{ARMATURE, COULOMB, OFFSET, VISCOUS, add_drive_torques, coulomb_sign_slope};
pub use drive::{COULOMB_VELOCITY, coulomb_sign};
pub use regressor::regressor;
pub(crate) use regressor::{inertia_change_torques, regressor_from_motion};
pub(crate) use rnea::rnea_at_poses;
pub use rnea::{bias_and_gravity, rnea};
pub use workspace::Workspace;
