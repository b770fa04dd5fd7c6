//! `loopdyn solve`: closed-chain torques, torque and trajectory sensitivities from a CSV of states.

use std::path::Path;

use crate::{Result, emit, gravity_arg};
use loopdyn::io::csv::{Table, fmt_f64};
use loopdyn::model::{Description, ParamId};
use loopdyn::pipeline::Pipeline;
use loopdyn::sensitivity::TrajectorySensitivity;
use loopdyn::sensitivity::trajectory::hermite5;

pub fn solve(
    path: &Path,
    states: &Path,
    params: &[String],
    gravity: Option<Vec<f64>>,
    trajectory: bool,
) -> Result<()> {
    let d = Description::from_file(path).map_err(|e| e.to_string())?;
    let g = gravity_arg(gravity)?;
    let ids = ParamId::parse_list(&d, params)?;
    if trajectory && ids.is_empty() {
        return Err("--trajectory-sensitivity needs --params".into());
    }
    let mut p = Pipeline::new(d, g, &ids).map_err(|e| e.to_string())?;
    // The sensitivity ODE runs its own copy of the pipeline: its stages visit times between rows.
    let mut sigma = if trajectory {
        let p2 = Pipeline::new(p.description.clone(), g, &ids).map_err(|e| e.to_string())?;
        let ts = TrajectorySensitivity::new(&p2).map_err(|e| e.to_string())?;
        Some((p2, ts))
    } else {
        None
    };
    let src = states.display().to_string();
    let text = std::fs::read_to_string(states).map_err(|e| format!("{src}: cannot read: {e}"))?;
    let table = Table::parse(&text, &src).map_err(|e| e.to_string())?;
    let m = &p.model;
    let col_err = |c: &str, why: String| format!("{src}:1: column '{c}': {why}");

    let t_col = table
        .column("t")
        .ok_or_else(|| format!("{src}:1: no column 't'"))?;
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
            ));
        };
        if !["q", "dq", "ddq"].contains(&kind) {
            return Err(col_err(
                name,
                format!("unknown quantity '{kind}' (q, dq or ddq)"),
            ));
        }
        let i = match m.joint_index(joint) {
            Some(i) => i,
            None if p.description.joint(joint).is_some() => {
                return Err(col_err(name, format!("'{joint}' is a fixed joint")));
            }
            None => {
                return Err(col_err(
                    name,
                    format!("'{joint}' is not a joint of {}", path.display()),
                ));
            }
        };
        if !m.closure.actuated.contains(&i) && kind == "q" {
            passive_cols.push((ci, i));
        }
    }
    let need = |kind: &str| -> Result<Vec<usize>> {
        m.closure
            .actuated
            .iter()
            .map(|&i| {
                let c = format!("{kind}:{}", m.joint_names[i]);
                table
                    .column(&c)
                    .ok_or_else(|| format!("{src}:1: missing column '{c}' (actuated joint)"))
            })
            .collect()
    };
    let (qc, dqc, ddqc) = (need("q")?, need("dq")?, need("ddq")?);
    let act: Vec<String> = m.actuated_names();
    let solved: Vec<usize> = (1..=m.n())
        .filter(|i| !m.closure.actuated.contains(i))
        .collect();

    let mut header = vec!["t".to_string()];
    header.extend(act.iter().map(|j| format!("tau:{j}")));
    header.extend(m.joint_names[1..].iter().map(|j| format!("tree_tau:{j}")));
    for &i in &solved {
        header.push(format!("q:{}", m.joint_names[i]));
        header.push(format!("dq:{}", m.joint_names[i]));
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
    if !passive_cols.is_empty() {
        header.push("passive_deviation".into());
    }
    let mut out = String::new();
    out.push_str(&header.join(","));
    out.push('\n');
    let na = act.len();
    let (mut qa, mut qda, mut qdda) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let mut worst = 0.0f64;
    let mut failure = None;
    let mut prev: Option<(f64, Vec<[f64; 3]>)> = None;
    for (row, line) in table.rows.iter().zip(&table.lines) {
        for k in 0..na {
            qa[k] = row[qc[k]];
            qda[k] = row[dqc[k]];
            qdda[k] = row[ddqc[k]];
        }
        p.step(&qa, &qda, &qdda)
            .map_err(|e| format!("{src}:{line}: t = {}: {e}", row[t_col]))?;
        let mut cells = vec![row[t_col]];
        cells.extend(&p.tau_c);
        cells.extend(&p.tau_tree);
        for &i in &solved {
            cells.push(p.cws.q[i - 1]);
            cells.push(p.cws.qd[i - 1]);
        }
        for k in 0..ids.len() {
            cells.extend((0..na).map(|a| p.sensitivity.eta[(a, k)]));
        }
        if let Some((p2, ts)) = sigma.as_mut() {
            // σ from the previous row to this one, along the quintic Hermite interpolant of
            // the rows' (q, q̇, q̈): exact positions, velocities and accelerations at the rows.
            let t = row[t_col];
            let here: Vec<[f64; 3]> = (0..na).map(|k| [qa[k], qda[k], qdda[k]]).collect();
            if let Some((t0, there)) = &prev {
                let (t0, there) = (*t0, there.clone());
                if t <= t0 {
                    return Err(format!(
                        "{src}:{line}: t = {t} does not increase (--trajectory-sensitivity integrates over t)"
                    ));
                }
                let mut nominal = |s: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]| {
                    for k in 0..na {
                        let [x, dx, ddx] = hermite5(t0, t, there[k], here[k], s);
                        (q[k], v[k], a[k]) = (x, dx, ddx);
                    }
                };
                if let Err(e) = ts.advance(p2, &mut nominal, t0, t) {
                    failure = Some(format!("{src}:{line}: trajectory sensitivity stopped {e}"));
                    break;
                }
            }
            prev = Some((t, here));
            for k in 0..ids.len() {
                cells.extend((0..na).map(|a| ts.sigma[(a, k)]));
                cells.extend((0..na).map(|a| ts.dsigma[(a, k)]));
            }
        }
        if !passive_cols.is_empty() {
            let dev = passive_cols
                .iter()
                .map(|&(c, i)| p.deviation(i, row[c]))
                .fold(0.0, f64::max);
            worst = worst.max(dev);
            cells.push(dev);
        }
        out.push_str(
            &cells
                .iter()
                .map(|v| fmt_f64(*v))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    emit(&out);
    if let Some(f) = failure {
        return Err(f);
    }
    if worst > 1e-6 {
        eprintln!(
            "warning: {src}: given passive positions are up to {worst:.3e} from the closure solution"
        );
    }
    Ok(())
}
