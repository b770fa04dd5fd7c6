//! One JointState in, every output message's values out — no DDS here, so the node and the bag
//! tool run exactly the same code. Messages are preallocated and refilled in place.

use std::collections::HashMap;
use std::sync::Arc;

use super::estimator::{AccelerationSource, Estimator, Step};
use super::feedforward::{EffortCommand, FeedforwardMode};
use super::live_trajectory::LiveTrajectory;
use super::messages::{Header, JointState};
use super::residual::ResidualWindow;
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

/// Samples in the rolling residual RMS unless set otherwise (`residual_window`).
pub(crate) const RESIDUAL_WINDOW: usize = 1000;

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
    /// Measured efforts of the actuated joints given with the last two messages (NaN = not
    /// given), kept like `headers` so that the residual is of the sample published.
    efforts_given: [Vec<f64>; 2],
    /// The output messages, each behind an `Arc`: publishing hands DDS a clone of the pointer,
    /// not of the message (RustDDS serializes it and drops that handle before `publish`
    /// returns), so the next sample's `Arc::make_mut` writes in place without allocating.
    pub(crate) torques: Arc<JointState>,
    pub(crate) tree: Arc<JointState>,
    /// `~/residual`: measured effort − τ_c of the last published sample, when its message
    /// had a finite effort for every actuated joint (`residual_ready`).
    pub(crate) residual: Arc<JointState>,
    pub(crate) residual_ready: bool,
    /// The residuals of the last published samples that had them.
    pub(crate) residuals: ResidualWindow,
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
            efforts_given: [vec![f64::NAN; na], vec![f64::NAN; na]],
            residual: Arc::new(torques.clone()),
            residual_ready: false,
            residuals: ResidualWindow::new(na, RESIDUAL_WINDOW),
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

    /// `~/residual` of the last published sample, when its message had a finite effort for
    /// every actuated joint.
    pub fn residual(&self) -> Option<&Arc<JointState>> {
        self.residual_ready.then_some(&self.residual)
    }

    /// Makes the rolling residual window `len` samples long, empty (allocates, once).
    pub fn set_residual_window(&mut self, len: usize) {
        self.residuals = ResidualWindow::new(self.torques.name.len(), len);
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
        self.residual_ready = false;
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
            self.efforts_given.swap(0, 1);
        }
        for (a, &i) in actuated.iter().enumerate() {
            self.efforts_given[0][a] = msg.effort.get(self.found[i]).copied().unwrap_or(f64::NAN);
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
        // A non-finite effort (or none) gives no residual, and so never reaches the RMS.
        self.residual_ready = self.efforts_given[lag].iter().all(|v| v.is_finite());
        let header = &self.headers[lag];
        for m in std::iter::once(&mut self.torques)
            .chain(std::iter::once(&mut self.tree))
            .chain(self.residual_ready.then_some(&mut self.residual))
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
        if self.residual_ready {
            let r = Arc::make_mut(&mut self.residual);
            r.position.copy_from_slice(&e.q);
            r.velocity.copy_from_slice(&e.qd);
            for ((r, measured), tau) in r
                .effort
                .iter_mut()
                .zip(&self.efforts_given[lag])
                .zip(p.tau_c())
            {
                *r = measured - tau;
            }
            // Huge finite efforts can still overflow the difference: no residual then.
            if r.effort.iter().all(|v| v.is_finite()) {
                self.residuals.push(&r.effort);
            } else {
                self.residual_ready = false;
            }
        }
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

    /// Efforts that differ per message, some missing or not finite, a sample from the future
    /// among them: each residual is the published sample's own measured effort − its τ_c (the
    /// central difference's lag included), a message without finite efforts publishes torques
    /// but no residual, and the rolling RMS is that of the last residuals.
    /// A sample stamped from the future, then one too close to the last good sample (refused),
    /// then the stream going on: every published sample keeps its own stamp, positions and
    /// measured efforts.
    #[test]
    fn a_refused_sample_after_a_future_one_keeps_the_pairing() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/five_link.urdf");
        for source in [AccelerationSource::Backward, AccelerationSource::Central] {
            let pipeline = Pipeline::from_urdf_file(urdf, &[]).unwrap();
            let mut p = Processor::new(pipeline, source);
            let at = |k: i64| 1_000_000_000 + k * 1_000_000;
            let make = |t_ns: i64, k: i64| {
                let x = 1e-3 * k as f64;
                let mut m = message(t_ns, [0.2 - x, 1.3 + x, 0.2 + 2.0 * x]);
                m.effort = vec![k as f64, 2.0 * k as f64, -(k as f64)];
                m
            };
            let mut sent = Vec::new();
            let stream = (0..10)
                .map(|k| (at(k), k))
                .chain([(at(500), 500), (at(9) + 5_000, 900)])
                .chain((10..16).map(|k| (at(k), k)));
            for (t_ns, k) in stream {
                let m = make(t_ns, k);
                let outcome = p.process(&m);
                if k == 900 {
                    assert_eq!(outcome, Err(Reject::StampTooClose), "{source:?}");
                    continue;
                }
                sent.push(m);
                if outcome != Ok(Outcome::Published) {
                    continue;
                }
                let t = p.torques();
                let given = sent
                    .iter()
                    .find(|m| m.header.stamp == t.header.stamp)
                    .unwrap();
                assert_eq!(t.position, given.position, "{source:?} at {:?}", t.header);
                let r = p.residual().expect("every message has efforts");
                let want: Vec<f64> = given
                    .effort
                    .iter()
                    .zip(&t.effort)
                    .map(|(m, t)| m - t)
                    .collect();
                assert_eq!(r.effort, want, "{source:?}");
            }
        }
    }

    #[test]
    fn the_residual_is_of_the_sample_published() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/five_link.urdf");
        // Not the actuated joints' order (joint1, joint2, joint4).
        let names = ["joint4", "joint1", "joint2"];
        let window = 4;
        for source in [AccelerationSource::Backward, AccelerationSource::Central] {
            let pipeline = Pipeline::from_urdf_file(urdf, &["link2/mass"]).unwrap();
            let mut p = Processor::new(pipeline, source);
            p.set_residual_window(window);
            let at = |k: i64| 1_000_000_000 + k * 1_000_000;
            let send = |k: i64| {
                let x = 1e-3 * k as f64;
                let mut m = message(at(k), [0.2 - x, 0.3 + x, 1.2 + 2.0 * x]);
                m.name = names.iter().map(|n| n.to_string()).collect();
                m.effort = match k % 6 {
                    1 => vec![],
                    4 => vec![1.0, f64::NAN, 2.0],
                    5 => vec![1.0, 2.0, f64::INFINITY],
                    _ => vec![0.5 * k as f64, -3.0 + 0.25 * k as f64, 7.0 + (k * k) as f64],
                };
                m
            };
            let mut sent: Vec<JointState> = Vec::new();
            let mut residuals: Vec<Vec<f64>> = Vec::new();
            let mut published = 0;
            for k in (0..40).chain([500]).chain(40..60) {
                let m = send(k);
                let outcome = p.process(&m).unwrap();
                sent.push(m);
                if outcome != Outcome::Published {
                    assert!(p.residual().is_none());
                    continue;
                }
                published += 1;
                let t = p.torques();
                let given = sent
                    .iter()
                    .find(|m| m.header.stamp == t.header.stamp)
                    .unwrap();
                let measured: Vec<f64> = t
                    .name
                    .iter()
                    .map(|n| {
                        let k = given.name.iter().position(|g| g == n).unwrap();
                        given.effort.get(k).copied().unwrap_or(f64::NAN)
                    })
                    .collect();
                if !measured.iter().all(|v| v.is_finite()) {
                    assert!(p.residual().is_none(), "{source:?} at {:?}", t.header);
                    continue;
                }
                let r = p.residual().expect("a residual");
                assert_eq!(r.header, t.header);
                assert_eq!(r.name, t.name);
                assert_eq!(r.position, t.position);
                assert_eq!(r.velocity, t.velocity);
                let want: Vec<f64> = measured.iter().zip(&t.effort).map(|(m, t)| m - t).collect();
                assert_eq!(r.effort, want, "{source:?} at {:?}", t.header);
                residuals.push(want);
                let last = &residuals[residuals.len().saturating_sub(window)..];
                assert_eq!(p.residuals.filled(), last.len());
                for a in 0..3 {
                    let ms = last.iter().map(|r| r[a] * r[a]).sum::<f64>() / last.len() as f64;
                    let rms = p.residuals.rms(a).unwrap();
                    assert!((rms - ms.sqrt()).abs() <= 1e-14 * ms.sqrt(), "{source:?}");
                }
            }
            // Messages 2 to 59 are published (without velocities, two prime either
            // difference), the one from the future is not; those with k % 6 in {0, 2, 3}
            // have finite efforts.
            assert_eq!(published, 58, "{source:?}");
            assert_eq!(residuals.len(), 29, "{source:?}");
        }
    }
}
