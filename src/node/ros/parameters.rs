//! The node's parameters as ros2-client serves them. A set is checked by the validator, which
//! also builds the robot the new value asks for — once: the event loop installs that robot.
//! The validator and the set action run on the spinner's thread; [`Shared`] is what they and
//! the event loop share.

use std::sync::{Arc, Mutex};

use ros2_client::ParameterValue as Ros;

use super::load::{self, LOAD_LIMIT, Source};
use crate::model::Description;
use crate::node::Processor;
use crate::node::robot::RobotError;
use crate::node::settings::{ParameterValue, STARTUP_ONLY, Settings};
use crate::pipeline::SetupError;

/// Parameters whose change needs a new robot (model, loops, sensitivities).
const REBUILDS: [&str; 5] = [
    "urdf_path",
    "robot_description",
    "gravity",
    "sensitivity_parameters",
    "trajectory_sensitivity",
];

const MAX_PREPARED: usize = 16;

/// A value accepted by the validator and the robot built for it (`None`: no robot, the node
/// waits for the `robot_description` topic).
pub(super) struct Prepared {
    pub name: String,
    pub value: ParameterValue,
    pub robot: Option<Processor>,
}

pub(super) struct Shared {
    /// False while the node declares its parameters (the validator sees those too).
    pub started: bool,
    /// The settings with every accepted value applied.
    pub settings: Settings,
    /// The description of the robot that will run once every accepted value is installed.
    pub description: Option<Description>,
    /// Robots built for accepted values, in order, until the event loop installs them.
    pub prepared: Vec<Prepared>,
}

pub(super) type SharedRef = Arc<Mutex<Shared>>;

/// ros2-client's value as loopdyn's; `None` for the kinds no loopdyn parameter takes.
pub(super) fn from_ros(v: &Ros) -> Option<ParameterValue> {
    Some(match v {
        Ros::Boolean(b) => ParameterValue::Boolean(*b),
        Ros::Integer(i) => ParameterValue::Integer(*i),
        Ros::Double(d) => ParameterValue::Double(*d),
        Ros::String(s) => ParameterValue::String(s.clone()),
        Ros::BooleanArray(a) => ParameterValue::BooleanArray(a.clone()),
        Ros::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        Ros::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        Ros::StringArray(a) => ParameterValue::StringArray(a.clone()),
        Ros::NotSet | Ros::ByteArray(_) => return None,
    })
}

pub(super) fn to_ros(v: ParameterValue) -> Ros {
    match v {
        ParameterValue::Boolean(b) => Ros::Boolean(b),
        ParameterValue::Integer(i) => Ros::Integer(i),
        ParameterValue::Double(d) => Ros::Double(d),
        ParameterValue::String(s) => Ros::String(s),
        ParameterValue::BooleanArray(a) => Ros::BooleanArray(a),
        ParameterValue::IntegerArray(a) => Ros::IntegerArray(a),
        ParameterValue::DoubleArray(a) => Ros::DoubleArray(a),
        ParameterValue::StringArray(a) => Ros::StringArray(a),
    }
}

/// Checks a new value; for a parameter that changes the robot, builds that robot and keeps it
/// for the event loop. The error is what `ros2 param set` shows.
pub(super) fn validate(shared: &SharedRef, name: &str, value: &Ros) -> Result<(), String> {
    let lock = || shared.lock().map_err(|_| "internal error".to_string());
    let (next, running) = {
        let s = lock()?;
        if !s.started {
            return Ok(());
        }
        if STARTUP_ONLY.contains(&name) {
            return Err(format!(
                "parameter '{name}' takes effect only at start-up (pass it with -p or --params-file)"
            ));
        }
        (s.settings.clone(), s.description.clone())
    };
    let value = from_ros(value).ok_or_else(|| format!("parameter '{name}': unsupported type"))?;
    let mut next = next;
    next.apply(name, &value)?;
    if REBUILDS.contains(&name) {
        // Built without holding the lock, on a thread of its own, within a time limit.
        let source = match (name, running) {
            ("urdf_path" | "robot_description", _) | (_, None) => Source::Settings,
            (_, Some(d)) => Source::Given(d),
        };
        let robot = load::within(source, next, LOAD_LIMIT).map_err(|e| match (&e, name) {
            (RobotError::Setup(SetupError::Parameter(_)), "urdf_path" | "robot_description") => {
                format!("the new robot does not have every sensitivity parameter: {e}")
            }
            _ => e.to_string(),
        })?;
        let mut s = lock()?;
        if s.prepared.len() >= MAX_PREPARED {
            // Accepted by the validator, then refused by the parameter store (a later value
            // of the same atomic set): never installed.
            s.prepared.remove(0);
        }
        s.prepared.push(Prepared {
            name: name.to_string(),
            value,
            robot,
        });
    }
    Ok(())
}

/// An accepted value: from now on it is the settings every later check starts from; the event
/// loop is told through `tx`.
pub(super) fn accept(
    shared: &SharedRef,
    tx: &smol::channel::Sender<(String, ParameterValue)>,
    name: &str,
    value: &Ros,
) -> Result<(), String> {
    let mut s = shared.lock().map_err(|_| "internal error".to_string())?;
    if !s.started {
        return Ok(());
    }
    let value = from_ros(value).ok_or_else(|| format!("parameter '{name}': unsupported type"))?;
    s.settings.apply(name, &value)?;
    if let Some(p) = s
        .prepared
        .iter()
        .rev()
        .find(|p| p.name == name && p.value == value)
    {
        let d = p.robot.as_ref().map(|r| r.pipeline.description().clone());
        if name == "urdf_path" || name == "robot_description" || d.is_some() {
            s.description = d;
        }
    }
    let _ = tx.try_send((name.to_string(), value));
    Ok(())
}
