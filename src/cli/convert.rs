//! `loopdyn convert`: a robot in the other loop format (loop-annotated URDF ⇄ URDF+).

use std::path::Path;

use super::{Error, Result, read_robot};
use crate::model::{Format, Model, convert};
use crate::pipeline::Pipeline;

pub(super) fn run(input: &Path, output: &Path, to: Option<&str>) -> Result<()> {
    let d = read_robot(input)?;
    // The input's own errors first, named as the input's.
    let a = Model::new(&d)?;
    let pa = Pipeline::new(a.clone(), &[])?;
    let to = match to {
        None if d.format() == Format::UrdfPlus => Format::Urdf,
        None => Format::UrdfPlus,
        Some("loop-urdf") => Format::Urdf,
        Some("urdf+") => Format::UrdfPlus,
        Some(other) => {
            return Err(Error::Argument(format!(
                "--to {other}: write loop-urdf or urdf+"
            )));
        }
    };
    let text = super::error::read(input)?;
    let out = convert(&text, &d, to)?;
    // What is written must be the same robot: read back, the same tree and joint roles.
    let back = crate::model::Description::from_str(&out, &output.display().to_string())?;
    let b = Model::new(&back)?;
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(1.0);
    let relations_agree = {
        let (mut ca, mut cb) = (a.couplings(), b.couplings());
        ca.sort_by_key(|c| c.joint);
        cb.sort_by_key(|c| c.joint);
        ca.len() == cb.len()
            && ca.iter().zip(&cb).all(|(x, y)| {
                x.joint == y.joint
                    && close(x.offset, y.offset)
                    && x.terms.len() == y.terms.len()
                    && x.terms
                        .iter()
                        .zip(&y.terms)
                        .all(|(s, t)| s.0 == t.0 && close(s.1, t.1))
            })
    };
    let loops_agree = d.annotation.loops.len() == back.annotation.loops.len()
        && d.annotation
            .loops
            .iter()
            .zip(&back.annotation.loops)
            .all(|(x, y)| {
                (&x.name, x.kind, &x.parent, &x.child, x.axis)
                    == (&y.name, y.kind, &y.parent, &y.child, y.axis)
            });
    let pb = Pipeline::new(b.clone(), &[])?;
    let reference_agrees = pa
        .reference_q()
        .iter()
        .zip(pb.reference_q())
        .all(|(x, y)| (x - y).abs() <= 1e-9);
    let drives_agree = (1..=a.n()).all(|i| a.drive(i) == b.drive(i));
    if a.father() != b.father()
        || a.actuated_names() != b.actuated_names()
        || a.joint_names() != b.joint_names()
        || a.passive() != b.passive()
        || !relations_agree
        || !loops_agree
        || !reference_agrees
        || !drives_agree
    {
        return Err(Error::Argument(format!(
            "{}: the converted robot differs from the original (a bug: please report it)",
            output.display()
        )));
    }
    std::fs::write(output, out).map_err(|error| Error::Io {
        path: output.display().to_string(),
        error,
    })?;
    Ok(())
}
