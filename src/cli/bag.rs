//! `loopdyn bag`: what the node computes, on a recorded bag, offline — the same processor, the
//! same topic names, types and headers, no DDS.

use std::path::Path;

use super::{Error, Result, progress};
use crate::io::bag::{BagError, BagWriter, read_topic};
use crate::node::Outcome;
use crate::node::messages::{JointState, Time};
use crate::node::names::Names;
use crate::node::robot::{RESIDUAL, TORQUE, TRAJECTORY, description, processor, sensitivity_topic};
use crate::node::settings::{Settings, read_params_file};
use crate::node::stats::Stats;

const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

pub(super) fn bag(
    input: &Path,
    output: &Path,
    params_file: Option<&Path>,
    node: &str,
    namespace: &str,
) -> Result<()> {
    let names = Names::new(node, namespace, Vec::new()).map_err(Error::Argument)?;
    let mut settings = Settings::default();
    if let Some(f) = params_file {
        let file_error = |e: String| Error::Argument(format!("{}: {e}", f.display()));
        for (name, v) in read_params_file(f, &names.fully_qualified()).map_err(Error::Argument)? {
            settings.apply(&name, &v).map_err(file_error)?;
        }
    }
    let d = description(&settings)?.ok_or_else(|| {
        Error::Argument("no robot: set urdf_path or robot_description in the parameter file".into())
    })?;
    for w in d.warnings() {
        eprintln!("warning: {w}");
    }
    let mut proc = processor(&d, &settings)?;
    if let Some(note) = proc.pipeline.reference_note() {
        eprintln!("warning: {}: {note}", d.source());
    }
    let input_topic = names.resolve("joint_states").map_err(Error::Argument)?;
    let messages: Vec<(u64, JointState)> = read_topic(input, &input_topic)?;
    if messages.is_empty() {
        return Err(Error::Bag(BagError {
            path: input.display().to_string(),
            message: format!("no messages on {input_topic}"),
        }));
    }
    let topic = |t: &str| names.resolve(t).map_err(Error::Argument);
    let (torques, tree, residual, diagnostics) = (
        topic("~/torques")?,
        topic("~/tree_joint_states")?,
        topic(RESIDUAL)?,
        topic("/diagnostics")?,
    );
    let topics = |prefix: &str| -> Result<Vec<String>> {
        let params = proc.pipeline.parameters().iter();
        params
            .map(|p| topic(&sensitivity_topic(prefix, &d, p)))
            .collect()
    };
    let (sens, traj) = (topics(TORQUE)?, topics(TRAJECTORY)?);

    let mut out = BagWriter::create(output)?;
    let mut stats = Stats::default();
    let bar = progress::bar(&input.display().to_string(), messages.len() as u64);
    let mut next_report = messages[0].0;
    for (k, (log_time, msg)) in messages.iter().enumerate() {
        bar.inc(1);
        let started = std::time::Instant::now();
        let result = proc.process(msg);
        stats.count(&result, &proc, started.elapsed());
        if let Ok(Outcome::Published) = result {
            out.write(&torques, JOINT_STATE, *log_time, &proc.torques)?;
            if settings.publish_tree_joint_states {
                out.write(&tree, JOINT_STATE, *log_time, &proc.tree)?;
            }
            if let Some(r) = proc.residual() {
                out.write(&residual, JOINT_STATE, *log_time, r)?;
            }
            for (t, m) in sens.iter().zip(&proc.sensitivity) {
                out.write(t, JOINT_STATE, *log_time, m)?;
            }
            if let (Some(tr), true) = (proc.trajectory.as_ref(), proc.trajectory_ready) {
                for (t, m) in traj.iter().zip(&tr.messages) {
                    out.write(t, JOINT_STATE, *log_time, m)?;
                }
            }
        }
        // /diagnostics once a second of bag time, as the node does in wall time.
        if *log_time >= next_report || k + 1 == messages.len() {
            let report = stats.report(
                Time::from_nanos(*log_time as i64),
                &names.fully_qualified(),
                d.name(),
                Some(&proc),
                settings.residual_rms_warn,
            );
            out.write(
                &diagnostics,
                "diagnostic_msgs/msg/DiagnosticArray",
                *log_time,
                &report,
            )?;
            next_report = log_time + 1_000_000_000;
        }
    }
    bar.finish_and_clear();
    out.finish()?;
    eprintln!(
        "{}: {} messages in, {} published, {} priming, {} rejected → {}",
        input.display(),
        stats.received,
        stats.published,
        stats.primed,
        stats.rejected_total(),
        output.display()
    );
    Ok(())
}
