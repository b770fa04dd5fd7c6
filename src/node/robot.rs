//! From settings to a ready [`Processor`]: loading the robot, checking it once, naming the
//! sensitivity topics. Shared by the node and the offline bag tool, so both compute and name the
//! same things.

use std::fmt;

use super::names::token;
use super::processor::Processor;
use super::settings::Settings;
use crate::model::{Description, Model, ModelError, ParamId, ParameterError};
use crate::pipeline::{Pipeline, SetupError};
use crate::sensitivity::UnusableParameter;

pub(crate) const TORQUE: &str = "torque_sensitivity";
pub(crate) const TRAJECTORY: &str = "trajectory_sensitivity";
/// Measured effort − τ_c, for samples whose message carries efforts.
pub(crate) const RESIDUAL: &str = "~/residual";

/// The topic of a sensitivity parameter: `~/<prefix>/<owner>/<kind>` (prefix [`TORQUE`] or
/// [`TRAJECTORY`]), the owner's name mapped by [`token`].
pub(crate) fn sensitivity_topic(prefix: &str, d: &Description, p: &ParamId) -> String {
    let name = p.name(d);
    let (owner, kind) = name
        .rsplit_once('/')
        .expect("parameter names are owner/kind");
    format!("~/{prefix}/{}/{kind}", token(owner))
}

/// Why the settings give no usable robot.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RobotError {
    Setup(SetupError),
    /// Two parameters whose topics would be the same.
    TopicClash(String),
    /// `effort_command_joints` that do not fit the robot.
    Feedforward(String),
    /// Loading and checking the robot took longer than this.
    #[cfg_attr(not(feature = "ros"), allow(dead_code))]
    TooSlow(std::time::Duration),
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobotError::Setup(e) => write!(f, "{e}"),
            RobotError::Feedforward(e) => write!(f, "{e}"),
            RobotError::TopicClash(t) => {
                write!(f, "two sensitivity parameters map to the topic {t}")
            }
            RobotError::TooSlow(limit) => write!(
                f,
                "loading and checking the robot took longer than {} s: refused (the running robot stays)",
                limit.as_secs_f64()
            ),
        }
    }
}

impl std::error::Error for RobotError {}

impl From<SetupError> for RobotError {
    fn from(e: SetupError) -> Self {
        RobotError::Setup(e)
    }
}
impl From<ModelError> for RobotError {
    fn from(e: ModelError) -> Self {
        RobotError::Setup(e.into())
    }
}
impl From<ParameterError> for RobotError {
    fn from(e: ParameterError) -> Self {
        RobotError::Setup(e.into())
    }
}
impl From<UnusableParameter> for RobotError {
    fn from(e: UnusableParameter) -> Self {
        RobotError::Setup(e.into())
    }
}

/// The robot description the settings name: `robot_description` text, else `urdf_path`, else
/// none (the node then waits for the `robot_description` topic).
pub(crate) fn description(settings: &Settings) -> Result<Option<Description>, ModelError> {
    let options = settings.read_options();
    if !settings.robot_description.is_empty() {
        return Description::from_str_with(
            &settings.robot_description,
            "robot_description (parameter)",
            &options,
        )
        .map(Some);
    }
    if !settings.urdf_path.is_empty() {
        let path = std::path::Path::new(&settings.urdf_path);
        return Description::from_file_with(path, &options).map(Some);
    }
    Ok(None)
}

/// The sensitivity parameters of the settings, for `d`.
pub(crate) fn sensitivity_ids(
    d: &Description,
    settings: &Settings,
) -> Result<Vec<ParamId>, ParameterError> {
    match &settings.sensitivity_parameters {
        None => Ok(ParamId::masses(d)),
        Some(names) => ParamId::parse_list(d, names),
    }
}

/// The processor for `d` under `settings`: the model built and its loops checked, once.
pub(crate) fn processor(d: &Description, settings: &Settings) -> Result<Processor, RobotError> {
    let ids = sensitivity_ids(d, settings)?;
    let mut topics: Vec<String> = ids
        .iter()
        .map(|p| sensitivity_topic(TORQUE, d, p))
        .collect();
    topics.sort();
    if let Some(w) = topics.windows(2).find(|w| w[0] == w[1]) {
        return Err(RobotError::TopicClash(w[0].clone()));
    }
    let pipeline = Pipeline::new(Model::with_gravity(d, settings.gravity)?, &ids)?;
    let mut p = Processor::new(pipeline, settings.acceleration_source);
    p.set_residual_window(settings.residual_window);
    p.set_trajectory_sensitivity(settings.trajectory_sensitivity)?;
    p.set_feedforward(
        &settings.effort_command_joints,
        !settings.effort_command_topic.is_empty(),
        settings.feedforward_mode,
    )
    .map_err(RobotError::Feedforward)?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::settings::ParameterValue;

    /// tests/sdf/four_bar.sdf without its `<loop:actuated>`: the node's reading parameters
    /// say what the file leaves open, as `--actuated` does; a URDF refuses them.
    #[test]
    fn reading_parameters_complete_an_sdf_model() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let four = std::fs::read_to_string(root.join("tests/sdf/four_bar.sdf")).unwrap();
        let open = four.replace("<loop:actuated joints=\"crank_joint\"/>", "");
        assert_ne!(open, four);
        let mut settings = Settings {
            robot_description: open,
            ..Settings::default()
        };
        let e = description(&settings).unwrap_err().to_string();
        assert!(e.contains("say which joints are driven"), "{e}");
        let crank = ParameterValue::StringArray(vec!["crank_joint".into()]);
        settings.apply("actuated_joints", &crank).unwrap();
        let d = description(&settings).unwrap().unwrap();
        let model = Model::new(&d).unwrap();
        assert_eq!(model.actuated_names(), ["crank_joint"]);
        assert!(settings.apply("fixed_base", &crank).is_err());
        // The bundled URDF with an SDF option: refused, not ignored.
        let mut urdf = Settings::default();
        urdf.apply("fixed_base", &ParameterValue::Boolean(true))
            .unwrap();
        assert!(description(&urdf).is_err());
    }
}
