//! One JointState in, every output message's values out — no DDS here, so the node and the bag
//! tool run exactly the same code. Messages are preallocated and refilled in place.

use std::collections::HashMap;
use std::sync::Arc;

use super::estimator::{AccelerationSource, Estimator, Step};
use super::feedforward::{EffortCommand, FeedforwardMode};
use super::live_trajectory::LiveTrajectory;
use super::messages::{Header, JointState};
use crate::closure::ClosureError;
use crate::model::ParamId;
use crate::pipeline::Pipeline;
use crate::sensitivity::UnusableParameter;

/// Why an input message produced nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reject {
    LengthMismatch,
    DuplicateJoint,
    MissingJoint,
    NonFinite,
    NonIncreasingStamp,
    StampTooClose,
    LoopNotClosed,
    NonFiniteResult,
    /// From a second publisher while the one followed is alive (the node only; see
    /// `node/source.rs`).
    OtherPublisher,
}

impl Reject {
    pub const ALL: [Reject; 9] = [
        Reject::LengthMismatch,
        Reject::DuplicateJoint,
        Reject::MissingJoint,
        Reject::NonFinite,
        Reject::NonIncreasingStamp,
        Reject::StampTooClose,
        Reject::LoopNotClosed,
        Reject::NonFiniteResult,
        Reject::OtherPublisher,
    ];

    /// The key used in logs and on `/diagnostics` (`rejected_<key>`).
    pub fn key(&self) -> &'static str {
        match self {
            Reject::LengthMismatch => "length_mismatch",
            Reject::DuplicateJoint => "duplicate_joint",
            Reject::MissingJoint => "missing_joint",
            Reject::NonFinite => "non_finite",
            Reject::NonIncreasingStamp => "non_increasing_stamp",
            Reject::StampTooClose => "stamp_too_close",
            Reject::LoopNotClosed => "loop_not_closed",
            Reject::NonFiniteResult => "non_finite_result",
            Reject::OtherPublisher => "other_publisher",
        }
    }

    pub(crate) fn index(&self) -> usize {
        Reject::ALL.iter().position(|r| r == self).expect("listed")
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Published,
    Primed,
}

/// A passive joint given in the input further than this from the loop solution is reported.
pub(crate) const PASSIVE_TOLERANCE: f64 = 1e-3;

pub struct Processor {
    pub(crate) pipeline: Pipeline,
    pub(crate) estimator: Estimator,
    /// Tree index of every tree joint, by name.
    slot: HashMap<String, usize>,
    /// Per tree joint: its index in the current message, or `usize::MAX`.
    found: Vec<usize>,
    qa: Vec<f64>,
    qda: Vec<f64>,
    /// Passive positions given with the last two messages (tree order, NaN = not given).
    passive_given: [Vec<f64>; 2],
    headers: [Header; 2],
    /// The output messages, each behind an `Arc`: publishing hands DDS a clone of the pointer,
    /// not of the message (RustDDS serializes it and drops that handle before `publish`
    /// returns), so the next sample's `Arc::make_mut` writes in place without allocating.
    pub(crate) torques: Arc<JointState>,
    pub(crate) tree: Arc<JointState>,
    /// One message per sensitivity parameter, in `pipeline.parameters()` order.
    pub(crate) sensitivity: Vec<Arc<JointState>>,
    /// Largest distance of a given passive position from the solution, last published sample.
    pub(crate) passive_deviation: f64,
    /// The reason of the last [`Reject::LoopNotClosed`].
    pub(crate) last_error: Option<ClosureError>,
    /// Live trajectory sensitivity, when enabled.
    pub(crate) trajectory: Option<LiveTrajectory>,
    /// Whether the last published sample also has σ in `trajectory.messages`.
    pub(crate) trajectory_ready: bool,
    restarts_seen: u64,
    /// Whether the last message restarted the stream (a gap, a jump back in time).
    restarted: bool,
    /// The effort command of every published sample, when one is configured.
    pub(crate) command: Option<EffortCommand>,
    /// What the feedforward outputs (trajectories, the effort command) compute.
    pub(crate) feedforward: FeedforwardMode,
    /// Solves planned trajectories, apart from the joint-state stream (the node's).
    #[cfg_attr(not(feature = "ros"), allow(dead_code))]
    planned: Pipeline,
}

