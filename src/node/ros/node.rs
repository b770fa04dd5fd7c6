//! The running node: its state, and one handler per event.

use ros2_client::dds::{Publisher, Subscription};
use ros2_client::{Gid, MessageTypeName, Name, Node as RosNode, QosProfile};

use super::lifecycle::{Lifecycle, Request};
use super::liveness::Liveness;
use super::load::{self, LOAD_LIMIT, Loaded, Source};
use super::log::Logger;
use super::outputs::{JOINT_TRAJECTORY, Outputs};
use super::parameters::{Accepted, SharedRef};
use super::qos::qos;
use crate::closure::WARN_CONDITION;
use crate::node::args::LogLevel;
use crate::node::lifecycle;
use crate::node::messages::{DiagnosticArray, JointState, JointTrajectory, StringMsg, Time};
use crate::node::names::Names;
use crate::node::processor::{Outcome, PASSIVE_TOLERANCE, Processor, Reject};
use crate::node::settings::Settings;
use crate::node::source::{Admit, SILENCE, Source as Publishers};
use crate::node::stats::Stats;

pub(super) struct Node {
    pub ros: RosNode,
    pub names: Names,
    pub log: Logger,
    /// The settings the running robot and outputs follow.
    pub settings: Settings,
    pub robot: Option<Processor>,
    pub stats: Stats,
    /// The publishers, while the node is configured.
    pub outputs: Option<Outputs>,
    pub outputs_qos: QosProfile,
    /// `joint_states` and `~/trajectory`, while the node is active.
    pub joint_states: Option<Subscription<JointState>>,
    pub joint_states_qos: QosProfile,
    pub trajectories: Option<Subscription<JointTrajectory>>,
    /// The lifecycle services of a managed node.
    pub lifecycle: Option<Lifecycle>,
    pub diagnostics: Publisher<DiagnosticArray>,
    /// The `robot_description` topic, subscribed while no robot is configured by parameters.
    pub robot_description: Option<Subscription<StringMsg>>,
    pub robot_description_topic: String,
    pub shared: SharedRef,
    pub use_sim_time: bool,
    /// Where robots loaded off the event loop (from the `robot_description` topic) arrive.
    pub loaded: smol::channel::Sender<Loaded>,
    /// Counts cleanups: a robot asked for before the last one is not installed.
    pub configuration: u64,
    pub liveness: Liveness,
    /// The publisher of `joint_states` being followed.
    pub source: Publishers<Gid>,
}

impl Node {
    pub fn on_joint_state(&mut self, msg: &JointState, publisher: Gid) {
        let started = std::time::Instant::now();
        match self.source.admit(publisher, started) {
            Admit::Followed => {}
            Admit::Switched => {
                if let Some(proc) = self.robot.as_mut() {
                    proc.restart();
                }
                self.stats.restarts += 1;
                let msg = format!(
                    "following joint states from publisher {publisher:?}: the one followed before has been silent for {} s (a new stream)",
                    SILENCE.as_secs_f64()
                );
                self.log.log(Some(&self.ros), LogLevel::Info, &msg);
            }
            Admit::Other => {
                let r = Reject::OtherPublisher;
                self.stats.received += 1;
                self.stats.rejected[r.index()] += 1;
                self.log.warn_throttled(
                    Some(&self.ros),
                    r.key(),
                    &format!(
                        "rejected a joint state (stamp {:.6}) from a second publisher, {publisher:?}: the node follows one publisher at a time, and another once the followed one has been silent for {} s ({} so far)",
                        msg.header.stamp.seconds(),
                        SILENCE.as_secs_f64(),
                        self.stats.rejected[r.index()]
                    ),
                );
                return;
            }
        }
        let Some(proc) = self.robot.as_mut() else {
            self.stats.received += 1;
            self.stats.rejected_no_model += 1;
            self.log.warn_throttled(
                Some(&self.ros),
                "no_model",
                "joint state ignored: no robot model loaded yet",
            );
            return;
        };
        let result = proc.process(msg);
        self.stats.count(&result, proc, started.elapsed());
        match result {
            Ok(Outcome::Primed) => {}
            Ok(Outcome::Published) => {
                if let Some(o) = &self.outputs {
                    o.publish(&self.ros, proc, self.settings.publish_tree_joint_states);
                }
                if let Some(why) = proc.trajectory.as_ref().and_then(|t| t.suspended.as_ref()) {
                    self.log.warn_throttled(
                        Some(&self.ros),
                        "trajectory",
                        &format!(
                            "trajectory sensitivity suspended, nothing published for it: {why}"
                        ),
                    );
                }
                let condition = proc.pipeline.loop_condition();
                if condition > WARN_CONDITION {
                    self.log.warn_throttled(
                        Some(&self.ros),
                        "near_singular",
                        &format!(
                            "near a singular loop configuration (stamp {:.6}): loop condition {condition:.3e} above {WARN_CONDITION:e}, τ_c carries a relative error of about {:.0e} ({} samples so far)",
                            msg.header.stamp.seconds(),
                            condition * condition * 1e-16,
                            self.stats.near_singular
                        ),
                    );
                }
                if proc.passive_deviation > PASSIVE_TOLERANCE {
                    self.log.warn_throttled(
                        Some(&self.ros),
                        "passive",
                        &format!(
                            "given passive joint positions are {:.3e} from the loop solution (tolerance {PASSIVE_TOLERANCE:e})",
                            proc.passive_deviation
                        ),
                    );
                }
            }
            Err(r) => {
                let why = match (&proc.last_error, r) {
                    (Some(e), Reject::LoopNotClosed) => format!(": {e}"),
                    _ => String::new(),
                };
                self.log.warn_throttled(
                    Some(&self.ros),
                    r.key(),
                    &format!(
                        "rejected a joint state (stamp {:.6}): {}{why} ({} so far)",
                        msg.header.stamp.seconds(),
                        r.key(),
                        self.stats.rejected[r.index()]
                    ),
                );
            }
        }
    }

