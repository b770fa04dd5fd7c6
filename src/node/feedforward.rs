//! Feedforward torques for a controller: τ_c of a planned trajectory (`JointTrajectory` in, the
//! same trajectory with efforts out) and of each answered joint state in a controller's joint
//! order (`Float64MultiArray`). No DDS here: the node and `loopdyn solve --trajectory` run this.

use std::fmt;
use std::sync::Arc;

use super::messages::{Float64MultiArray, JointTrajectory, JointTrajectoryPoint};
use crate::closure::ClosureError;
use crate::model::Description;
use crate::pipeline::Pipeline;

/// What the feedforward torques are (parameter `feedforward_mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeedforwardMode {
    /// τ_c of the motion: q, q̇ and q̈.
    InverseDynamics,
    /// Gravity compensation: τ_c at q with q̇ = q̈ = 0.
    Gravity,
}

impl FeedforwardMode {
    pub(crate) fn parse(s: &str) -> Result<Self, String> {
        match s {
            "inverse_dynamics" => Ok(Self::InverseDynamics),
            "gravity" => Ok(Self::Gravity),
            other => Err(format!("'{other}' is not one of inverse_dynamics, gravity")),
        }
    }

    #[cfg_attr(not(feature = "ros"), allow(dead_code))]
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Self::InverseDynamics => "inverse_dynamics",
            Self::Gravity => "gravity",
        }
    }
}

/// Why a trajectory got no efforts. Points are numbered from 0, as in the message.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum TrajectoryError {
    /// An actuated joint the trajectory does not name.
    MissingJoint(String),
    /// A name that is no moving joint of the robot (`fixed`: a fixed joint of it).
    UnknownJoint {
        name: String,
        fixed: bool,
    },
    DuplicateJoint(String),
    /// A point's field whose length is neither 0 nor the number of joint names.
    Length {
        point: usize,
        field: &'static str,
        len: usize,
        names: usize,
    },
    NonFinite {
        point: usize,
        field: &'static str,
    },
    /// `time_from_start` does not increase from the point before.
    NotIncreasing {
        point: usize,
    },
    /// The loops do not close at this point.
    Closure {
        point: usize,
        t: f64,
        error: ClosureError,
    },
    NonFiniteResult {
        point: usize,
    },
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use TrajectoryError as E;
        match self {
            E::MissingJoint(j) => write!(f, "the trajectory does not name actuated joint '{j}'"),
            E::UnknownJoint { name, fixed: true } => write!(
                f,
                "joint '{name}' is a fixed joint of the robot (it has no effort)"
            ),
            E::UnknownJoint { name, .. } => write!(f, "'{name}' is not a joint of the robot"),
            E::DuplicateJoint(j) => write!(f, "joint '{j}' is named twice"),
            E::Length {
                point,
                field,
                len,
                names,
            } => write!(
                f,
                "point {point}: {field} has {len} values for {names} joint names (0 or {names})"
            ),
            E::NonFinite { point, field } => write!(f, "point {point}: {field} is not finite"),
            E::NotIncreasing { point } => write!(
                f,
                "point {point}: time_from_start does not increase from the point before"
            ),
            E::Closure { point, t, error } => write!(
                f,
                "point {point} (time_from_start {t} s): the loops cannot be closed: {error}"
            ),
            E::NonFiniteResult { point } => {
                write!(f, "point {point}: the torques are not finite")
            }
        }
    }
}

impl std::error::Error for TrajectoryError {}

/// The three-point derivative at `t[k]` of samples `f` on the increasing times `t` (the
/// derivative of the parabola through point k and its two neighbours, one-sided at the ends):
/// exact for quadratics, second order on non-uniform times.
fn derivative(t: &[f64], f: &[f64], k: usize) -> f64 {
    let n = t.len();
    match n {
        0 | 1 => 0.0,
        2 => (f[1] - f[0]) / (t[1] - t[0]),
        _ => {
            let c = k.clamp(1, n - 2);
            let (h1, h2) = (t[c] - t[c - 1], t[c + 1] - t[c]);
            let (f0, f1, f2) = (f[c - 1], f[c], f[c + 1]);
            // The parabola's slope at t[k], for k = c − 1, c or c + 1.
            let x = t[k] - t[c];
            let slope_c = (-h2 / (h1 * (h1 + h2))) * f0
                + ((h2 - h1) / (h1 * h2)) * f1
                + (h1 / (h2 * (h1 + h2))) * f2;
            slope_c + x * second(h1, h2, f0, f1, f2)
        }
    }
}

