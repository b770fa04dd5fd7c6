//! The open tree's dynamics, one algorithm per file, free functions over `(&Model, &mut Workspace)`.
//! Joint vectors (`q`, `tau`, ...) have one entry per tree joint: link `i` ↔ index `i - 1`.
//!
//! The passes that carry the work (`multiversion(targets("x86_64+avx2+fma"))`) are compiled
//! twice, for baseline x86-64 and for x86-64-v3 (AVX2, FMA: every x86 CPU since 2013), and each
//! call runs the build this CPU supports (detected once, cached). The v3 build's three-operand
//! instructions drop most of the register copies that two-operand SSE2 code spends on the small
//! 3 × 3 products: measured 0–15 % faster per algorithm, never slower. Rust never fuses a
//! multiply and an add on its own, so both builds round alike. Other architectures, and the
//! `portable` feature, get the one baseline build.

pub mod crba;
pub mod derivatives;
pub mod forward;
pub mod regressor;
pub mod rnea;
pub(crate) mod workspace;

pub use crba::{Convention, crba, crba_in};
pub use derivatives::{RneaDerivatives, rnea_derivatives};
pub use forward::{ForwardError, ForwardWorkspace, closed_mass_matrix};
pub use regressor::{inertia_change_torques, regressor};
pub use rnea::{bias_and_gravity, rnea, rnea_at_poses};
pub use workspace::{Workspace, forward_kinematics};
