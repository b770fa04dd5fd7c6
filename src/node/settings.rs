//! The node's parameters: names, types, defaults, checks, and the ROS 2 parameter-file format.
//! No DDS here: the bag tool reads the same parameter files.

use std::path::Path;

use super::estimator::AccelerationSource;
use super::feedforward::FeedforwardMode;
use super::processor::RESIDUAL_WINDOW;
use crate::model::{MAX_GRAVITY, ReadOptions, gravity_is_plausible};

/// A ROS 2 parameter value (rcl_interfaces/ParameterValue, without `not set` and byte arrays,
/// which no loopdyn parameter takes).
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterValue {
    Boolean(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BooleanArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Reliability {
    BestEffort,
    Reliable,
}

/// Typed parameter values. `sensitivity_parameters: None` means "the default": `<link>/mass`
/// of every link with mass, recomputed whenever the robot is (re)loaded.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Settings {
    pub(crate) urdf_path: String,
    pub(crate) robot_description: String,
    pub(crate) gravity: [f64; 3],
    pub(crate) sensitivity_parameters: Option<Vec<String>>,
    pub(crate) acceleration_source: AccelerationSource,
    pub(crate) joint_states_reliability: Reliability,
    pub(crate) joint_states_depth: usize,
    pub(crate) publish_tree_joint_states: bool,
    pub(crate) trajectory_sensitivity: bool,
    /// Where τ_c of every answered joint state goes as a `Float64MultiArray` (empty: nowhere).
    pub(crate) effort_command_topic: String,
    /// The order of that command's entries (empty: the actuated joints in URDF order).
    pub(crate) effort_command_joints: Vec<String>,
    pub(crate) feedforward_mode: FeedforwardMode,
    /// Samples in the rolling RMS of the torque residual on `/diagnostics`.
    pub(crate) residual_window: usize,
    /// A joint's rolling residual RMS above this (N·m or N) makes `/diagnostics` a WARN; 0: off.
    pub(crate) residual_rms_warn: f64,
    /// A managed node: starts unconfigured and follows lifecycle transitions.
    pub(crate) lifecycle: bool,
    /// How to read an SDF model where it leaves a choice (`loopdyn --fixed-base`, `--cut`,
    /// `--lock`, `--actuated`); empty `actuated_joints`: not given.
    pub(crate) fixed_base: bool,
    pub(crate) cut_joints: Vec<String>,
    pub(crate) locked_joints: Vec<String>,
    pub(crate) actuated_joints: Vec<String>,
}

/// Parameters that only take effect at start-up.
#[cfg(feature = "ros")]
pub(crate) const STARTUP_ONLY: [&str; 3] = [
    "joint_states_reliability",
    "joint_states_depth",
    "lifecycle",
];

pub(crate) fn bundled_urdf() -> String {
    // An installed package (colcon, ament_cargo) has share/loopdyn/urdf next to lib/loopdyn,
    // and uses it even if the tree it was built from is still there; a cargo build knows its
    // source tree.
    let installed = std::env::current_exe().ok().and_then(|exe| {
        let prefix = exe.parent()?.parent()?.parent()?;
        let urdf = prefix.join("share/loopdyn/urdf/five_link.urdf");
        (exe.parent()?.ends_with("lib/loopdyn") && urdf.exists()).then_some(urdf)
    });
    installed
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/five_link.urdf"))
        .display()
        .to_string()
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            urdf_path: bundled_urdf(),
            robot_description: String::new(),
            gravity: crate::model::DEFAULT_GRAVITY,
            sensitivity_parameters: None,
            acceleration_source: AccelerationSource::Backward,
            joint_states_reliability: Reliability::BestEffort,
            joint_states_depth: 100,
            publish_tree_joint_states: true,
            trajectory_sensitivity: false,
            effort_command_topic: String::new(),
            effort_command_joints: Vec::new(),
            feedforward_mode: FeedforwardMode::InverseDynamics,
            residual_window: RESIDUAL_WINDOW,
            residual_rms_warn: 0.0,
            lifecycle: false,
            fixed_base: false,
            cut_joints: Vec::new(),
            locked_joints: Vec::new(),
            actuated_joints: Vec::new(),
        }
    }
}