    /// A planned trajectory: answered on `~/trajectory_with_effort` with its efforts, or
    /// refused whole with the reason.
    pub fn on_trajectory(&mut self, msg: &JointTrajectory) {
        let result = match self.robot.as_mut() {
            Some(p) => p.trajectory_with_effort(msg).map_err(|e| e.to_string()),
            None => Err("no robot model loaded yet".to_string()),
        };
        match result {
            Ok((out, passive)) => {
                self.stats.trajectories_answered += 1;
                if let Some(o) = &self.outputs {
                    let _ = o.trajectory_with_effort.publish(out);
                }
                if passive > PASSIVE_TOLERANCE {
                    let msg = format!(
                        "a trajectory's passive joint positions are up to {passive:.3e} from the loop's solution (tolerance {PASSIVE_TOLERANCE:e}); answered with them as given"
                    );
                    self.log.log(Some(&self.ros), LogLevel::Warn, &msg);
                }
            }
            Err(why) => {
                self.stats.trajectories_refused += 1;
                let msg = format!(
                    "refused a trajectory of {} points (stamp {:.6}): {why}",
                    msg.points.len(),
                    msg.header.stamp.seconds()
                );
                self.log.log(Some(&self.ros), LogLevel::Warn, &msg);
                self.stats.trajectory_refusal = why;
            }
        }
    }

    /// A request to a lifecycle service: a query is answered; a change of state runs the
    /// transition (its steps on `~/transition_event`) and answers whether it succeeded.
    pub fn on_lifecycle(&mut self, request: Request) {
        let Some(lc) = self.lifecycle.as_ref() else {
            return;
        };
        let Request::ChangeState(id, asked) = request else {
            if let Err(e) = lc.answer_query(&request) {
                self.log.log(Some(&self.ros), LogLevel::Error, &e);
            }
            return;
        };
        let from = lc.state;
        let step = match lifecycle::find(from, &asked) {
            Ok(step) => step,
            Err(why) => {
                let msg = format!("change_state refused: {why}");
                self.log.log(Some(&self.ros), LogLevel::Warn, &msg);
                if let Err(e) = lc.answer_change(id, false) {
                    self.log.log(Some(&self.ros), LogLevel::Error, &e);
                }
                return;
            }
        };
        let intermediate = lifecycle::state(step.intermediate);
        let now = self.now().nanos().max(0) as u64;
        lc.event(now, step.transition(), from.state(), intermediate.clone());
        use lifecycle::Request as R;
        let result = match step.request {
            R::Configure => self
                .configure_from_settings()
                .inspect_err(|_| self.cleanup()),
            R::Activate => self.activate().inspect_err(|_| self.deactivate()),
            R::Deactivate => {
                self.deactivate();
                Ok(())
            }
            R::Cleanup | R::Shutdown => {
                self.cleanup();
                Ok(())
            }
        };
        let (done, goal) = step.outcome(result.is_ok());
        let to = if result.is_ok() {
            step.success
        } else {
            step.failure
        };
        let msg = match &result {
            Ok(()) => format!("{}: {} → {}", step.label(), from.label(), to.label()),
            Err(e) => format!("{} failed, {}: {e}", step.label(), to.label()),
        };
        let level = if result.is_ok() {
            LogLevel::Info
        } else {
            LogLevel::Error
        };
        self.log.log(Some(&self.ros), level, &msg);
        let now = self.now().nanos().max(0) as u64;
        if let Some(lc) = self.lifecycle.as_mut() {
            lc.state = to;
            self.stats.lifecycle_state = Some(to.label());
            lc.event(now, done, intermediate, goal);
            if let Err(e) = lc.answer_change(id, result.is_ok()) {
                self.log.log(Some(&self.ros), LogLevel::Error, &e);
            }
        }
    }