impl Processor {
    pub fn new(pipeline: Pipeline, source: AccelerationSource) -> Self {
        let m = pipeline.model();
        let n = m.n();
        let na = m.n_actuated();
        let actuated: Vec<String> = m.actuated_names();
        let slot = (1..=n)
            .map(|i| (m.joint_names()[i - 1].clone(), i))
            .collect();
        let torques = JointState {
            name: actuated.clone(),
            position: vec![0.0; na],
            velocity: vec![0.0; na],
            effort: vec![0.0; na],
            ..Default::default()
        };
        let tree = JointState {
            name: m.joint_names().to_vec(),
            position: vec![0.0; n],
            velocity: vec![0.0; n],
            effort: vec![0.0; n],
            ..Default::default()
        };
        let mut p = Processor {
            estimator: Estimator::new(na, source),
            slot,
            found: vec![usize::MAX; n + 1],
            qa: vec![0.0; na],
            qda: vec![0.0; na],
            passive_given: [vec![f64::NAN; n], vec![f64::NAN; n]],
            headers: [Header::default(), Header::default()],
            torques: Arc::new(torques),
            tree: Arc::new(tree),
            sensitivity: Vec::new(),
            passive_deviation: 0.0,
            last_error: None,
            trajectory: None,
            trajectory_ready: false,
            restarts_seen: 0,
            restarted: false,
            command: None,
            feedforward: FeedforwardMode::InverseDynamics,
            planned: pipeline.without_sensitivity(),
            pipeline,
        };
        p.size_sensitivity();
        p
    }

    /// `~/torques` of the last published sample.
    pub fn torques(&self) -> &Arc<JointState> {
        &self.torques
    }

    /// The effort command of the last published sample, when one is set
    /// ([`Processor::set_feedforward`]).
    pub fn effort_command(&self) -> Option<&Arc<super::messages::Float64MultiArray>> {
        self.command.as_ref().map(|c| &c.message)
    }

    /// `~/tree_joint_states` of the last published sample.
    pub fn tree_joint_states(&self) -> &Arc<JointState> {
        &self.tree
    }

    /// `~/torque_sensitivity/...` of the last published sample, one per parameter.
    pub fn torque_sensitivity(&self) -> &[Arc<JointState>] {
        &self.sensitivity
    }

    /// `~/trajectory_sensitivity/...` of the last published sample, when σ was published with
    /// it.
    pub fn trajectory_sensitivity(&self) -> Option<&[Arc<JointState>]> {
        self.trajectory
            .as_ref()
            .filter(|_| self.trajectory_ready)
            .map(|t| &t.messages[..])
    }

    /// Whether the last message restarted the stream (it only primed the estimator again).
    pub(crate) fn restarted(&self) -> bool {
        self.restarted
    }

    /// Whether the last message showed the one before it to be stamped from the future (that
    /// one was dropped, and the stream before it goes on).
    pub(crate) fn dropped_outlier(&self) -> bool {
        self.estimator.dropped_outlier
    }

    /// Samples for which the live trajectory sensitivity published nothing (a singular D_c).
    pub fn trajectory_suspended_samples(&self) -> u64 {
        self.trajectory.as_ref().map_or(0, |t| t.suspended_samples)
    }

    fn size_sensitivity(&mut self) {
        let na = self.torques.name.len();
        let template = JointState {
            name: self.torques.name.clone(),
            effort: vec![0.0; na],
            ..Default::default()
        };
        self.sensitivity = (0..self.pipeline.parameters().len())
            .map(|_| Arc::new(template.clone()))
            .collect();
    }

    /// Sends τ_c of every published sample to an effort controller whose joints are `joints`
    /// (empty: the actuated joints in URDF order) when `on`; sets what the feedforward outputs
    /// compute. `joints` is checked either way.
    pub fn set_feedforward(
        &mut self,
        joints: &[String],
        on: bool,
        mode: FeedforwardMode,
    ) -> Result<(), String> {
        let command = EffortCommand::new(&self.pipeline, joints, mode)?;
        self.command = on.then_some(command);
        self.feedforward = mode;
        Ok(())
    }