/// A parameter value in the YAML syntax of `-p name:=value` and parameter files.
pub(crate) fn yaml_value(v: &yaml_serde::Value) -> Result<ParameterValue, String> {
    use yaml_serde::Value as Y;
    Ok(match v {
        Y::Bool(b) => ParameterValue::Boolean(*b),
        Y::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64().expect("checked")),
        Y::Number(n) => ParameterValue::Double(n.as_f64().ok_or("number out of range")?),
        Y::String(s) => ParameterValue::String(s.clone()),
        Y::Sequence(items) if items.is_empty() => ParameterValue::StringArray(Vec::new()),
        Y::Sequence(items) => {
            let vals: Vec<ParameterValue> =
                items.iter().map(yaml_value).collect::<Result<_, _>>()?;
            let all = |f: fn(&ParameterValue) -> bool| vals.iter().all(f);
            if all(|v| matches!(v, ParameterValue::Boolean(_))) {
                ParameterValue::BooleanArray(
                    vals.iter()
                        .map(|v| matches!(v, ParameterValue::Boolean(true)))
                        .collect(),
                )
            } else if all(|v| matches!(v, ParameterValue::Integer(_))) {
                ParameterValue::IntegerArray(
                    vals.iter()
                        .map(|v| {
                            if let ParameterValue::Integer(i) = v {
                                *i
                            } else {
                                0
                            }
                        })
                        .collect(),
                )
            } else if all(|v| matches!(v, ParameterValue::Integer(_) | ParameterValue::Double(_))) {
                ParameterValue::DoubleArray(
                    vals.iter()
                        .map(|v| match v {
                            ParameterValue::Integer(i) => *i as f64,
                            ParameterValue::Double(d) => *d,
                            _ => 0.0,
                        })
                        .collect(),
                )
            } else if all(|v| matches!(v, ParameterValue::String(_))) {
                ParameterValue::StringArray(
                    vals.into_iter()
                        .map(|v| {
                            if let ParameterValue::String(s) = v {
                                s
                            } else {
                                String::new()
                            }
                        })
                        .collect(),
                )
            } else {
                return Err("an array must hold values of one type".into());
            }
        }
        Y::Null => return Err("empty value".into()),
        other => return Err(format!("unsupported value {other:?}")),
    })
}

/// The longest rolling residual window (its buffer holds this many samples of every actuated
/// joint).
const MAX_RESIDUAL_WINDOW: i64 = 100_000;

fn type_error(name: &str, want: &str, v: &ParameterValue) -> String {
    format!("parameter '{name}' must be {want}, not {v:?}")
}

impl Settings {
    /// The SDF reading options these settings give.
    pub(crate) fn read_options(&self) -> ReadOptions {
        ReadOptions {
            fixed_base: self.fixed_base,
            cut: self.cut_joints.clone(),
            lock: self.locked_joints.clone(),
            actuated: (!self.actuated_joints.is_empty()).then(|| self.actuated_joints.clone()),
        }
    }

