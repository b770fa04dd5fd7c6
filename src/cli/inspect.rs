//! `loopdyn inspect`: the robot as loopdyn numbers it.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use super::error::Error;
use super::{Result, emit, gravity_arg};
use crate::identification::BaseParameters;
use crate::identification::base::short;
use crate::model::{DRIVE_KINDS, Description, JointDesc, JointType, Model, ParamId, Role};
use crate::pipeline::Pipeline;

fn role(m: &Model, i: usize) -> &'static str {
    match m.role(i) {
        Role::Actuated => "actuated",
        Role::Passive => "passive",
        Role::Coupled => "coupled",
    }
}

/// The drive terms joint `j`'s description states, by kind; `None` if it states none.
fn drive_terms(j: &JointDesc) -> Option<Vec<(&'static str, f64)>> {
    let terms: Vec<_> = (0..DRIVE_KINDS.len())
        .filter(|&k| j.drive.stated[k])
        .map(|k| (DRIVE_KINDS[k], j.drive.values[k]))
        .collect();
    (!terms.is_empty()).then_some(terms)
}

pub(super) fn inspect(
    path: &Path,
    as_json: bool,
    base_parameters: bool,
    gravity: Option<Vec<f64>>,
) -> Result<()> {
    // Warnings and how the reference was found go into the report, not (again) on stderr.
    let d = Description::from_file_with(path, &super::read_options())?;
    // Gravity decides which first moments torques determine: the base parameters depend on it.
    let p = Pipeline::new(Model::with_gravity(&d, gravity_arg(gravity)?)?, &[])?;
    let (d, m) = (p.description(), p.model());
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
    let params: Vec<String> = ParamId::all(d).iter().map(|p| p.name(d)).collect();
    let joints: Vec<_> = d
        .joints
        .iter()
        .map(|j| {
            let number = m.joint_index(&j.name);
            json!({
                "name": j.name,
                "type": j.kind,
                "role": number.map_or("fixed", |i| role(m, i)),
                "number": number,
                "parent": d.links[j.parent].name,
                "child": d.links[j.child].name,
                "drive": drive_terms(j).map(|terms| terms.into_iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>()),
            })
        })
        .collect();
    let links: Vec<_> = d
        .links
        .iter()
        .enumerate()
        .map(|(l, link)| json!({"name": link.name, "number": m.body_of_link(l), "mass": link.inertial.as_ref().map(|i| i.mass)}))
        .collect();
    let loops: Vec<_> = d
        .annotation
        .loops
        .iter()
        .map(|l| json!({"name": l.name, "type": l.kind, "parent": l.parent.link, "child": l.child.link}))
        .collect();
    let name = |j: usize| m.joint_names()[j - 1].clone();
    let couplings: Vec<_> = m
        .couplings()
        .into_iter()
        .map(|c| {
            let terms: Vec<_> = c
                .terms
                .into_iter()
                .map(|(j, k)| json!({"joint": name(j), "coefficient": k}))
                .collect();
            json!({"joint": name(c.joint), "offset": c.offset, "terms": terms})
        })
        .collect();
    let warnings: Vec<String> = d.warnings().iter().map(|w| w.to_string()).collect();
    let base = if base_parameters {
        Some(BaseParameters::of(m).map_err(|error| Error::Base {
            source: d.source().to_string(),
            error,
        })?)
    } else {
        None
    };
    let mut o = String::new();
    let names = |js: &[usize]| js.iter().map(|&j| name(j)).collect::<Vec<_>>();
    if as_json {
        let out = json!({
            "robot": d.name,
            "father": father,
            "numbered_links": numbered,
            "tree_joints": m.joint_names(),
            "actuated": names(m.actuated()),
            "passive": names(m.passive()),
            "links": links,
            "joints": joints,
            "loops": loops,
            "affine_closure": p.is_affine(),
            "couplings": couplings,
            "parameters": params,
            "warnings": warnings,
            "format": d.format(),
            "reference": m.joint_names().iter().zip(p.reference_q()).map(|(j, v)| (j.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "reference_note": p.reference_note(),
        });
        let mut out = out;
        if let Some(b) = &base {
            out["base_parameters"] = base_json(b);
        }
        emit(&(serde_json::to_string_pretty(&out).expect("JSON of plain values") + "\n"));
        return Ok(());
    }
    let _ = writeln!(
        o,
        "robot '{}' ({}): {} links, {} tree joints ({} actuated, {} passive, {} coupled)",
        d.name,
        d.format(),
        d.links.len(),
        n,
        m.actuated().len(),
        m.passive().len(),
        couplings.len()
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
            (name(i), role(m, i))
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
            "loop joint '{}' ({}): {} ↔ {}",
            l.name,
            format!("{:?}", l.kind).to_lowercase(),
            l.parent.link,
            l.child.link
        );
    }
    if p.is_affine() {
        let _ = writeln!(
            o,
            "the loops' solution is affine in the actuated joints (W constant): samples skip Newton's method"
        );
    }
    for c in &couplings {
        let _ = writeln!(o, "coupling: {c}");
    }
    for j in &d.joints {
        if let Some(terms) = drive_terms(j) {
            let terms: Vec<String> = terms.iter().map(|(k, v)| format!("{k} {v}")).collect();
            let _ = writeln!(o, "drive terms of '{}': {}", j.name, terms.join(", "));
        }
    }
    if let Some(note) = p.reference_note() {
        let _ = writeln!(o, "reference configuration: {note}");
    }
    if !warnings.is_empty() {
        let _ = writeln!(o, "\nwarnings (loaded as given):");
        for w in &warnings {
            let _ = writeln!(o, "  {w}");
        }
    }
    // One line per link or joint: `link2: mass com_x ...`.
    let _ = writeln!(o, "\nparameters ({}), as <owner>/<kind>:", params.len());
    let mut groups: Vec<(&str, Vec<&str>)> = Vec::new();
    let mut group_of = std::collections::HashMap::new();
    for p in &params {
        let (owner, kind) = p.rsplit_once('/').expect("parameter names are owner/kind");
        let g = *group_of.entry(owner).or_insert_with(|| {
            groups.push((owner, Vec::new()));
            groups.len() - 1
        });
        groups[g].1.push(kind);
    }
    let w = groups.iter().map(|(g, _)| g.len()).max().unwrap_or(0);
    for (owner, kinds) in &groups {
        let _ = writeln!(o, "  {owner:<w$}  {}", kinds.join(" "));
    }
    if let Some(b) = &base {
        base_text(&mut o, b);
    }
    emit(&o);
    Ok(())
}

fn base_json(b: &BaseParameters) -> serde_json::Value {
    let theta = &b.theta;
    let nominal = b.values(&theta.values);
    let parameters: Vec<_> = b
        .base
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut terms = serde_json::Map::new();
            terms.insert(theta.names[p.kept].clone(), json!(1.0));
            for &(j, c) in &p.regrouped {
                terms.insert(theta.names[j].clone(), json!(c));
            }
            json!({
                "name": theta.names[p.kept],
                "expression": b.expression(k),
                "terms": terms,
                "nominal": nominal[k],
            })
        })
        .collect();
    let standard: Vec<_> = theta
        .names
        .iter()
        .zip(&theta.values)
        .map(|(n, v)| json!({"name": n, "nominal": v}))
        .collect();
    json!({
        "count": b.base.len(),
        "parameters": parameters,
        "unidentifiable": b.unidentifiable.iter().map(|&j| &theta.names[j]).collect::<Vec<_>>(),
        "standard": standard,
        "states": b.states,
    })
}

fn base_text(o: &mut String, b: &BaseParameters) {
    let theta = &b.theta;
    let nominal = b.values(&theta.values);
    let _ = writeln!(
        o,
        "\nbase parameters: {} of {} standard parameters (each body's Ixx … Izz about its origin, mx my mz, m its mass with the links fixed to it; each joint's armature, viscous, coulomb, offset), from {} random states:",
        b.base.len(),
        theta.len(),
        b.states
    );
    let w = b.base.len().to_string().len();
    for (k, v) in nominal.iter().enumerate() {
        let _ = writeln!(o, "  {:>w$}  {} = {}", k + 1, b.expression(k), short(*v));
    }
    if !b.unidentifiable.is_empty() {
        let names: Vec<&str> = b
            .unidentifiable
            .iter()
            .map(|&j| theta.names[j].as_str())
            .collect();
        let _ = writeln!(
            o,
            "no torque depends on ({}): {}",
            names.len(),
            names.join(" ")
        );
    }
}