    /// Configures the node for the robot its settings name (loaded within the load limit).
    fn configure_from_settings(&mut self) -> Result<(), String> {
        let robot = load::within(Source::Settings, self.settings.clone(), LOAD_LIMIT)
            .map_err(|e| e.to_string())?;
        self.configure(robot)
    }

    /// Configured: the publishers, and `robot` — or, for none, the `robot_description` topic
    /// to wait for one on.
    pub fn configure(&mut self, robot: Option<Processor>) -> Result<(), String> {
        self.outputs = Some(Outputs::new(
            &mut self.ros,
            &self.names,
            self.outputs_qos.clone(),
        )?);
        if let Ok(mut s) = self.shared.lock() {
            s.description = robot.as_ref().map(|p| p.pipeline.description().clone());
        }
        match robot {
            Some(p) => {
                let msg = format!(
                    "robot '{}' loaded from {}: {} actuated joints; publishing {}/torques",
                    p.pipeline.description().name(),
                    p.pipeline.description().source(),
                    p.torques().name.len(),
                    self.names.fully_qualified(),
                );
                self.install(Some(p));
                self.log.log(Some(&self.ros), LogLevel::Info, &msg);
            }
            None => {
                self.subscribe_robot_description()?;
                let msg = format!(
                    "no urdf_path or robot_description: waiting for the robot on {}",
                    self.robot_description_topic
                );
                self.log.log(Some(&self.ros), LogLevel::Info, &msg);
            }
        }
        Ok(())
    }

    /// Active: subscribed to `joint_states` and `~/trajectory`.
    pub fn activate(&mut self) -> Result<(), String> {
        let js = self.names.resolve("joint_states")?;
        let q = self.joint_states_qos.clone();
        let joint_states = self.subscription(&js, ("sensor_msgs", "JointState"), &q)?;
        let tr = self.names.resolve("~/trajectory")?;
        let trajectories = self.subscription(&tr, JOINT_TRAJECTORY, &qos(true, 10, false))?;
        self.joint_states = Some(joint_states);
        self.trajectories = Some(trajectories);
        let msg = format!("subscribed to {js} and {tr}");
        self.log.log(Some(&self.ros), LogLevel::Info, &msg);
        Ok(())
    }

    /// Inactive: no subscriptions; the next joint state starts a new stream.
    pub fn deactivate(&mut self) {
        self.joint_states = None;
        self.trajectories = None;
        if let Some(p) = self.robot.as_mut() {
            p.restart();
        }
        self.source = Default::default();
    }

    /// Unconfigured: no robot, no publishers, no subscriptions.
    pub fn cleanup(&mut self) {
        self.deactivate();
        self.configuration += 1;
        self.robot = None;
        self.outputs = None;
        self.robot_description = None;
        if let Ok(mut s) = self.shared.lock() {
            s.description = None;
        }
    }

    /// The node's time: `/clock` with `use_sim_time`, else the wall clock.
    fn now(&self) -> Time {
        if self.use_sim_time {
            Time::from_nanos(self.ros.time_now().to_nanos())
        } else {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            Time::from_nanos(now.as_nanos() as i64)
        }
    }

    fn configured(&self) -> bool {
        self.outputs.is_some()
    }

    /// A robot description on the topic: loaded and checked off the event loop (the running
    /// robot stays meanwhile); [`Node::on_robot_loaded`] gets the result.
    pub fn on_robot_description(&mut self, msg: &StringMsg) {
        let name = format!("{} (topic)", self.robot_description_topic);
        let source = Source::Text(msg.data.clone(), name);
        load::in_background(
            source,
            self.settings.clone(),
            LOAD_LIMIT,
            self.loaded.clone(),
            self.configuration,
        );
    }