    /// The declared parameters and their current values (the order `ros2 param list` shows).
    #[cfg(feature = "ros")]
    pub(crate) fn declared(
        &self,
        default_params: &[String],
    ) -> Vec<(&'static str, ParameterValue)> {
        let source = match self.acceleration_source {
            AccelerationSource::Backward => "backward",
            AccelerationSource::Central => "central",
            AccelerationSource::Zero => "zero",
        };
        vec![
            ("urdf_path", ParameterValue::String(self.urdf_path.clone())),
            (
                "robot_description",
                ParameterValue::String(self.robot_description.clone()),
            ),
            (
                "gravity",
                ParameterValue::DoubleArray(self.gravity.to_vec()),
            ),
            (
                "sensitivity_parameters",
                ParameterValue::StringArray(
                    self.sensitivity_parameters
                        .clone()
                        .unwrap_or_else(|| default_params.to_vec()),
                ),
            ),
            ("acceleration_source", ParameterValue::String(source.into())),
            (
                "joint_states_reliability",
                ParameterValue::String(
                    if self.joint_states_reliability == Reliability::BestEffort {
                        "best_effort"
                    } else {
                        "reliable"
                    }
                    .into(),
                ),
            ),
            (
                "joint_states_depth",
                ParameterValue::Integer(self.joint_states_depth as i64),
            ),
            (
                "publish_tree_joint_states",
                ParameterValue::Boolean(self.publish_tree_joint_states),
            ),
            (
                "trajectory_sensitivity",
                ParameterValue::Boolean(self.trajectory_sensitivity),
            ),
            (
                "effort_command_topic",
                ParameterValue::String(self.effort_command_topic.clone()),
            ),
            (
                "effort_command_joints",
                ParameterValue::StringArray(self.effort_command_joints.clone()),
            ),
            (
                "feedforward_mode",
                ParameterValue::String(self.feedforward_mode.name().into()),
            ),
            (
                "residual_window",
                ParameterValue::Integer(self.residual_window as i64),
            ),
            (
                "residual_rms_warn",
                ParameterValue::Double(self.residual_rms_warn),
            ),
            ("lifecycle", ParameterValue::Boolean(self.lifecycle)),
            ("fixed_base", ParameterValue::Boolean(self.fixed_base)),
            (
                "cut_joints",
                ParameterValue::StringArray(self.cut_joints.clone()),
            ),
            (
                "locked_joints",
                ParameterValue::StringArray(self.locked_joints.clone()),
            ),
            (
                "actuated_joints",
                ParameterValue::StringArray(self.actuated_joints.clone()),
            ),
        ]
    }

    /// Checks and applies one value; the error says why it is refused.
    pub(crate) fn apply(&mut self, name: &str, v: &ParameterValue) -> Result<(), String> {
        use ParameterValue as P;
        match (name, v) {
            ("urdf_path", P::String(s)) => self.urdf_path = s.clone(),
            ("robot_description", P::String(s)) => self.robot_description = s.clone(),
            ("gravity", P::DoubleArray(g))
                if g.len() == 3 && gravity_is_plausible([g[0], g[1], g[2]]) =>
            {
                self.gravity = [g[0], g[1], g[2]]
            }
            ("gravity", P::IntegerArray(g))
                if g.len() == 3
                    && gravity_is_plausible([g[0] as f64, g[1] as f64, g[2] as f64]) =>
            {
                self.gravity = [g[0] as f64, g[1] as f64, g[2] as f64]
            }
            ("gravity", P::DoubleArray(_) | P::IntegerArray(_)) => {
                return Err(format!(
                    "parameter 'gravity' must be three finite numbers [x, y, z] (m/s²) of norm at most {MAX_GRAVITY}"
                ));
            }
            ("gravity", v) => return Err(type_error(name, "a double array [x, y, z]", v)),
            ("sensitivity_parameters", P::StringArray(s)) => {
                self.sensitivity_parameters = Some(s.clone())
            }
            ("acceleration_source", P::String(s)) => {
                self.acceleration_source = AccelerationSource::parse(s)
                    .map_err(|e| format!("parameter 'acceleration_source': {e}"))?
            }
            ("joint_states_reliability", P::String(s)) => {
                self.joint_states_reliability = match s.as_str() {
                    "best_effort" => Reliability::BestEffort,
                    "reliable" => Reliability::Reliable,
                    other => {
                        return Err(format!(
                            "parameter 'joint_states_reliability': '{other}' is not best_effort or reliable"
                        ));
                    }
                }
            }
            ("joint_states_depth", P::Integer(d)) if (1..=100_000).contains(d) => {
                self.joint_states_depth = *d as usize
            }
            ("joint_states_depth", P::Integer(d)) => {
                return Err(format!(
                    "parameter 'joint_states_depth' must be 1 to 100000, not {d}"
                ));
            }
            ("publish_tree_joint_states", P::Boolean(b)) => self.publish_tree_joint_states = *b,
            ("trajectory_sensitivity", P::Boolean(b)) => self.trajectory_sensitivity = *b,
            ("effort_command_topic", P::String(s)) => self.effort_command_topic = s.clone(),
            ("effort_command_joints", P::StringArray(s)) => self.effort_command_joints = s.clone(),
            ("feedforward_mode", P::String(s)) => {
                self.feedforward_mode = FeedforwardMode::parse(s)
                    .map_err(|e| format!("parameter 'feedforward_mode': {e}"))?
            }
            ("residual_window", P::Integer(n)) if (1..=MAX_RESIDUAL_WINDOW).contains(n) => {
                self.residual_window = *n as usize
            }
            ("residual_window", P::Integer(n)) => {
                return Err(format!(
                    "parameter 'residual_window' must be 1 to {MAX_RESIDUAL_WINDOW} samples, not {n}"
                ));
            }
            ("residual_rms_warn", P::Double(w)) if w.is_finite() && *w >= 0.0 => {
                self.residual_rms_warn = *w
            }
            ("residual_rms_warn", P::Integer(w)) if *w >= 0 => self.residual_rms_warn = *w as f64,
            ("residual_rms_warn", P::Double(_) | P::Integer(_)) => {
                return Err(format!(
                    "parameter 'residual_rms_warn' must be a finite number ≥ 0 (N·m or N; 0 = off), not {v:?}"
                ));
            }
            ("residual_rms_warn", v) => return Err(type_error(name, "a double", v)),
            ("lifecycle", P::Boolean(b)) => self.lifecycle = *b,
            ("fixed_base", P::Boolean(b)) => self.fixed_base = *b,
            ("cut_joints", P::StringArray(s)) => self.cut_joints = s.clone(),
            ("locked_joints", P::StringArray(s)) => self.locked_joints = s.clone(),
            ("actuated_joints", P::StringArray(s)) => self.actuated_joints = s.clone(),
            ("use_sim_time", P::Boolean(_)) => {}
            (
                "urdf_path"
                | "robot_description"
                | "acceleration_source"
                | "joint_states_reliability"
                | "effort_command_topic"
                | "feedforward_mode",
                v,
            ) => return Err(type_error(name, "a string", v)),
            (
                "sensitivity_parameters"
                | "effort_command_joints"
                | "cut_joints"
                | "locked_joints"
                | "actuated_joints",
                v,
            ) => {
                return Err(type_error(name, "a string array", v));
            }
            ("joint_states_depth" | "residual_window", v) => {
                return Err(type_error(name, "an integer", v));
            }
            (
                "publish_tree_joint_states"
                | "trajectory_sensitivity"
                | "lifecycle"
                | "fixed_base"
                | "use_sim_time",
                v,
            ) => {
                return Err(type_error(name, "a boolean", v));
            }
            (other, _) => return Err(format!("'{other}' is not a parameter of loopdyn")),
        }
        Ok(())
    }
}

