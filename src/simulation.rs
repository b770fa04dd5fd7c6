//! Integrating the closed chain's forward dynamics under given actuated torques.

use crate::closed_chain::{ForwardError, ForwardWorkspace, IntegrationError};
use crate::ode::{Dopri5, OdeError, Tolerances};
use crate::pipeline::Pipeline;

/// States `[q_a..., q̇_a...]` at each of `times` (the first is the initial time), starting from
/// `qa0`, `qda0`, under torques `torque(t, τ_c)`; on failure, the states reached so far and why
/// (when and, near a singular D_c, how singular).
pub fn simulate(
    pipeline: &mut Pipeline,
    torque: &mut dyn FnMut(f64, &mut [f64]),
    qa0: &[f64],
    qda0: &[f64],
    times: &[f64],
    tol: &Tolerances,
) -> (Vec<Vec<f64>>, Result<(), IntegrationError>) {
    let na = qa0.len();
    let mut fws = ForwardWorkspace::new(pipeline.model());
    let mut y: Vec<f64> = qa0.iter().chain(qda0).copied().collect();
    let mut tau = vec![0.0; na];
    let mut out = vec![y.clone()];
    let mut h = 1e-3;
    let mut ode = Dopri5::new(2 * na);
    pipeline.restart();
    for w in times.windows(2) {
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ForwardError> {
            torque(t, &mut tau);
            dy[..na].copy_from_slice(&y[na..]);
            let (q, v) = y.split_at(na);
            pipeline
                .chain
                .forward_dynamics(&mut fws, (q, v), &tau, &mut dy[na..])
        };
        match ode.integrate(&mut f, w[0], w[1], &mut y, &mut h, tol) {
            Ok(()) => {}
            Err(OdeError::StepTooSmall { t, h }) => {
                // Say why the step collapsed: how close D_c is to singular where it stopped.
                let (q, v) = y.split_at(na);
                let mut qdd = vec![0.0; na];
                torque(t, &mut tau);
                let there = pipeline
                    .chain
                    .forward_dynamics(&mut fws, (q, v), &tau, &mut qdd)
                    .map(|()| fws.eigenvalue_ratio());
                return (out, Err(IntegrationError::StepTooSmall { t, h, there }));
            }
            Err(OdeError::Rhs { t, error }) => {
                return (out, Err(IntegrationError::At { t, error }));
            }
        }
        out.push(y.clone());
    }
    (out, Ok(()))
}
