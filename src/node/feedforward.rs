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
    /// More points than [`MAX_POINTS`].
    TooLong(usize),
    /// A `time_from_start` that is negative or not normalized.
    BadTime {
        point: usize,
        sec: i32,
        nanosec: u32,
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
                write!(f, "point {point}: the results are not finite")
            }
            E::TooLong(n) => write!(f, "{n} points: at most {MAX_POINTS} (split the trajectory)"),
            E::BadTime {
                point,
                sec,
                nanosec,
            } => write!(
                f,
                "point {point}: time_from_start {{sec: {sec}, nanosec: {nanosec}}} is negative or has nanosec ≥ 1e9"
            ),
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

/// Most points a trajectory may have: it is solved on the node's event loop, point by point.
pub(crate) const MAX_POINTS: usize = 10_000;

/// Where a trajectory's values go.
struct Layout {
    /// Per actuated joint ([`crate::model::Model::actuated`] order): its slot in the names.
    slots: Vec<usize>,
    /// Per name: its tree index.
    tree: Vec<usize>,
    /// Per point: its time from the first (s).
    t: Vec<f64>,
}

/// The trajectory's [`Layout`], with its names, each point's fields and times checked.
fn check(
    d: &Description,
    m: &crate::model::Model,
    traj: &JointTrajectory,
) -> Result<Layout, TrajectoryError> {
    if traj.points.len() > MAX_POINTS {
        return Err(TrajectoryError::TooLong(traj.points.len()));
    }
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
    // Times in integer nanoseconds, so that no spacing is lost to a large `sec`.
    let mut ns = Vec::with_capacity(traj.points.len());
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
        let d = p.time_from_start;
        if d.sec < 0 || d.nanosec >= 1_000_000_000 {
            return Err(TrajectoryError::BadTime {
                point: k,
                sec: d.sec,
                nanosec: d.nanosec,
            });
        }
        let t = d.sec as i64 * 1_000_000_000 + d.nanosec as i64;
        if ns.last().is_some_and(|&before| t <= before) {
            return Err(TrajectoryError::NotIncreasing { point: k });
        }
        ns.push(t);
    }
    let t = ns.iter().map(|&t| (t - ns[0]) as f64 * 1e-9).collect();
    Ok(Layout { slots, tree, t })
}