/// Reads a ROS 2 parameter file and returns the values meant for the node `fqn` (e.g.
/// `/loopdyn` or `/robot/loopdyn`): under `/**`, `/**/<name>`, the node's name or its
/// fully-qualified name (nested namespaces allowed), in file order.
pub(crate) fn read_params_file(
    path: &Path,
    fqn: &str,
) -> Result<Vec<(String, ParameterValue)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let doc: yaml_serde::Value =
        yaml_serde::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let yaml_serde::Value::Mapping(top) = doc else {
        return Err(format!(
            "{}: expected a mapping of node names",
            path.display()
        ));
    };
    let name = fqn.rsplit('/').next().unwrap_or(fqn);
    let matches = |key: &str| {
        let k = if key.starts_with('/') {
            key.to_string()
        } else {
            format!("/{key}")
        };
        k == "/**"
            || k == format!("/**/{name}")
            || k == fqn
            || (k == format!("/{name}") && fqn.matches('/').count() == 1)
    };
    let mut out = Vec::new();
    let mut stack: Vec<(String, &yaml_serde::Mapping)> = vec![(String::new(), &top)];
    while let Some((prefix, map)) = stack.pop() {
        for (k, v) in map {
            let key = k
                .as_str()
                .ok_or_else(|| format!("{}: a key is not a string", path.display()))?;
            let full = if prefix.is_empty() {
                key.to_string()
            } else {
                format!("{prefix}/{key}")
            };
            let yaml_serde::Value::Mapping(inner) = v else {
                continue;
            };
            if let Some(yaml_serde::Value::Mapping(params)) = inner.get("ros__parameters") {
                if matches(&full) {
                    flatten_params(params, "", &mut out)
                        .map_err(|e| format!("{}: node '{full}': {e}", path.display()))?;
                }
            } else {
                stack.push((full, inner));
            }
        }
    }
    Ok(out)
}