    /// `traj` with the efforts of its points, and the largest distance of a given passive
    /// position from the loop's solution (see `feedforward::with_effort`).
    #[cfg(feature = "ros")]
    pub(crate) fn trajectory_with_effort(
        &mut self,
        traj: &super::messages::JointTrajectory,
    ) -> Result<(super::messages::JointTrajectory, f64), super::feedforward::TrajectoryError> {
        super::feedforward::with_effort(&mut self.planned, self.feedforward, traj)
    }

    /// Changes the torque-sensitivity parameters (at run time: allocates, once).
    pub fn set_parameters(&mut self, params: &[ParamId]) -> Result<(), UnusableParameter> {
        self.pipeline.set_parameters(params)?;
        self.size_sensitivity();
        if self.trajectory.is_some() {
            self.set_trajectory_sensitivity(true)?;
        }
        Ok(())
    }

    /// Turns the live trajectory sensitivity on (from zero at the next sample) or off.
    pub fn set_trajectory_sensitivity(&mut self, on: bool) -> Result<(), UnusableParameter> {
        self.trajectory = if on {
            Some(LiveTrajectory::new(&self.pipeline, &self.torques.name)?)
        } else {
            None
        };
        Ok(())
    }

    #[cfg(feature = "ros")]
    pub(crate) fn set_acceleration_source(&mut self, source: AccelerationSource) {
        self.estimator.source = source;
        self.estimator.reset();
    }

    /// Forgets the stream (the next sample primes the estimator again).
    pub fn restart(&mut self) {
        self.estimator.reset();
        self.pipeline.restart();
        if let Some(t) = self.trajectory.as_mut() {
            t.restart();
        }
    }