/// `traj` with every point's velocities, accelerations and efforts: τ_c (of `mode`) for the
/// actuated joints, 0 for passive ones (no drive acts on them; the loop carries them). Missing
/// velocities of an actuated joint are the three-point derivative of its positions, missing
/// accelerations that of its velocities; a passive joint's come from the closed loop. Points are
/// solved in order from the reference configuration, each from the one before. Also returns the
/// largest distance of a given passive position from the loop's solution.
pub(crate) fn with_effort(
    pipeline: &mut Pipeline,
    mode: FeedforwardMode,
    traj: &JointTrajectory,
) -> Result<(JointTrajectory, f64), TrajectoryError> {
    if traj.points.is_empty() {
        // joint_trajectory_controller's "stop": nothing to solve.
        return Ok((traj.clone(), 0.0));
    }
    let Layout { slots, tree, t } = check(pipeline.description(), pipeline.model(), traj)?;
    let n = traj.joint_names.len();
    let points = traj.points.len();
    let column = |k: usize, f: &dyn Fn(&JointTrajectoryPoint) -> &Vec<f64>| -> Vec<f64> {
        traj.points
            .iter()
            .map(|p| f(p).get(k).copied().unwrap_or(f64::NAN))
            .collect()
    };
    // Per actuated joint (slot order): velocities and accelerations, given or derived.
    let na = slots.len();
    let mut qd = vec![vec![0.0; points]; na];
    let mut qdd = vec![vec![0.0; points]; na];
    for (a, &s) in slots.iter().enumerate() {
        let q = column(s, &|p| &p.positions);
        let v = column(s, &|p| &p.velocities);
        for j in 0..points {
            qd[a][j] = if v[j].is_nan() {
                derivative(&t, &q, j)
            } else {
                v[j]
            };
        }
        let acc = column(s, &|p| &p.accelerations);
        for j in 0..points {
            qdd[a][j] = if acc[j].is_nan() {
                derivative(&t, &qd[a], j)
            } else {
                acc[j]
            };
        }
    }
    let (mut qa, mut qda, mut qdda) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let zeros = vec![0.0; na];
    let mut q = Vec::new();
    let mut worst = 0.0f64;
    let mut out = traj.clone();
    pipeline.restart();
    for (j, point) in out.points.iter_mut().enumerate() {
        for a in 0..na {
            qa[a] = point.positions[slots[a]];
            (qda[a], qdda[a]) = (qd[a][j], qdd[a][j]);
        }
        let closure = |error| TrajectoryError::Closure {
            point: j,
            t: traj.points[j].time_from_start.seconds(),
            error,
        };
        // The motion's state first (the passive joints' velocities and accelerations); for
        // gravity compensation τ_c again at the same closed q, at rest.
        pipeline.step(&qa, &qda, &qdda).map_err(closure)?;
        point.velocities.resize(n, 0.0);
        point.accelerations.resize(n, 0.0);
        let (given_v, given_a) = (
            !traj.points[j].velocities.is_empty(),
            !traj.points[j].accelerations.is_empty(),
        );
        for (k, &i) in tree.iter().enumerate() {
            if let Some(a) = slots.iter().position(|&s| s == k) {
                point.velocities[k] = qd[a][j];
                point.accelerations[k] = qdd[a][j];
                continue;
            }
            worst = worst.max(pipeline.deviation(i, point.positions[k]));
            if !given_v {
                point.velocities[k] = pipeline.qd()[i - 1];
            }
            if !given_a {
                point.accelerations[k] = pipeline.qdd()[i - 1];
            }
        }
        if mode == FeedforwardMode::Gravity {
            q.clear();
            q.extend_from_slice(pipeline.q());
            pipeline.step_at(&q, &qa, &zeros, &zeros).map_err(closure)?;
        }
        point.effort = vec![0.0; n];
        for (a, &s) in slots.iter().enumerate() {
            point.effort[s] = pipeline.tau_c()[a];
        }
        let finite = point
            .velocities
            .iter()
            .chain(&point.accelerations)
            .chain(&point.effort)
            .all(|v| v.is_finite());
        if !finite {
            return Err(TrajectoryError::NonFiniteResult { point: j });
        }
    }
    pipeline.restart();
    Ok((out, worst))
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
    /// (nothing is allocated). Gravity compensation is solved at the very configuration
    /// `pipeline` closed, so both are on one assembly branch. Fails only for a τ_c that is not
    /// finite.
    pub(crate) fn update(&mut self, pipeline: &Pipeline, qa: &[f64]) -> Result<(), ClosureError> {
        let tau = match &mut self.gravity {
            None => pipeline.tau_c(),
            Some((p, zeros)) => {
                p.step_at(pipeline.q(), qa, zeros, zeros)?;
                p.tau_c()
            }
        };
        let data = &mut Arc::make_mut(&mut self.message).data;
        for (v, &a) in data.iter_mut().zip(&self.slots) {
            *v = tau[a];
        }
        Ok(())
    }

    /// Whether every value of the command is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.message.data.iter().all(|v| v.is_finite())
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

    fn five_link() -> Pipeline {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/five_link.urdf");
        Pipeline::from_urdf_file(urdf, &[]).unwrap()
    }

    fn point(q: &[f64], ns: i64) -> JointTrajectoryPoint {
        JointTrajectoryPoint {
            positions: q.to_vec(),
            time_from_start: super::super::messages::Duration::from_nanos(ns),
            ..Default::default()
        }
    }

    fn plan(names: &[&str], points: Vec<JointTrajectoryPoint>) -> JointTrajectory {
        JointTrajectory {
            joint_names: names.iter().map(|s| s.to_string()).collect(),
            points,
            ..Default::default()
        }
    }

    /// Every point against the library's own stream of the same states: τ_c of the motion, and
    /// at rest for `gravity`; a passive joint's velocity and acceleration from the loop in
    /// both modes; derivatives of a quadratic exact even with `sec` near 2³¹.
    #[test]
    fn efforts_velocities_and_accelerations_of_a_plan() {
        let names = ["joint2", "joint3", "joint1", "joint4"];
        let t0 = 2_000_000_000i64 * 1_000_000_000;
        let q = |t: f64| [1.2 + 0.3 * t * t, 0.3 - 0.2 * t, 0.4 + 0.1 * t];
        let times = [0.0, 0.1, 0.25, 0.3, 0.6];
        let points = times
            .iter()
            .map(|&t| {
                let [a, b, c] = q(t);
                point(&[a, 0.0, b, c], t0 + (t * 1e9).round() as i64)
            })
            .collect();
        let traj = plan(&names, points);
        for mode in [FeedforwardMode::InverseDynamics, FeedforwardMode::Gravity] {
            let (out, passive) = with_effort(&mut five_link(), mode, &traj).unwrap();
            assert!(passive > 0.5, "joint3 given at 0: far from the loop");
            let mut reference = five_link();
            for (k, p) in out.points.iter().enumerate() {
                let t = times[k];
                let [a, b, c] = q(t);
                let (qa, qda, qdda) = ([b, a, c], [-0.2, 0.6 * t, 0.1], [0.0, 0.6, 0.0]);
                assert!((p.velocities[0] - qda[1]).abs() < 1e-6, "{k}");
                assert!((p.accelerations[0] - qdda[1]).abs() < 1e-5, "{k}");
                reference.step(&qa, &qda, &qdda).unwrap();
                let (qd3, qdd3) = (reference.qd()[2], reference.qdd()[2]);
                if mode == FeedforwardMode::Gravity {
                    let q = reference.q().to_vec();
                    reference.step_at(&q, &qa, &[0.0; 3], &[0.0; 3]).unwrap();
                }
                let tau = reference.tau_c();
                for (name, want) in [("joint1", tau[0]), ("joint2", tau[1]), ("joint4", tau[2])] {
                    let s = names.iter().position(|n| *n == name).unwrap();
                    assert!(
                        (p.effort[s] - want).abs() < 1e-6 * (1.0 + want.abs()),
                        "{k}"
                    );
                }
                assert_eq!(p.effort[1], 0.0);
                assert!((p.velocities[1] - qd3).abs() < 1e-6, "{k}");
                assert!((p.accelerations[1] - qdd3).abs() < 1e-5, "{k}");
            }
        }
    }

    #[test]
    fn short_empty_and_bad_plans() {
        let names = ["joint1", "joint2", "joint4"];
        let mut p = five_link();
        let mode = FeedforwardMode::InverseDynamics;
        // A stop (no points) is answered as it is, whatever it names.
        let stop = plan(&["gripper"], vec![]);
        assert_eq!(with_effort(&mut p, mode, &stop).unwrap().0, stop);
        // One point: at rest; two: a straight line.
        let one = plan(&names, vec![point(&[0.1, 1.2, 0.3], 0)]);
        let out = with_effort(&mut p, mode, &one).unwrap().0;
        assert_eq!(out.points[0].velocities, vec![0.0; 3]);
        let two = plan(
            &names,
            vec![
                point(&[0.1, 1.2, 0.3], 0),
                point(&[0.2, 1.2, 0.3], 500_000_000),
            ],
        );
        let out = with_effort(&mut p, mode, &two).unwrap().0;
        assert!((out.points[1].velocities[0] - 0.2).abs() < 1e-12);
        assert_eq!(out.points[1].accelerations[0], 0.0);
        let err = |traj: &JointTrajectory| with_effort(&mut five_link(), mode, traj).unwrap_err();
        let mut bad = two.clone();
        bad.points[1].velocities = vec![1.0];
        assert!(matches!(
            err(&bad),
            TrajectoryError::Length {
                point: 1,
                field: "velocities",
                ..
            }
        ));
        let mut bad = two.clone();
        bad.points[1].time_from_start.nanosec = 1_000_000_000;
        assert!(matches!(
            err(&bad),
            TrajectoryError::BadTime { point: 1, .. }
        ));
        let mut bad = two.clone();
        bad.points[0].time_from_start.sec = -1;
        assert!(matches!(
            err(&bad),
            TrajectoryError::BadTime { point: 0, .. }
        ));
        let mut bad = two.clone();
        bad.points[1].time_from_start = bad.points[0].time_from_start;
        assert!(matches!(
            err(&bad),
            TrajectoryError::NotIncreasing { point: 1 }
        ));
        let long = plan(
            &names,
            (0..=MAX_POINTS as i64)
                .map(|k| point(&[0.1, 1.2, 0.3], k))
                .collect(),
        );
        assert!(matches!(err(&long), TrajectoryError::TooLong(_)));
    }
}
