//! From settings to a ready [`Processor`]: loading the robot and naming the sensitivity topics.
//! Shared by the node and the offline bag tool, so both compute and name the same things.

use super::names::token;
use super::params::Settings;
use super::processor::Processor;
use crate::model::{Description, ParamId};
use crate::pipeline::Pipeline;

/// The topic of a sensitivity parameter: `~/<prefix>/<owner>/<kind>` (prefix
/// `torque_sensitivity` or `trajectory_sensitivity`), the owner's name mapped by [`token`].
pub fn sensitivity_topic(prefix: &str, d: &Description, p: &ParamId) -> String {
    let name = p.name(d);
    let (owner, kind) = name
        .rsplit_once('/')
        .expect("parameter names are owner/kind");
    format!("~/{prefix}/{}/{kind}", token(owner))
}

pub const TORQUE: &str = "torque_sensitivity";
pub const TRAJECTORY: &str = "trajectory_sensitivity";

pub fn load(settings: &Settings) -> Result<Option<Description>, String> {
    if !settings.robot_description.is_empty() {
        return Description::from_str(&settings.robot_description, "robot_description (parameter)")
            .map(Some)
            .map_err(|e| e.to_string());
    }
    if !settings.urdf_path.is_empty() {
        return Description::from_file(std::path::Path::new(&settings.urdf_path))
            .map(Some)
            .map_err(|e| e.to_string());
    }
    Ok(None)
}

pub fn sensitivity_ids(d: &Description, settings: &Settings) -> Result<Vec<ParamId>, String> {
    match &settings.sensitivity_parameters {
        None => Ok(ParamId::masses(d)),
        Some(names) => ParamId::parse_list(d, names),
    }
}

pub fn build_processor(d: &Description, settings: &Settings) -> Result<Processor, String> {
    let ids = sensitivity_ids(d, settings)?;
    let mut topics: Vec<String> = ids
        .iter()
        .map(|p| sensitivity_topic(TORQUE, d, p))
        .collect();
    topics.sort();
    if let Some(w) = topics.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!(
            "two sensitivity parameters map to the topic {}",
            w[0]
        ));
    }
    let pipeline = Pipeline::new(d.clone(), settings.gravity, &ids).map_err(|e| e.to_string())?;
    let mut p = Processor::new(pipeline, settings.acceleration_source);
    p.set_trajectory_sensitivity(settings.trajectory_sensitivity)
        .map_err(|e| e.to_string())?;
    Ok(p)
}
