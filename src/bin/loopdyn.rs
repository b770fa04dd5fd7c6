//! `loopdyn`: inspect a robot, solve closed-chain inverse dynamics and sensitivities from CSV,
//! and print the tree's dynamic terms.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use nalgebra::DMatrix;
use serde_json::json;

use loopdyn::dynamics::{Workspace, bias_and_gravity, crba, regressor, rnea};
use loopdyn::io::csv::{Table, fmt_f64};
use loopdyn::model::parameters::INERTIAL_KINDS;
use loopdyn::model::{DEFAULT_GRAVITY, Description, JointType, Model, ParamId};
use loopdyn::pipeline::Pipeline;
use loopdyn::spatial::N_INERTIAL;

#[derive(Parser)]
#[command(
    name = "loopdyn",
    version,
    about = "Inverse dynamics and sensitivities of robots with closed kinematic chains"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Links, joints (actuated / passive / coupled / fixed), the FATHER array, loops and parameter names.
    Inspect {
        urdf: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Closed-chain torques τ_c = Wᵀτ and torque sensitivities for every row of a CSV of states.
    Solve {
        urdf: PathBuf,
        /// CSV with columns t, q:<joint>, dq:<joint>, ddq:<joint> for the actuated joints.
        #[arg(long)]
        states: PathBuf,
        /// Parameters for eta columns, comma-separated (e.g. link2/mass,joint3/origin_x).
        #[arg(long, value_delimiter = ',')]
        params: Vec<String>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
    },
    /// The open tree's terms at one state, as JSON: τ (RNEA), D (CRBA), C, G and the regressor.
    Terms {
        urdf: PathBuf,
        /// Every tree joint's position, in `inspect`'s tree order, comma-separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        dq: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        ddq: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { urdf, json } => inspect(&urdf, json),
        Command::Solve {
            urdf,
            states,
            params,
            gravity,
        } => solve(&urdf, &states, &params, gravity),
        Command::Terms {
            urdf,
            q,
            dq,
            ddq,
            gravity,
        } => terms(&urdf, &q, &dq, &ddq, gravity),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

type Result<T> = std::result::Result<T, String>;

/// Writes to stdout; a closed pipe (`loopdyn inspect | head`) is not an error.
fn emit(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

fn load(path: &Path, gravity: Option<Vec<f64>>) -> Result<(Description, Model, [f64; 3])> {
    let d = Description::from_file(path).map_err(|e| e.to_string())?;
    let g = gravity_arg(gravity)?;
    let m = Model::with_gravity(&d, g).map_err(|e| e.to_string())?;
    Ok((d, m, g))
}

fn gravity_arg(gravity: Option<Vec<f64>>) -> Result<[f64; 3]> {
    match gravity {
        None => Ok(DEFAULT_GRAVITY),
        Some(g) if g.len() == 3 && g.iter().all(|v| v.is_finite()) => Ok([g[0], g[1], g[2]]),
        Some(g) => Err(format!(
            "--gravity takes three finite numbers X,Y,Z (got {g:?})"
        )),
    }
}

fn role(m: &Model, i: usize) -> &'static str {
    let c = &m.closure;
    if c.actuated.contains(&i) {
        "actuated"
    } else if c.passive.contains(&i) {
        "passive"
    } else {
        "coupled"
    }
}

fn inspect(path: &Path, as_json: bool) -> Result<()> {
    let (d, m, _) = load(path, None)?;
    let n = m.n();
    let father: Vec<i64> = (0..=n)
        .map(|i| if i == 0 { -1 } else { m.father[i] as i64 })
        .collect();
    let numbered: Vec<String> = (0..=n)
        .map(|i| {
            if i == 0 {
                d.links[m.topology.root].name.clone()
            } else {
                d.links[d.joints[m.topology.joint[i]].child].name.clone()
            }
        })
        .collect();
    let params: Vec<String> = ParamId::all(&d).iter().map(|p| p.name(&d)).collect();
    let joints: Vec<_> = d
        .joints
        .iter()
        .map(|j| {
            let number = m.joint_index(&j.name);
            json!({
                "name": j.name,
                "type": j.kind,
                "role": number.map_or("fixed", |i| role(&m, i)),
                "number": number,
                "parent": d.links[j.parent].name,
                "child": d.links[j.child].name,
            })
        })
        .collect();
    let links: Vec<_> = d
        .links
        .iter()
        .enumerate()
        .map(|(l, link)| json!({"name": link.name, "number": m.link_frame[l].0, "mass": link.inertial.as_ref().map(|i| i.mass)}))
        .collect();
    let loops: Vec<_> = d
        .annotation
        .loops
        .iter()
        .map(|l| json!({"name": l.name, "type": l.kind, "parent": l.parent.link, "child": l.child.link}))
        .collect();
    let couplings: Vec<_> = m
        .closure
        .coupled
        .iter()
        .map(|c| {
            let indep: Vec<usize> = m.closure.independent().collect();
            let terms: Vec<_> = c
                .coef
                .iter()
                .zip(&indep)
                .filter(|(k, _)| **k != 0.0)
                .map(|(k, &j)| json!({"joint": m.joint_names[j], "coefficient": k}))
                .collect();
            json!({"joint": m.joint_names[c.joint], "offset": c.offset, "terms": terms})
        })
        .collect();
    let mut o = String::new();
    let names = |js: &[usize]| {
        js.iter()
            .map(|&j| m.joint_names[j].clone())
            .collect::<Vec<_>>()
    };
    if as_json {
        let out = json!({
            "robot": d.name,
            "father": father,
            "numbered_links": numbered,
            "tree_joints": m.joint_names[1..].to_vec(),
            "actuated": names(&m.closure.actuated),
            "passive": names(&m.closure.passive),
            "links": links,
            "joints": joints,
            "loops": loops,
            "couplings": couplings,
            "parameters": params,
        });
        emit(&(serde_json::to_string_pretty(&out).expect("JSON of plain values") + "\n"));
        return Ok(());
    }
    let _ = writeln!(
        o,
        "robot '{}': {} links, {} tree joints ({} actuated, {} passive, {} coupled)",
        d.name,
        d.links.len(),
        n,
        m.closure.actuated.len(),
        m.closure.passive.len(),
        m.closure.coupled.len()
    );
    let _ = writeln!(
        o,
        "\nFATHER array (the paper's Table 1; link 0 is the base):"
    );
    let w = numbered.iter().map(|s| s.len()).max().unwrap_or(4).max(6);
    let _ = write!(o, "{:<8}", "link");
    (0..=n).for_each(|i| {
        let _ = write!(o, "{i:>4}");
    });
    let _ = write!(o, "\n{:<8}", "FATHER");
    father.iter().for_each(|f| {
        let _ = write!(o, "{f:>4}");
    });
    let _ = writeln!(o, "\n");
    let _ = writeln!(o, "{:>3}  {:<w$}  {:<w$}  role", "#", "link", "joint");
    for i in 0..=n {
        let (j, r) = if i == 0 {
            ("(base)".to_string(), "")
        } else {
            (m.joint_names[i].clone(), role(&m, i))
        };
        let _ = writeln!(o, "{i:>3}  {:<w$}  {:<w$}  {r}", numbered[i], j);
    }
    let fixed: Vec<&str> = d
        .joints
        .iter()
        .filter(|j| j.kind == JointType::Fixed)
        .map(|j| j.name.as_str())
        .collect();
    if !fixed.is_empty() {
        let _ = writeln!(
            o,
            "fixed joints (folded into their parent link): {}",
            fixed.join(", ")
        );
    }
    for l in &d.annotation.loops {
        let _ = writeln!(
            o,
            "loop joint '{}' ({:?}): {} ↔ {}",
            l.name, l.kind, l.parent.link, l.child.link
        );
    }
    for c in &couplings {
        let _ = writeln!(o, "coupling: {c}");
    }
    let _ = writeln!(o, "\nparameters ({}):", params.len());
    for p in &params {
        let _ = writeln!(o, "  {p}");
    }
    emit(&o);
    Ok(())
}

fn solve(path: &Path, states: &Path, params: &[String], gravity: Option<Vec<f64>>) -> Result<()> {
    let d = Description::from_file(path).map_err(|e| e.to_string())?;
    let g = gravity_arg(gravity)?;
    let ids = ParamId::parse_list(&d, params)?;
    let mut p = Pipeline::new(d, g, &ids).map_err(|e| e.to_string())?;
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
    let act: Vec<String> = m
        .closure
        .actuated
        .iter()
        .map(|&i| m.joint_names[i].clone())
        .collect();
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
    if !passive_cols.is_empty() {
        header.push("passive_deviation".into());
    }
    let mut out = String::new();
    out.push_str(&header.join(","));
    out.push('\n');
    let na = act.len();
    let (mut qa, mut qda, mut qdda) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let mut worst = 0.0f64;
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
    if worst > 1e-6 {
        eprintln!(
            "warning: {src}: given passive positions are up to {worst:.3e} from the closure solution"
        );
    }
    Ok(())
}

fn terms(path: &Path, q: &[f64], dq: &[f64], ddq: &[f64], gravity: Option<Vec<f64>>) -> Result<()> {
    let (d, m, _) = load(path, gravity)?;
    let n = m.n();
    for (name, v) in [("--q", q), ("--dq", dq), ("--ddq", ddq)] {
        if v.len() != n {
            return Err(format!(
                "{name} has {} values; the tree has {n} joints ({})",
                v.len(),
                m.joint_names[1..].join(", ")
            ));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("{name} has a non-finite value"));
        }
    }
    let mut ws = Workspace::new(&m);
    let mut tau = vec![0.0; n];
    rnea(&m, &mut ws, q, dq, ddq, &m.gravity, &mut tau);
    let mut dm = DMatrix::zeros(n, n);
    crba(&m, &mut ws, q, &mut dm);
    let (mut c, mut g) = (vec![0.0; n], vec![0.0; n]);
    bias_and_gravity(&m, &mut ws, q, dq, &mut c, &mut g);
    let mut y = DMatrix::zeros(n, N_INERTIAL * n);
    regressor(&m, &mut ws, q, dq, ddq, &m.gravity, &mut y);
    let rows = |a: &DMatrix<f64>| {
        (0..a.nrows())
            .map(|i| a.row(i).iter().copied().collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let columns: Vec<String> = (1..=n)
        .flat_map(|i| {
            let link = d.links[d.joints[m.topology.joint[i]].child].name.clone();
            [
                "m", "hx", "hy", "hz", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
            ]
            .map(move |k| format!("{link}/{k}"))
        })
        .collect();
    let _ = INERTIAL_KINDS;
    let out = json!({
        "joints": m.joint_names[1..].to_vec(),
        "tau": tau, "D": rows(&dm), "C": c, "G": g,
        "regressor": rows(&y), "regressor_columns": columns,
        "inertial_parameters": (1..=n).flat_map(|i| m.inertia[i].to_params()).collect::<Vec<f64>>(),
    });
    emit(&(serde_json::to_string(&out).expect("JSON of plain values") + "\n"));
    Ok(())
}
