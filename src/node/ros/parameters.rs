//! The node's parameters as ros2-client serves them. A set is checked by the validator, which
//! also builds the robot the new value asks for — once: the event loop installs that robot.
//! The validator and the set action run on the spinner's thread; [`Shared`] is what they and
//! the event loop share.

use std::sync::{Arc, Mutex};

use ros2_client::ParameterValue as Ros;

use super::load::{self, LOAD_LIMIT, Source};
use super::outputs::command_topic_name;
use crate::model::Description;
use crate::node::Processor;
use crate::node::names::Names;
use crate::node::robot::RobotError;
use crate::node::settings::{ParameterValue, STARTUP_ONLY, Settings};
use crate::pipeline::SetupError;

/// Parameters whose change needs a new robot (model, loops, sensitivities); [`READING`] too,
/// unless the robot came from the topic.
const REBUILDS: [&str; 8] = [
    "urdf_path",
    "robot_description",
    "gravity",
    "sensitivity_parameters",
    "trajectory_sensitivity",
    "effort_command_topic",
    "effort_command_joints",
    "feedforward_mode",
];

/// A value the validator accepted and the parameter store has not applied yet: the values of
/// one atomic set are all checked before any is applied, each together with the ones before it.
pub(super) struct Checked {
    name: String,
    value: ParameterValue,
    /// The settings with this value and the ones checked before it applied.
    settings: Settings,
    /// For a value that changes the robot, the robot built for `settings` (`None` inside: no
    /// robot, the node waits for the `robot_description` topic).
    robot: Option<Option<Processor>>,
}

/// How an SDF description is read: a change re-reads the description the settings name.
const READING: [&str; 4] = [
    "fixed_base",
    "cut_joints",
    "locked_joints",
    "actuated_joints",
];

/// Whether setting `name` (already applied to `settings`) needs a new robot. A robot from the
/// robot_description topic is not re-read for a reading option: it applies to the next
/// description the topic brings.
fn rebuilds(name: &str, settings: &Settings) -> bool {
    let from_topic = settings.urdf_path.is_empty() && settings.robot_description.is_empty();
    REBUILDS.contains(&name) || (READING.contains(&name) && !from_topic)
}

/// A value the parameter store applied, for the event loop; `robot` as in [`Checked`]
/// (`None` too when a later value of the same atomic set brings the robot that includes it).
pub(super) struct Accepted {
    pub name: String,
    pub value: ParameterValue,
    pub robot: Option<Option<Processor>>,
}

pub(super) struct Shared {
    /// False while the node declares its parameters (the validator sees those too).
    pub started: bool,
    /// The settings with every applied value: what `get_parameters` shows.
    pub settings: Settings,
    /// The description of the robot that runs once every applied value is installed.
    pub description: Option<Description>,
    /// Values checked and not yet applied, in order (one atomic set in progress).
    pub checked: Vec<Checked>,
    /// The node's names, to check topic names with.
    pub names: Names,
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

/// Where the robot for a change of `name` comes from, given the description that runs.
fn source(name: &str, running: Option<Description>) -> Source {
    match (name, running) {
        ("urdf_path" | "robot_description", _) | (_, None) => Source::Settings,
        (n, _) if READING.contains(&n) => Source::Settings,
        (_, Some(d)) => Source::Given(Box::new(d)),
    }
}

/// Builds the robot for `settings` on a thread of its own, within the load limit; the error
/// is what `ros2 param set` shows.
fn build(
    name: &str,
    running: Option<Description>,
    settings: Settings,
) -> Result<Option<Processor>, String> {
    load::within(source(name, running), settings, LOAD_LIMIT).map_err(|e| match (&e, name) {
        (RobotError::Setup(SetupError::Parameter(_)), "urdf_path" | "robot_description") => {
            format!("the new robot does not have every sensitivity parameter: {e}")
        }
        _ => e.to_string(),
    })
}

/// Checks a new value against the settings with every value checked before it (the earlier
/// values of an atomic set); for a parameter that changes the robot, builds that robot. The
/// error is what `ros2 param set` shows, and it ends the set in progress.
pub(super) fn validate(shared: &SharedRef, name: &str, value: &Ros) -> Result<(), String> {
    let lock = || shared.lock().map_err(|_| "internal error".to_string());
    let (base, running, names) = {
        let s = lock()?;
        if !s.started {
            return Ok(());
        }
        let base = s
            .checked
            .last()
            .map_or(&s.settings, |c| &c.settings)
            .clone();
        let running = s
            .checked
            .iter()
            .rev()
            .find_map(|c| c.robot.as_ref())
            .map_or(s.description.clone(), |r| {
                r.as_ref().map(|p| p.pipeline.description().clone())
            });
        (base, running, s.names.clone())
    };
    let checked = check(name, value, base, running, &names);
    let mut s = lock()?;
    match checked {
        Ok(c) => {
            s.checked.push(c);
            Ok(())
        }
        Err(e) => {
            s.checked.clear();
            Err(e)
        }
    }
}

fn check(
    name: &str,
    value: &Ros,
    mut settings: Settings,
    running: Option<Description>,
    names: &Names,
) -> Result<Checked, String> {
    if STARTUP_ONLY.contains(&name) {
        return Err(format!(
            "parameter '{name}' takes effect only at start-up (pass it with -p or --params-file)"
        ));
    }
    let value = from_ros(value).ok_or_else(|| format!("parameter '{name}': unsupported type"))?;
    settings.apply(name, &value)?;
    if name == "effort_command_topic" && !settings.effort_command_topic.is_empty() {
        command_topic_name(names, &settings.effort_command_topic)?;
    }
    // Built without holding the lock, on a thread of its own, within a time limit.
    let robot = if rebuilds(name, &settings) {
        Some(build(name, running, settings.clone())?)
    } else {
        None
    };
    Ok(Checked {
        name: name.to_string(),
        value,
        settings,
        robot,
    })
}

/// A value the parameter store applies: from now on the settings every later check starts
/// from. The event loop gets it, with its robot, through `tx`. A value that was not checked
/// against exactly these settings (the store refused a later value of an atomic set itself,
/// before the validator saw it) is checked again here.
pub(super) fn accept(
    shared: &SharedRef,
    tx: &smol::channel::Sender<Accepted>,
    name: &str,
    value: &Ros,
) -> Result<(), String> {
    let lock = || shared.lock().map_err(|_| "internal error".to_string());
    let mut s = lock()?;
    if !s.started {
        return Ok(());
    }
    let value = from_ros(value).ok_or_else(|| format!("parameter '{name}': unsupported type"))?;
    let mut next = s.settings.clone();
    next.apply(name, &value)?;
    let checked = match s
        .checked
        .iter()
        .position(|c| c.name == name && c.value == value)
    {
        Some(k) => s.checked.drain(..=k).next_back(),
        None => {
            s.checked.clear();
            None
        }
    };
    let robot = match checked {
        Some(c) if c.settings == next => c.robot,
        _ if rebuilds(name, &next) => {
            // Built without holding the lock (the event loop takes it too).
            let running = s.description.clone();
            drop(s);
            let robot = build(name, running, next.clone())?;
            s = lock()?;
            Some(robot)
        }
        _ => None,
    };
    if let Some(r) = &robot {
        s.description = r.as_ref().map(|p| p.pipeline.description().clone());
    }
    s.settings = next;
    // The last robot of an atomic set includes every value before it: install that one only.
    let superseded = s.checked.iter().any(|c| c.robot.is_some());
    let _ = tx.try_send(Accepted {
        name: name.to_string(),
        value,
        robot: if superseded { None } else { robot },
    });
    Ok(())
}
