//! `loopdyn convert`: a robot in the other loop format (loop-annotated URDF ⇄ URDF+).

use std::path::Path;

use super::{Error, Result, read_robot};
use crate::model::{Format, Model, convert};
use crate::pipeline::Pipeline;

pub(super) fn run(input: &Path, output: &Path, to: Option<&str>) -> Result<()> {
    let d = read_robot(input)?;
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
    let (a, b) = (Model::new(&d)?, Model::new(&back)?);
    if a.father() != b.father()
        || a.actuated_names() != b.actuated_names()
        || a.joint_names() != b.joint_names()
        || a.couplings().len() != b.couplings().len()
    {
        return Err(Error::Argument(format!(
            "{}: the converted robot differs from the original (a bug: please report it)",
            output.display()
        )));
    }
    Pipeline::new(b, &[])?;
    std::fs::write(output, out).map_err(|error| Error::Io {
        path: output.display().to_string(),
        error,
    })?;
    Ok(())
}
