//! The open tree's dynamics, one algorithm per file, free functions over `(&Model, &mut Workspace)`.
//! Joint vectors (`q`, `tau`, ...) have one entry per tree joint: link `i` ↔ index `i - 1`.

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
