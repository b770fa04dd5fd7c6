//! `loopdyn solve`: closed-chain torques, torque and trajectory sensitivities from a CSV of states.

use std::path::Path;

use super::{Error, Result, checked, emit, error::read, gravity_arg, load, progress, read_robot};
use crate::closure::{INEXACT_RESIDUAL, WARN_CONDITION};
use crate::io::bag::read_topic;
use crate::io::csv::{CsvError, Table, fmt_f64};
use crate::model::{Model, ParamId};
use crate::node::feedforward::{FeedforwardMode, with_effort};
use crate::node::messages::JointTrajectory;
use crate::node::processor::PASSIVE_TOLERANCE;
use crate::pipeline::Pipeline;
use crate::sensitivity::Integration;

/// `solve --trajectory`: every trajectory of a YAML file or a bag, with its efforts, as YAML.
pub(super) fn solve_trajectory(
    path: &Path,
    file: &Path,
    topic: &str,
    mode: &str,
    gravity: Option<Vec<f64>>,
) -> Result<()> {
    let mode = FeedforwardMode::parse(mode)
        .map_err(|e| Error::Argument(format!("--feedforward-mode: {e}")))?;
    let mut p = load(path, gravity)?;
    let src = file.display().to_string();
    let is_bag = file.is_dir() || file.extension().is_some_and(|e| e == "mcap" || e == "db3");
    let trajectories: Vec<JointTrajectory> = if is_bag {
        read_topic::<JointTrajectory>(file, topic)?
            .into_iter()
            .map(|(_, t)| t)
            .collect()
    } else {
        let text = read(file)?;
        let mut out = Vec::new();
        // Documents split at `---` lines, as `ros2 topic echo` ends every message; each is
        // read alone so that an error names its file line.
        let mut first = 1;
        let lines: Vec<&str> = text.lines().collect();
        for chunk in lines.split(|l| l.trim_end() == "---") {
            let start = first;
            first += chunk.len() + 1;
            let doc = chunk.join("\n");
            if doc
                .lines()
                .all(|l| l.trim().is_empty() || l.trim_start().starts_with('#'))
            {
                continue;
            }
            let t: JointTrajectory = yaml_serde::from_str(&doc).map_err(|e| {
                // The parser's location is the document's; say the file's.
                let text = e.to_string();
                let why = text.split(" at line ").next().unwrap_or(&text);
                Error::Yaml {
                    source: match e.location() {
                        Some(at) => format!("{src}:{}:{}", start + at.line() - 1, at.column()),
                        None => src.clone(),
                    },
                    message: format!("message {}: {why}", out.len()),
                }
            })?;
            out.push(t);
        }
        out
    };
    if trajectories.is_empty() {
        return Err(Error::Argument(if is_bag {
            format!("{src}: no message on {topic}")
        } else {
            format!("{src}: no trajectory")
        }));
    }
    let mut text = String::new();
    for (index, t) in trajectories.iter().enumerate() {
        let (out, passive) = with_effort(&mut p, mode, t).map_err(|error| Error::Trajectory {
            source: src.clone(),
            index,
            error,
        })?;
        text.push_str(&yaml_serde::to_string(&out).map_err(|e| Error::Yaml {
            source: src.clone(),
            message: e.to_string(),
        })?);
        text.push_str("---\n");
        if passive > PASSIVE_TOLERANCE {
            eprintln!(
                "warning: {src}: trajectory {index}: given passive joint positions are up to {passive:.3e} from the loop's solution (tolerance {PASSIVE_TOLERANCE:e}); they are printed as given"
            );
        }
    }
    emit(&text);
    Ok(())
}