    pub fn on_robot_loaded(&mut self, (configuration, built): Loaded) {
        let topic = &self.robot_description_topic;
        if !self.configured() || configuration != self.configuration {
            return;
        }
        match built {
            Ok(None) => {}
            Ok(Some(p)) => {
                let name = p.pipeline.description().name().to_string();
                if let Ok(mut s) = self.shared.lock() {
                    s.description = Some(p.pipeline.description().clone());
                }
                self.install(Some(p));
                let msg = format!(
                    "robot '{name}' loaded from {}",
                    self.robot_description_topic
                );
                self.log.log(Some(&self.ros), LogLevel::Info, &msg);
            }
            Err(e) => {
                let msg = format!("cannot use the robot from {topic}: {e}");
                self.log.log(Some(&self.ros), LogLevel::Error, &msg);
            }
        }
    }

    /// A parameter value the parameter services accepted (the validator checked it, and built
    /// the robot if it needs a new one).
    pub fn on_parameter(&mut self, change: Accepted) {
        let Accepted { name, value, robot } = change;
        if let Err(e) = self.settings.apply(&name, &value) {
            self.log.log(Some(&self.ros), LogLevel::Error, &e);
            return;
        }
        if let Some(robot) = robot {
            if robot.is_none()
                && self.configured()
                && self.robot_description.is_none()
                && let Err(e) = self.subscribe_robot_description()
            {
                self.log.log(Some(&self.ros), LogLevel::Error, &e);
            }
            self.install(robot);
        } else if name == "acceleration_source"
            && let Some(p) = self.robot.as_mut()
        {
            p.set_acceleration_source(self.settings.acceleration_source);
        } else if name == "residual_window"
            && let Some(p) = self.robot.as_mut()
        {
            p.set_residual_window(self.settings.residual_window);
        }
        let msg = format!("parameter {name} = {value:?}");
        self.log.log(Some(&self.ros), LogLevel::Info, &msg);
    }

    /// Publishes `/diagnostics`; an error when DDS has stopped under the node, which must then
    /// end (there is no way back into the graph for this process).
    pub fn on_timer(&mut self) -> Result<(), String> {
        if let Some(thread) = self.liveness.lost() {
            let msg = format!(
                "DDS has stopped under the node: RustDDS's thread '{thread}…' ended (as it does after a stop and continue of the process); exiting, for a respawn to restart the node"
            );
            self.log.log(None, LogLevel::Error, &msg);
            return Err(msg);
        }
        let stamp = self.now();
        let robot = self.robot.as_ref().map_or(String::new(), |p| {
            p.pipeline.description().name().to_string()
        });
        let report = self.stats.report(
            stamp,
            &self.names.fully_qualified(),
            &robot,
            self.robot.as_ref(),
            self.settings.residual_rms_warn,
        );
        let _ = self.diagnostics.publish(report);
        Ok(())
    }

    /// Runs `robot` from the next sample on, with its sensitivity and effort-command
    /// publishers. An unconfigured node runs no robot.
    pub fn install(&mut self, robot: Option<Processor>) {
        let Some(outputs) = self.outputs.as_mut() else {
            return;
        };
        if let Some(p) = &robot {
            let d = p.pipeline.description();
            for w in d.warnings() {
                self.log
                    .log(Some(&self.ros), LogLevel::Warn, &w.to_string());
            }
            if let Some(note) = p.pipeline.reference_note() {
                let msg = format!("{}: {note}", d.source());
                self.log.log(Some(&self.ros), LogLevel::Warn, &msg);
            }
            let topic = &self.settings.effort_command_topic;
            if let Err(e) = outputs
                .update(&mut self.ros, &self.names, p)
                .and_then(|()| outputs.command_topic(&mut self.ros, &self.names, topic))
            {
                self.log.log(Some(&self.ros), LogLevel::Error, &e);
            }
        }
        self.robot = robot;
    }

    pub fn subscribe_robot_description(&mut self) -> Result<(), String> {
        let name = self.robot_description_topic.clone();
        self.robot_description =
            Some(self.subscription(&name, ("std_msgs", "String"), &qos(true, 1, true))?);
        Ok(())
    }

    /// A subscription of `pkg/ty` on the full topic name `full`.
    fn subscription<M: 'static>(
        &mut self,
        full: &str,
        (pkg, ty): (&str, &str),
        q: &QosProfile,
    ) -> Result<Subscription<M>, String> {
        let t = self
            .ros
            .create_topic(
                &Name::parse(full).map_err(|e| format!("{full}: {e:?}"))?,
                MessageTypeName::new(pkg, ty),
                q,
            )
            .map_err(|e| format!("{full}: {e:?}"))?;
        self.ros
            .create_subscription(&t, None)
            .map_err(|e| format!("{full}: {e:?}"))
    }
}