/// The second derivative of the parabola through three points at spacings `h1`, `h2`.
fn second(h1: f64, h2: f64, f0: f64, f1: f64, f2: f64) -> f64 {
    2.0 * (f0 / (h1 * (h1 + h2)) - f1 / (h1 * h2) + f2 / (h2 * (h1 + h2)))
}

/// The slot of every actuated joint in the trajectory's names, and the tree index of every
/// name; checks the names and each point's fields and times.
fn check(
    d: &Description,
    m: &crate::model::Model,
    traj: &JointTrajectory,
) -> Result<(Vec<usize>, Vec<usize>), TrajectoryError> {
    let names = &traj.joint_names;
    let mut tree = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        let Some(i) = m.joint_index(name) else {
            return Err(TrajectoryError::UnknownJoint {
                name: name.clone(),
                fixed: d.joint(name).is_some(),
            });
        };
        if names[..k].contains(name) {
            return Err(TrajectoryError::DuplicateJoint(name.clone()));
        }
        tree.push(i);
    }
    let slots = m
        .actuated()
        .iter()
        .map(|i| {
            tree.iter()
                .position(|j| j == i)
                .ok_or_else(|| TrajectoryError::MissingJoint(m.joint_names()[i - 1].clone()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut before = f64::NEG_INFINITY;
    for (k, p) in traj.points.iter().enumerate() {
        for (field, v, may_be_empty) in [
            ("positions", &p.positions, false),
            ("velocities", &p.velocities, true),
            ("accelerations", &p.accelerations, true),
            ("effort", &p.effort, true),
        ] {
            if v.len() != names.len() && !(may_be_empty && v.is_empty()) {
                return Err(TrajectoryError::Length {
                    point: k,
                    field,
                    len: v.len(),
                    names: names.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(TrajectoryError::NonFinite { point: k, field });
            }
        }
        let t = p.time_from_start.seconds();
        if t <= before {
            return Err(TrajectoryError::NotIncreasing { point: k });
        }
        before = t;
    }
    Ok((slots, tree))
}

/// `traj` with every point's velocities, accelerations and efforts: τ_c (of `mode`) for the
/// actuated joints, 0 for passive ones (no drive acts on them; the loop carries them). Missing
/// velocities of an actuated joint are the three-point derivative of its positions, missing
/// accelerations that of its velocities; a passive joint's come from the closed loop. Points are
/// solved in order from the reference configuration, each from the one before.
pub(crate) fn with_effort(
    pipeline: &mut Pipeline,
    mode: FeedforwardMode,
    traj: &JointTrajectory,
) -> Result<JointTrajectory, TrajectoryError> {
    let (slots, tree) = check(pipeline.description(), pipeline.model(), traj)?;
    let t: Vec<f64> = traj
        .points
        .iter()
        .map(|p| p.time_from_start.seconds())
        .collect();
    let n = traj.joint_names.len();
    // Per name: positions, then velocities (given, else derived) along the points.
    let column = |k: usize, f: &dyn Fn(&JointTrajectoryPoint) -> &Vec<f64>| -> Vec<f64> {
        traj.points
            .iter()
            .map(|p| f(p).get(k).copied().unwrap_or(f64::NAN))
            .collect()
    };
    let mut qd = vec![vec![0.0; traj.points.len()]; n];
    let mut qdd = vec![vec![0.0; traj.points.len()]; n];
    for k in 0..n {
        let q = column(k, &|p| &p.positions);
        let v = column(k, &|p| &p.velocities);
        for j in 0..t.len() {
            qd[k][j] = if v[j].is_nan() {
                derivative(&t, &q, j)
            } else {
                v[j]
            };
        }
        let a = column(k, &|p| &p.accelerations);
        for j in 0..t.len() {
            qdd[k][j] = if a[j].is_nan() {
                derivative(&t, &qd[k], j)
            } else {
                a[j]
            };
        }
    }
    let na = slots.len();
    let (mut qa, mut qda, mut qdda) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let mut out = traj.clone();
    pipeline.restart();
    for (j, point) in out.points.iter_mut().enumerate() {
        for (a, &s) in slots.iter().enumerate() {
            qa[a] = point.positions[s];
            (qda[a], qdda[a]) = match mode {
                FeedforwardMode::InverseDynamics => (qd[s][j], qdd[s][j]),
                FeedforwardMode::Gravity => (0.0, 0.0),
            };
        }
        pipeline
            .step(&qa, &qda, &qdda)
            .map_err(|error| TrajectoryError::Closure {
                point: j,
                t: t[j],
                error,
            })?;
        if !pipeline.tau_c().iter().all(|v| v.is_finite()) {
            return Err(TrajectoryError::NonFiniteResult { point: j });
        }
        let given_v = !point.velocities.is_empty();
        let given_a = !point.accelerations.is_empty();
        point.velocities.resize(n, 0.0);
        point.accelerations.resize(n, 0.0);
        point.effort = vec![0.0; n];
        for (k, &i) in tree.iter().enumerate() {
            let actuated = slots.contains(&k);
            if !given_v {
                point.velocities[k] = if actuated || mode == FeedforwardMode::Gravity {
                    qd[k][j]
                } else {
                    pipeline.qd()[i - 1]
                };
            }
            if !given_a {
                point.accelerations[k] = if actuated || mode == FeedforwardMode::Gravity {
                    qdd[k][j]
                } else {
                    pipeline.qdd()[i - 1]
                };
            }
        }
        for (a, &s) in slots.iter().enumerate() {
            point.effort[s] = pipeline.tau_c()[a];
        }
    }
    pipeline.restart();
    Ok(out)
}

/// τ_c of every answered joint state in a controller's joint order, for an effort controller
/// (`std_msgs/Float64MultiArray`, as ros2_controllers' `JointGroupEffortController` reads it).
pub(crate) struct EffortCommand {
    /// Per entry of the command: the actuated joint's index in [`Model::actuated`] order.
    slots: Vec<usize>,
    /// Solves the gravity-compensation state (q̇ = q̈ = 0) beside the main stream.
    gravity: Option<(Pipeline, Vec<f64>)>,
    pub(crate) message: Arc<Float64MultiArray>,
}

impl EffortCommand {
    /// The command for `joints` (empty: the actuated joints in URDF order). Every joint must be
    /// an actuated joint, named once.
    pub(crate) fn new(
        pipeline: &Pipeline,
        joints: &[String],
        mode: FeedforwardMode,
    ) -> Result<EffortCommand, String> {
        let m = pipeline.model();
        let actuated = m.actuated_names();
        let slots = if joints.is_empty() {
            (0..actuated.len()).collect()
        } else {
            let mut slots = Vec::with_capacity(joints.len());
            for (k, j) in joints.iter().enumerate() {
                let Some(a) = actuated.iter().position(|n| n == j) else {
                    let why = if m.joint_index(j).is_some() {
                        "a passive joint (no drive acts on it)"
                    } else {
                        "not a moving joint of the robot"
                    };
                    return Err(format!(
                        "parameter 'effort_command_joints': '{j}' is {why}; the actuated joints are {}",
                        actuated.join(", ")
                    ));
                };
                if joints[..k].contains(j) {
                    return Err(format!(
                        "parameter 'effort_command_joints': '{j}' is named twice"
                    ));
                }
                slots.push(a);
            }
            slots
        };
        let gravity = (mode == FeedforwardMode::Gravity)
            .then(|| (pipeline.without_sensitivity(), vec![0.0; actuated.len()]));
        let message = Arc::new(Float64MultiArray {
            data: vec![0.0; slots.len()],
            ..Default::default()
        });
        Ok(EffortCommand {
            slots,
            gravity,
            message,
        })
    }

    /// Fills the message for the sample `pipeline` just solved at actuated positions `qa`
    /// (nothing is allocated).
    pub(crate) fn update(&mut self, pipeline: &Pipeline, qa: &[f64]) -> Result<(), ClosureError> {
        let tau = match &mut self.gravity {
            None => pipeline.tau_c(),
            Some((p, zeros)) => {
                p.step(qa, zeros, zeros)?;
                p.tau_c()
            }
        };
        let data = &mut Arc::make_mut(&mut self.message).data;
        for (v, &a) in data.iter_mut().zip(&self.slots) {
            *v = tau[a];
        }
        Ok(())
    }

    /// Forgets the stream (the gravity state is reached from the reference again).
    pub(crate) fn restart(&mut self) {
        if let Some((p, _)) = &mut self.gravity {
            p.restart();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact on a quadratic at every point, ends included, on non-uniform times.
    #[test]
    fn three_point_derivatives_are_exact_for_quadratics() {
        let t = [0.0, 0.1, 0.35, 0.4, 1.0];
        let f: Vec<f64> = t.iter().map(|t| 2.0 - 3.0 * t + 5.0 * t * t).collect();
        for k in 0..t.len() {
            let exact = -3.0 + 10.0 * t[k];
            assert!((derivative(&t, &f, k) - exact).abs() < 1e-12, "{k}");
        }
        assert_eq!(derivative(&t[..1], &f[..1], 0), 0.0);
        assert!((derivative(&t[..2], &f[..2], 1) - (f[1] - f[0]) / 0.1).abs() < 1e-12);
    }
}