/// Nested parameter mappings (`a: {b: 1}`) are dotted names (`a.b`), as in rclcpp.
fn flatten_params(
    map: &yaml_serde::Mapping,
    prefix: &str,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), String> {
    for (k, v) in map {
        let key = k.as_str().ok_or("a parameter name is not a string")?;
        let name = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        match v {
            yaml_serde::Value::Mapping(m) => flatten_params(m, &name, out)?,
            v => out.push((
                name.clone(),
                yaml_value(v).map_err(|e| format!("parameter '{name}': {e}"))?,
            )),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_file_matching() {
        let dir = std::env::temp_dir().join(format!("loopdyn-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(&f, "/**:\n  ros__parameters:\n    gravity: [0.0, 0.0, -1.0]\nloopdyn:\n  ros__parameters:\n    acceleration_source: central\nrobot:\n  loopdyn:\n    ros__parameters:\n      joint_states_depth: 7\nother:\n  ros__parameters:\n    x: 1\n").unwrap();
        let p = read_params_file(&f, "/loopdyn").unwrap();
        assert!(p.contains(&(
            "gravity".into(),
            ParameterValue::DoubleArray(vec![0.0, 0.0, -1.0])
        )));
        assert!(p.contains(&(
            "acceleration_source".into(),
            ParameterValue::String("central".into())
        )));
        assert_eq!(p.len(), 2);
        let p = read_params_file(&f, "/robot/loopdyn").unwrap();
        assert!(p.contains(&("joint_states_depth".into(), ParameterValue::Integer(7))));
        assert!(!p.iter().any(|(n, _)| n == "acceleration_source"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_shipped_parameter_file_applies() {
        let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg_config/loopdyn.yaml");
        let p = read_params_file(&f, "/loopdyn").unwrap();
        assert_eq!(p.len(), 12);
        let mut s = Settings::default();
        for (n, v) in &p {
            s.apply(n, v).unwrap();
        }
        assert_eq!(s.sensitivity_parameters.as_ref().unwrap().len(), 5);
        assert_eq!(s.urdf_path, "urdf/five_link.urdf");
    }

    #[test]
    fn checks() {
        let mut s = Settings::default();
        assert!(
            s.apply("gravity", &ParameterValue::DoubleArray(vec![0.0, 1.0]))
                .unwrap_err()
                .contains("three")
        );
        assert!(
            s.apply(
                "acceleration_source",
                &ParameterValue::String("forward".into())
            )
            .unwrap_err()
            .contains("not one of")
        );
        assert!(
            s.apply("joint_states_depth", &ParameterValue::Integer(0))
                .is_err()
        );
        assert!(
            s.apply("publish_tree_joint_states", &ParameterValue::Integer(1))
                .unwrap_err()
                .contains("boolean")
        );
        assert!(
            s.apply("nope", &ParameterValue::Integer(1))
                .unwrap_err()
                .contains("not a parameter")
        );
        let huge = ParameterValue::DoubleArray(vec![0.0, 0.0, 1e308]);
        assert!(
            s.apply("gravity", &huge)
                .unwrap_err()
                .contains("norm at most")
        );
        s.apply("gravity", &ParameterValue::IntegerArray(vec![0, 0, -10]))
            .unwrap();
        assert_eq!(s.gravity, [0.0, 0.0, -10.0]);
        for bad in [0, 100_001] {
            let e = s
                .apply("residual_window", &ParameterValue::Integer(bad))
                .unwrap_err();
            assert!(e.contains("1 to 100000"), "{e}");
        }
        s.apply("residual_window", &ParameterValue::Integer(100_000))
            .unwrap();
        assert_eq!(s.residual_window, 100_000);
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = s
                .apply("residual_rms_warn", &ParameterValue::Double(bad))
                .unwrap_err();
            assert!(e.contains("finite number ≥ 0"), "{e}");
        }
        assert!(
            s.apply("residual_rms_warn", &ParameterValue::String("1".into()))
                .unwrap_err()
                .contains("a double")
        );
        s.apply("residual_rms_warn", &ParameterValue::Integer(2))
            .unwrap();
        assert_eq!(s.residual_rms_warn, 2.0);
    }
}
