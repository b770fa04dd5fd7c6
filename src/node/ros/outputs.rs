//! The node's publishers: torques, tree joint states, the torque residual, one per sensitivity
//! parameter, the trajectory with efforts and the effort command.

use std::sync::Arc;

use ros2_client::dds::Publisher;
use ros2_client::{MessageTypeName, Name, Node, QosProfile};

use crate::node::Processor;
use crate::node::messages::{Float64MultiArray, JointState, JointTrajectory};
use crate::node::names::Names;
use crate::node::robot::{RESIDUAL, TORQUE, TRAJECTORY, sensitivity_topic};

pub(super) type JointStates = Publisher<Arc<JointState>>;

pub(super) struct Outputs {
    pub torques: JointStates,
    pub tree: JointStates,
    pub residual: JointStates,
    /// `(topic, publisher)` per parameter, in the processor's parameter order.
    pub sensitivity: Vec<(String, JointStates)>,
    pub trajectory: Vec<(String, JointStates)>,
    pub trajectory_with_effort: Publisher<JointTrajectory>,
    /// `(topic, publisher)` of the effort command, when `effort_command_topic` names one.
    pub command: Option<(String, Publisher<Arc<Float64MultiArray>>)>,
    pub qos: QosProfile,
}

/// A publisher of `pkg/ty` on `topic` (resolved and remapped); returns the full topic name too.
pub(super) fn publisher<M: serde::Serialize>(
    node: &mut Node,
    names: &Names,
    topic: &str,
    (pkg, ty): (&str, &str),
    q: &QosProfile,
) -> Result<(String, Publisher<M>), String> {
    let full = names.resolve(topic)?;
    let name = Name::parse(&full).map_err(|e| format!("topic {full}: {e:?}"))?;
    let t = node
        .create_topic(&name, MessageTypeName::new(pkg, ty), q)
        .map_err(|e| format!("topic {full}: {e:?}"))?;
    let p = node
        .create_publisher(&t, None)
        .map_err(|e| format!("publisher {full}: {e:?}"))?;
    Ok((full, p))
}

/// The full name of `effort_command_topic`'s `topic`: a valid ROS name that is none of the
/// node's own topics (which carry other types).
pub(super) fn command_topic_name(names: &Names, topic: &str) -> Result<String, String> {
    let why = |e: String| format!("parameter 'effort_command_topic': {e}");
    let full = names.resolve(topic).map_err(why)?;
    Name::parse(&full).map_err(|e| why(format!("'{full}': {e:?}")))?;
    let own = [
        "joint_states",
        "robot_description",
        "~/torques",
        "~/tree_joint_states",
        RESIDUAL,
        "~/trajectory",
        "~/trajectory_with_effort",
        "~/transition_event",
        "/diagnostics",
        "/rosout",
        "/parameter_events",
        "/clock",
    ];
    let sensitivity = ["~/torque_sensitivity", "~/trajectory_sensitivity"];
    let clash = own
        .iter()
        .any(|t| names.resolve(t).is_ok_and(|t| t == full))
        || sensitivity.iter().any(|t| {
            names
                .expand(t)
                .is_ok_and(|t| full.starts_with(&format!("{t}/")))
        });
    if clash {
        return Err(why(format!("{full} is one of the node's own topics")));
    }
    Ok(full)
}

const JOINT_STATE: (&str, &str) = ("sensor_msgs", "JointState");
pub(super) const JOINT_TRAJECTORY: (&str, &str) = ("trajectory_msgs", "JointTrajectory");

impl Outputs {
    pub fn new(node: &mut Node, names: &Names, qos: QosProfile) -> Result<Self, String> {
        let (_, torques) = publisher(node, names, "~/torques", JOINT_STATE, &qos)?;
        let (_, tree) = publisher(node, names, "~/tree_joint_states", JOINT_STATE, &qos)?;
        let (_, residual) = publisher(node, names, RESIDUAL, JOINT_STATE, &qos)?;
        let (_, trajectory_with_effort) = publisher(
            node,
            names,
            "~/trajectory_with_effort",
            JOINT_TRAJECTORY,
            &qos,
        )?;
        Ok(Outputs {
            torques,
            tree,
            residual,
            sensitivity: Vec::new(),
            trajectory: Vec::new(),
            trajectory_with_effort,
            command: None,
            qos,
        })
    }

    /// The effort-command publisher for `topic` (none for an empty one), kept if it stays.
    pub fn command_topic(
        &mut self,
        node: &mut Node,
        names: &Names,
        topic: &str,
    ) -> Result<(), String> {
        if topic.is_empty() {
            self.command = None;
            return Ok(());
        }
        let full = names.resolve(topic)?;
        if self.command.as_ref().is_none_or(|(t, _)| *t != full) {
            self.command = Some(publisher(
                node,
                names,
                topic,
                ("std_msgs", "Float64MultiArray"),
                &self.qos,
            )?);
        }
        Ok(())
    }

    /// The sensitivity publishers for `proc` (reusing those whose topic stays).
    pub fn update(
        &mut self,
        node: &mut Node,
        names: &Names,
        proc: &Processor,
    ) -> Result<(), String> {
        let old = std::mem::take(&mut self.sensitivity);
        self.sensitivity = self.publishers(node, names, proc, TORQUE, old)?;
        let old = std::mem::take(&mut self.trajectory);
        if proc.trajectory.is_some() {
            self.trajectory = self.publishers(node, names, proc, TRAJECTORY, old)?;
        }
        Ok(())
    }

    /// The publishers of `~/<prefix>/...` for `proc`'s parameters, reusing those of `old`
    /// whose topic stays.
    fn publishers(
        &self,
        node: &mut Node,
        names: &Names,
        proc: &Processor,
        prefix: &str,
        mut old: Vec<(String, JointStates)>,
    ) -> Result<Vec<(String, JointStates)>, String> {
        let d = proc.pipeline.description();
        let mut out = Vec::new();
        for p in proc.pipeline.parameters() {
            let topic = sensitivity_topic(prefix, d, p);
            let full = names.resolve(&topic)?;
            match old.iter().position(|(t, _)| *t == full) {
                Some(k) => out.push(old.swap_remove(k)),
                None => out.push(publisher(node, names, &topic, JOINT_STATE, &self.qos)?),
            }
        }
        Ok(out)
    }

    /// Hands every output of the sample `proc` just published to its publisher: a clone of
    /// the `Arc`, not of the message (nothing is allocated here). The outputs are volatile: a
    /// sample of a topic no subscriber is matched to is never seen, so it is not serialized.
    pub fn publish(&self, node: &Node, proc: &Processor, tree: bool) {
        let send = |p: &JointStates, m: &Arc<JointState>| {
            if p.get_subscription_count(node) > 0 {
                let _ = p.publish(Arc::clone(m));
            }
        };
        send(&self.torques, proc.torques());
        if tree {
            send(&self.tree, proc.tree_joint_states());
        }
        if let Some(r) = proc.residual() {
            send(&self.residual, r);
        }
        for ((_, p), m) in self.sensitivity.iter().zip(proc.torque_sensitivity()) {
            send(p, m);
        }
        if let (Some((_, p)), Some(c)) = (&self.command, &proc.command)
            && p.get_subscription_count(node) > 0
        {
            let _ = p.publish(Arc::clone(&c.message));
        }
        if let Some(sigma) = proc.trajectory_sensitivity() {
            for ((_, p), m) in self.trajectory.iter().zip(sigma) {
                send(p, m);
            }
        }
    }
}