pub(super) fn solve(
    path: &Path,
    states: &Path,
    params: &[String],
    gravity: Option<Vec<f64>>,
    trajectory: bool,
) -> Result<()> {
    let d = read_robot(path)?;
    let g = gravity_arg(gravity)?;
    let ids = ParamId::parse_list(&d, params)?;
    if trajectory && ids.is_empty() {
        return Err(Error::Argument(
            "--trajectory-sensitivity needs --params".into(),
        ));
    }
    let mut p = checked(Pipeline::new(Model::with_gravity(&d, g)?, &ids)?)?;
    let mut sigma = if trajectory {
        Some(
            p.streaming_trajectory(Integration::OFFLINE)
                .map_err(crate::pipeline::SetupError::from)?,
        )
    } else {
        None
    };
    let src = states.display().to_string();
    let table = Table::parse(&read(states)?, &src)?;
    let m = p.model();
    let col_err = |c: &str, why: String| CsvError {
        source: src.clone(),
        line: 1,
        column: Some(c.to_string()),
        message: why,
    };

    let t_col = table.column("t").ok_or_else(|| CsvError {
        source: src.clone(),
        line: 1,
        column: None,
        message: "no column 't'".into(),
    })?;
    // Every column must be t or <q|dq|ddq>:<tree joint>.
    let mut passive_cols: Vec<(usize, usize)> = Vec::new();
    for (ci, name) in table.header.iter().enumerate() {
        if ci == t_col {
            continue;
        }
        let Some((kind, joint)) = name.split_once(':') else {
            return Err(col_err(
                name,
                "expected t, q:<joint>, dq:<joint> or ddq:<joint>".into(),
            )
            .into());
        };
        if !["q", "dq", "ddq"].contains(&kind) {
            return Err(col_err(name, format!("unknown quantity '{kind}' (q, dq or ddq)")).into());
        }
        let i = match m.joint_index(joint) {
            Some(i) => i,
            None if d.joint(joint).is_some() => {
                return Err(col_err(name, format!("'{joint}' is a fixed joint")).into());
            }
            None => {
                return Err(col_err(
                    name,
                    format!("'{joint}' is not a joint of {}", path.display()),
                )
                .into());
            }
        };
        if !m.actuated().contains(&i) && kind == "q" {
            passive_cols.push((ci, i));
        }
    }
    let need = |kind: &str| -> Result<Vec<usize>> {
        m.actuated()
            .iter()
            .map(|&i| {
                let c = format!("{kind}:{}", m.joint_names()[i - 1]);
                table.column(&c).ok_or_else(|| {
                    Error::Csv(CsvError {
                        source: src.clone(),
                        line: 1,
                        column: None,
                        message: format!("missing column '{c}' (actuated joint)"),
                    })
                })
            })
            .collect()
    };
    let (qc, dqc, ddqc) = (need("q")?, need("dq")?, need("ddq")?);
    let act: Vec<String> = m.actuated_names();
    let tree_names = m.joint_names().to_vec();
    let solved: Vec<usize> = (1..=m.n()).filter(|i| !m.actuated().contains(i)).collect();

    let mut header = vec!["t".to_string()];
    header.extend(act.iter().map(|j| format!("tau:{j}")));
    header.extend(tree_names.iter().map(|j| format!("tree_tau:{j}")));
    for &i in &solved {
        header.push(format!("q:{}", tree_names[i - 1]));
        header.push(format!("dq:{}", tree_names[i - 1]));
    }
    for pname in params {
        header.extend(act.iter().map(|j| format!("eta:{pname}:{j}")));
    }
    if trajectory {
        for pname in params {
            header.extend(act.iter().map(|j| format!("sigma:{pname}:{j}")));
            header.extend(act.iter().map(|j| format!("dsigma:{pname}:{j}")));
        }
    }
    header.push("loop_condition".into());
    header.push("loop_residual".into());
    if !passive_cols.is_empty() {
        header.push("passive_deviation".into());
    }
    let mut out = String::new();
    out.push_str(&header.join(","));
    out.push('\n');
    let na = act.len();
    let (mut qa, mut qda, mut qdda) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let mut worst = 0.0f64;
    // Rows near a singular loop configuration; rows whose loops close in the least-squares
    // sense only.
    let mut ill = Tally::above(WARN_CONDITION);
    let mut inexact = Tally::above(INEXACT_RESIDUAL);
    let mut failure = None;
    let bar = progress::bar("solve", table.rows.len() as u64);
    let mut cells = Vec::new();
    for (row, &line) in table.rows.iter().zip(&table.lines) {
        bar.inc(1);
        for k in 0..na {
            qa[k] = row[qc[k]];
            qda[k] = row[dqc[k]];
            qdda[k] = row[ddqc[k]];
        }
        let t = row[t_col];
        p.step(&qa, &qda, &qdda).map_err(|error| Error::Row {
            source: src.clone(),
            line,
            t,
            error,
        })?;
        cells.clear();
        cells.push(t);
        cells.extend(p.tau_c());
        cells.extend(p.tau_tree());
        for &i in &solved {
            cells.push(p.q()[i - 1]);
            cells.push(p.qd()[i - 1]);
        }
        for k in 0..ids.len() {
            cells.extend((0..na).map(|a| p.eta()[(a, k)]));
        }
        if let Some(s) = sigma.as_mut() {
            if let Err(error) = s.push(t, (&qa, &qda, &qdda)) {
                failure = Some(Error::Integration {
                    source: src.clone(),
                    line: Some(line),
                    what: "trajectory sensitivity",
                    error,
                });
                break;
            }
            for k in 0..ids.len() {
                cells.extend((0..na).map(|a| s.sigma()[(a, k)]));
                cells.extend((0..na).map(|a| s.dsigma()[(a, k)]));
            }
        }
        let (condition, residual) = (p.loop_condition(), p.residual());
        ill.see(condition, line, t);
        inexact.see(residual, line, t);
        cells.push(condition);
        cells.push(residual);
        if !passive_cols.is_empty() {
            let dev = passive_cols
                .iter()
                .map(|&(c, i)| p.deviation(i, row[c]))
                .fold(0.0, f64::max);
            worst = worst.max(dev);
            cells.push(dev);
        }
        if let Some(k) = cells.iter().position(|v| !v.is_finite()) {
            failure = Some(Error::NonFinite {
                source: src.clone(),
                line,
                column: header[k].clone(),
            });
            break;
        }
        for (k, v) in cells.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            out.push_str(&fmt_f64(*v));
        }
        out.push('\n');
    }
    bar.finish_and_clear();
    emit(&out);
    if let Some(f) = failure {
        return Err(f);
    }
    if ill.count > 0 {
        let (ill, (c, line, t)) = (ill.count, ill.worst);
        eprintln!(
            "warning: {src}: {ill} rows are near a singular loop configuration (loop_condition above {WARN_CONDITION:e}; the worst, {c:.3e}, at line {line}, t = {t}): τ_c there carries a relative error of about loop_condition² × 1e-16"
        );
    }
    if inexact.count > 0 {
        let (inexact, (r, line, t)) = (inexact.count, inexact.worst);
        eprintln!(
            "warning: {src}: in {inexact} rows the loops close in the least-squares sense only (loop_residual above {INEXACT_RESIDUAL:e}; the worst, {r:.3e} m or rad, at line {line}, t = {t}): an over-constrained loop whose joints do not quite agree"
        );
    }
    if worst > 1e-6 {
        eprintln!(
            "warning: {src}: given passive positions are up to {worst:.3e} from the closure solution"
        );
    }
    Ok(())
}

/// Rows of `solve` whose value is past a warning threshold, and the worst row's
/// (value, line, t).
struct Tally {
    threshold: f64,
    count: usize,
    worst: (f64, usize, f64),
}

impl Tally {
    fn above(threshold: f64) -> Self {
        Tally {
            threshold,
            count: 0,
            worst: (0.0, 0, 0.0),
        }
    }

    fn see(&mut self, v: f64, line: usize, t: f64) {
        if v > self.threshold {
            self.count += 1;
        }
        if v > self.worst.0 {
            self.worst = (v, line, t);
        }
    }
}
