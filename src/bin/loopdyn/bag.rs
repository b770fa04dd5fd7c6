//! `loopdyn bag`: what the node computes, on a recorded bag, offline — the same processor, the
//! same topic names, types and headers, no DDS.

use std::io::IsTerminal;
use std::path::Path;

use crate::Result;
use loopdyn::io::bag::{BagWriter, read_topic};
use loopdyn::node::diagnostics::Stats;
use loopdyn::node::messages::{JointState, Time};
use loopdyn::node::names::Names;
use loopdyn::node::params::{Settings, read_params_file};
use loopdyn::node::processor::Outcome;
use loopdyn::node::setup::{TORQUE, TRAJECTORY, build_processor, load, sensitivity_topic};

const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

pub fn bag(
    input: &Path,
    output: &Path,
    params_file: Option<&Path>,
    node: &str,
    namespace: &str,
) -> Result<()> {
    let names = Names::new(node, namespace, Vec::new())?;
    let mut settings = Settings::default();
    if let Some(f) = params_file {
        for (name, v) in read_params_file(f, &names.fully_qualified())? {
            settings
                .apply(&name, &v)
                .map_err(|e| format!("{}: {e}", f.display()))?;
        }
    }
    let d = load(&settings)?
        .ok_or("no robot: set urdf_path or robot_description in the parameter file")?;
    let mut proc = build_processor(&d, &settings)?;
    let input_topic = names.resolve("joint_states")?;
    let messages: Vec<(u64, JointState)> =
        read_topic(input, &input_topic).map_err(|e| format!("{}: {e}", input.display()))?;
    if messages.is_empty() {
        return Err(format!("{}: no messages on {input_topic}", input.display()));
    }
    let topic = |t: &str| names.resolve(t);
    let (torques, tree, diagnostics) = (
        topic("~/torques")?,
        topic("~/tree_joint_states")?,
        topic("/diagnostics")?,
    );
    let sens: Vec<String> = proc
        .pipeline
        .sensitivity
        .params
        .iter()
        .map(|p| topic(&sensitivity_topic(TORQUE, &d, p)))
        .collect::<Result<_>>()?;
    let traj: Vec<String> = proc
        .pipeline
        .sensitivity
        .params
        .iter()
        .map(|p| topic(&sensitivity_topic(TRAJECTORY, &d, p)))
        .collect::<Result<_>>()?;

    let mut out = BagWriter::create(output)?;
    let mut stats = Stats::default();
    let progress = std::io::stderr().is_terminal() && messages.len() > 10_000;
    let mut next_report = messages[0].0;
    for (k, (log_time, msg)) in messages.iter().enumerate() {
        if let Ok(Outcome::Published) = stats.process(&mut proc, msg) {
            out.write(&torques, JOINT_STATE, *log_time, &proc.torques)?;
            if settings.publish_tree_joint_states {
                out.write(&tree, JOINT_STATE, *log_time, &proc.tree)?;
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
                &d.name,
                Some(&proc),
            );
            out.write(
                &diagnostics,
                "diagnostic_msgs/msg/DiagnosticArray",
                *log_time,
                &report,
            )?;
            next_report = log_time + 1_000_000_000;
        }
        if progress && k % (messages.len() / 100) == 0 {
            eprint!(
                "\r{}: {:3}% ({k}/{})",
                input.display(),
                100 * k / messages.len(),
                messages.len()
            );
        }
    }
    if progress {
        eprintln!();
    }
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
