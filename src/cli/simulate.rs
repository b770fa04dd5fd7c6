//! `loopdyn simulate`: closed-chain forward dynamics under tabulated torques.

use std::path::Path;

use super::{Error, Result, checked, emit, error::read, gravity_arg, progress, read_robot};
use crate::io::csv::{CsvError, Table, fmt_f64};
use crate::model::{Model, ParamId};
use crate::ode::Tolerances;
use crate::pipeline::Pipeline;
use crate::simulation::simulate as integrate;

pub(super) fn simulate(
    path: &Path,
    torques: &Path,
    initial: &[String],
    overrides: &[String],
    gravity: Option<Vec<f64>>,
    rtol: f64,
    atol: f64,
) -> Result<()> {
    let mut d = read_robot(path)?;
    for o in overrides {
        let (name, value) = o.split_once('=').ok_or_else(|| {
            Error::Argument(format!("--params-override '{o}': expected <param>=<value>"))
        })?;
        let id = ParamId::parse(&d, name)?;
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                Error::Argument(format!(
                    "--params-override '{o}': '{value}' is not a finite number"
                ))
            })?;
        d = id.with_value(&d, v);
    }
    // An override is held to what the file itself would be.
    d.check_values()?;
    if !(rtol > 0.0 && atol > 0.0) {
        return Err(Error::Argument("--rtol and --atol must be positive".into()));
    }
    let mut p = checked(Pipeline::new(
        Model::with_gravity(&d, gravity_arg(gravity)?)?,
        &[],
    )?)?;
    let m = p.model();
    let act: Vec<String> = m.actuated_names();
    let na = act.len();
    let (mut q0, mut v0) = (vec![0.0; na], vec![0.0; na]);
    for item in initial {
        let argument = |why: String| Error::Argument(format!("--initial '{item}': {why}"));
        let (lhs, value) = item
            .split_once('=')
            .ok_or_else(|| argument("expected q:<joint>=<value> or dq:<joint>=<value>".into()))?;
        let (kind, joint) = lhs
            .split_once(':')
            .ok_or_else(|| argument("expected q:<joint> or dq:<joint>".into()))?;
        let k = act.iter().position(|j| j == joint).ok_or_else(|| {
            argument(format!(
                "'{joint}' is not an actuated joint ({})",
                act.join(", ")
            ))
        })?;
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| argument(format!("'{value}' is not a finite number")))?;
        match kind {
            "q" => q0[k] = v,
            "dq" => v0[k] = v,
            _ => return Err(argument(format!("'{kind}' is not q or dq"))),
        }
    }
    let src = torques.display().to_string();
    let table = Table::parse(&read(torques)?, &src)?;
    let csv_err = |line: usize, message: String| {
        Error::Csv(CsvError {
            source: src.clone(),
            line,
            column: None,
            message,
        })
    };
    let t_col = table
        .column("t")
        .ok_or_else(|| csv_err(1, "no column 't'".into()))?;
    let cols: Vec<usize> = act
        .iter()
        .map(|j| {
            table
                .column(&format!("tau:{j}"))
                .ok_or_else(|| csv_err(1, format!("missing column 'tau:{j}'")))
        })
        .collect::<Result<_>>()?;
    let times: Vec<f64> = table.rows.iter().map(|r| r[t_col]).collect();
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(csv_err(table.lines[k + 1], "t does not increase".into()));
    }
    if times.len() < 2 {
        return Err(csv_err(
            table.lines.last().copied().unwrap_or(1),
            "needs at least two rows".into(),
        ));
    }
    // Torques between rows: linear interpolation.
    let rows = &table.rows;
    let torque = |t: f64, tau: &mut [f64]| {
        let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
        let s = ((t - times[k - 1]) / (times[k] - times[k - 1])).clamp(0.0, 1.0);
        for (a, c) in cols.iter().enumerate() {
            tau[a] = rows[k - 1][*c] * (1.0 - s) + rows[k][*c] * s;
        }
    };
    let tol = Tolerances {
        rtol,
        atol,
        h_min: 1e-12 * (times[times.len() - 1] - times[0]).abs().max(1.0),
    };
    let bar = progress::bar("simulate", times.len() as u64);
    let mut torque = |t: f64, tau: &mut [f64]| {
        bar.set_position(times.partition_point(|&x| x <= t) as u64);
        torque(t, tau)
    };
    let states = integrate(&mut p, &mut torque, &q0, &v0, &times, &tol);
    bar.finish_and_clear();
    let mut columns = vec!["t".to_string()];
    columns.extend(act.iter().map(|j| format!("q:{j}")));
    columns.extend(act.iter().map(|j| format!("dq:{j}")));
    let mut out = columns.join(",");
    out.push('\n');
    let (states, result) = states;
    let mut failure = result.err().map(|error| Error::Integration {
        source: src.clone(),
        line: None,
        what: "simulation",
        error,
    });
    for ((t, s), &line) in times.iter().zip(&states).zip(&table.lines) {
        if let Some(k) = s.iter().position(|v| !v.is_finite()) {
            failure = Some(Error::NonFinite {
                source: src.clone(),
                line,
                column: columns[k + 1].clone(),
            });
            break;
        }
        out += &fmt_f64(*t);
        for v in s {
            out += ",";
            out += &fmt_f64(*v);
        }
        out.push('\n');
    }
    emit(&out);
    match failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