    pub fn process(&mut self, msg: &JointState) -> Result<Outcome, Reject> {
        self.trajectory_ready = false;
        self.restarted = false;
        let n_names = msg.name.len();
        if msg.position.len() != n_names
            || !(msg.velocity.is_empty() || msg.velocity.len() == n_names)
            || !(msg.effort.is_empty() || msg.effort.len() == n_names)
        {
            return Err(Reject::LengthMismatch);
        }
        self.found.fill(usize::MAX);
        for (k, name) in msg.name.iter().enumerate() {
            if let Some(&i) = self.slot.get(name.as_str()) {
                if self.found[i] != usize::MAX {
                    return Err(Reject::DuplicateJoint);
                }
                if !msg.position[k].is_finite()
                    || msg.velocity.get(k).is_some_and(|v| !v.is_finite())
                {
                    return Err(Reject::NonFinite);
                }
                self.found[i] = k;
            }
        }
        let has_qd = !msg.velocity.is_empty();
        let actuated = self.pipeline.model().actuated();
        for (a, &i) in actuated.iter().enumerate() {
            let k = self.found[i];
            if k == usize::MAX {
                return Err(Reject::MissingJoint);
            }
            self.qa[a] = msg.position[k];
            self.qda[a] = if has_qd { msg.velocity[k] } else { 0.0 };
        }
        let t = msg.header.stamp.seconds();
        let before = self.estimator.restarts;
        let step = self
            .estimator
            .push(t, &self.qa, if has_qd { Some(&self.qda) } else { None });
        self.restarted = self.estimator.restarts != before;
        match step {
            Step::NotIncreasing => return Err(Reject::NonIncreasingStamp),
            Step::TooClose => return Err(Reject::StampTooClose),
            _ => {}
        }
        // Keep the header and passive positions of this sample for a lagged publication; they
        // replace those of a sample the estimator just dropped as stamped from the future.
        if !self.estimator.dropped_outlier {
            self.headers.swap(0, 1);
            self.passive_given.swap(0, 1);
        }
        self.headers[0].stamp = msg.header.stamp;
        self.headers[0].frame_id.clone_from(&msg.header.frame_id);
        for i in 1..self.found.len() {
            let k = self.found[i];
            self.passive_given[0][i - 1] = if k == usize::MAX || actuated.contains(&i) {
                f64::NAN
            } else {
                msg.position[k]
            };
        }
        let Step::Ready { lag } = step else {
            return Ok(Outcome::Primed);
        };

        let e = &self.estimator;
        if let Err(err) = self.pipeline.step(&e.q, &e.qd, &e.qdd) {
            self.last_error = Some(err);
            // The next sample must not be predicted from a state that did not close.
            self.pipeline.restart();
            return Err(Reject::LoopNotClosed);
        }
        let p = &self.pipeline;
        let finite = p
            .tau_c()
            .iter()
            .chain(p.tau_tree())
            .chain(p.q())
            .chain(p.qd())
            .all(|v| v.is_finite())
            && p.eta().iter().all(|v| v.is_finite());
        if !finite {
            return Err(Reject::NonFiniteResult);
        }
        if let Some(c) = self.command.as_mut() {
            if let Err(err) = c.update(p, &e.q) {
                self.last_error = Some(err);
                return Err(Reject::LoopNotClosed);
            }
            if !c.is_finite() {
                return Err(Reject::NonFiniteResult);
            }
        }
        let header = &self.headers[lag];
        for m in std::iter::once(&mut self.torques)
            .chain(std::iter::once(&mut self.tree))
            .chain(self.sensitivity.iter_mut())
        {
            let m = Arc::make_mut(m);
            m.header.stamp = header.stamp;
            m.header.frame_id.clone_from(&header.frame_id);
        }
        let torques = Arc::make_mut(&mut self.torques);
        torques.position.copy_from_slice(&e.q);
        torques.velocity.copy_from_slice(&e.qd);
        torques.effort.copy_from_slice(p.tau_c());
        let tree = Arc::make_mut(&mut self.tree);
        tree.position.copy_from_slice(p.q());
        tree.velocity.copy_from_slice(p.qd());
        tree.effort.copy_from_slice(p.tau_tree());
        for (k, m) in self.sensitivity.iter_mut().enumerate() {
            for (a, v) in Arc::make_mut(m).effort.iter_mut().enumerate() {
                *v = p.eta()[(a, k)];
            }
        }
        self.passive_deviation = 0.0;
        for (i, &given) in self.passive_given[lag].iter().enumerate() {
            if given.is_finite() {
                self.passive_deviation = self.passive_deviation.max(p.deviation(i + 1, given));
            }
        }
        if let Some(t) = self.trajectory.as_mut() {
            // σ restarts from zero with the stream.
            if self.estimator.restarts != self.restarts_seen {
                t.restart();
            }
            self.trajectory_ready = t.step(&self.headers[lag], &e.q, &e.qd, &e.qdd);
        }
        self.restarts_seen = self.estimator.restarts;
        Ok(Outcome::Published)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::messages::Time;

    fn message(t_ns: i64, q: [f64; 3]) -> JointState {
        JointState {
            header: Header {
                stamp: Time::from_nanos(t_ns),
                frame_id: "base".into(),
            },
            name: vec!["joint1".into(), "joint2".into(), "joint4".into()],
            position: q.to_vec(),
            velocity: vec![],
            effort: vec![],
        }
    }

    /// A sample stamped 0.5 s ahead: dropped when the next one continues the stream, which
    /// goes on with the right stamps on every output (the central difference's lag included).
    #[test]
    fn a_sample_from_the_future_leaves_the_stream_whole() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/five_link.urdf");
        for source in [AccelerationSource::Backward, AccelerationSource::Central] {
            let pipeline = Pipeline::from_urdf_file(urdf, &["link2/mass"]).unwrap();
            let mut p = Processor::new(pipeline, source);
            let q = |k: i64| [0.3, 1.2 + 1e-3 * k as f64, 0.2];
            let at = |k: i64| 1_000_000_000 + k * 1_000_000;
            for k in 0..10 {
                p.process(&message(at(k), q(k))).unwrap();
            }
            assert_eq!(
                p.process(&message(at(500), [0.0, 0.0, 0.0])),
                Ok(Outcome::Primed)
            );
            let lag = if source == AccelerationSource::Central {
                1
            } else {
                0
            };
            for k in 10..20 {
                assert_eq!(p.process(&message(at(k), q(k))), Ok(Outcome::Published));
                assert_eq!(p.dropped_outlier(), k == 10);
                // The sample published is k − lag, with its own stamp and position.
                let out = p.torques();
                assert_eq!(
                    out.header.stamp,
                    Time::from_nanos(at(k - lag)),
                    "{source:?}"
                );
                assert!(
                    (out.position[1] - q(k - lag)[1]).abs() < 1e-15,
                    "{source:?}"
                );
            }
        }
    }
}
