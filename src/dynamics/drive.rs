//! The joints' drive terms: what a joint's torque carries beside the rigid bodies' (viscous and
//! Coulomb friction, the rotor's reflected inertia), τ_i += f_v q̇_i + f_c s(q̇_i) + I_a q̈_i, and
//! their regressor columns. The actuator offset is the closed chain's (an actuated joint's
//! motor), added to τ_c in [`crate::closed_chain`].
//!
//! Coulomb friction's sign(q̇) jumps at rest, where no solver or integrator can follow it:
//! s(q̇) = tanh(q̇ / [`COULOMB_VELOCITY`]), within 1 % of ±1 beyond 2.6 × that velocity.

use crate::model::Model;
use crate::scalar::Scalar;

/// Indices into [`Model::drive`]'s four terms.
pub(crate) const VISCOUS: usize = 0;
pub(crate) const COULOMB: usize = 1;
pub(crate) const ARMATURE: usize = 2;
pub(crate) const OFFSET: usize = 3;

/// The velocity (rad/s, or m/s for a prismatic joint) over which Coulomb friction changes sign.
pub const COULOMB_VELOCITY: f64 = 0.01;

/// s(q̇): the smooth sign of a joint velocity that scales Coulomb friction.
#[inline]
pub fn coulomb_sign<S: Scalar>(qd: S) -> S {
    (qd * (1.0 / COULOMB_VELOCITY)).tanh()
}

/// ds/dq̇.
#[inline]
pub(crate) fn coulomb_sign_slope(qd: f64) -> f64 {
    let t = (qd / COULOMB_VELOCITY).tanh();
    (1.0 - t * t) / COULOMB_VELOCITY
}

/// Adds every joint's drive torque at (q̇, q̈) to the tree's `tau` (nothing for a model
/// without drive terms).
pub(crate) fn add_drive_torques<S: Scalar>(model: &Model<S>, qd: &[S], qdd: &[S], tau: &mut [S]) {
    if !model.has_drive {
        return;
    }
    for i in 1..=model.n() {
        let d = model.drive[i];
        let (viscous, coulomb, armature) = (d[VISCOUS], d[COULOMB], d[ARMATURE]);
        let (v, a) = (qd[i - 1], qdd[i - 1]);
        tau[i - 1] += viscous * v + coulomb * coulomb_sign(v) + armature * a;
    }
}
