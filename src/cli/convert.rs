//! `loopdyn convert`: a robot in another loop format (loop-annotated URDF, URDF+, MJCF).

use std::path::Path;

use super::{Error, Result, read_robot};
use crate::model::{Format, Model, convert};
use crate::pipeline::Pipeline;

pub(super) fn run(input: &Path, output: &Path, to: Option<&str>) -> Result<()> {
    let d = read_robot(input)?;
    // The input's own errors first, named as the input's.
    let a = Model::new(&d)?;
    let pa = Pipeline::new(a.clone(), &[])?;
    let xml = output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    let to = match to {
        None if xml => Format::Mjcf,
        None if d.format() == Format::Urdf => Format::UrdfPlus,
        None => Format::Urdf,
        Some("loop-urdf") => Format::Urdf,
        Some("urdf+") => Format::UrdfPlus,
        Some("mjcf") => Format::Mjcf,
        Some(other) => {
            return Err(Error::Argument(format!(
                "--to {other}: write loop-urdf, urdf+ or mjcf"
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
    // MJCF states a loop's frames otherwise (sites, one orientation for both ends): the same
    // joint between the same links, and the same torques below.
    let mjcf = d.format() == Format::Mjcf || to == Format::Mjcf;
    let loops_agree = d.annotation.loops.len() == back.annotation.loops.len()
        && d.annotation
            .loops
            .iter()
            .zip(&back.annotation.loops)
            .all(|(x, y)| {
                if mjcf {
                    (&x.name, x.kind, &x.parent.link, &x.child.link)
                        == (&y.name, y.kind, &y.parent.link, &y.child.link)
                } else {
                    (&x.name, x.kind, &x.parent, &x.child, x.axis)
                        == (&y.name, y.kind, &y.parent, &y.child, y.axis)
                }
            });
    let mut pa = pa;
    let mut pb = Pipeline::new(b.clone(), &[])?;
    let torques_agree = same_torques(&mut pa, &mut pb);
    let reference_agrees = pa
        .reference_q()
        .iter()
        .zip(pb.reference_q())
        .all(|(x, y)| (x - y).abs() <= 1e-9);
    let drives_agree = (1..=a.n()).all(|i| a.drive(i) == b.drive(i));
    // τ_c's order is the file's joint order in a URDF, the actuators' in an MJCF.
    let sorted = |m: &Model| {
        let mut v = m.actuated_names();
        v.sort();
        v
    };
    if a.father() != b.father()
        || sorted(&a) != sorted(&b)
        || a.joint_names() != b.joint_names()
        || a.passive() != b.passive()
        || !relations_agree
        || !loops_agree
        || !reference_agrees
        || !drives_agree
        || !torques_agree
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

/// Whether both give the same τ_c (to 1e-9 of the largest) along a short motion of every
/// actuated joint from the reference.
fn same_torques(a: &mut Pipeline, b: &mut Pipeline) -> bool {
    let q0: Vec<f64> = a
        .model()
        .actuated()
        .iter()
        .map(|&i| a.reference_q()[i - 1])
        .collect();
    // b's actuated joint j is a's joint at[j].
    let (na, nb) = (a.model().actuated_names(), b.model().actuated_names());
    let at: Vec<usize> = nb
        .iter()
        .map(|n| na.iter().position(|m| m == n).expect("the same joints"))
        .collect();
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..5 {
        let q: Vec<f64> = q0.iter().map(|q| q + 0.01 * k as f64).collect();
        let v = vec![0.2; q.len()];
        let acc = vec![0.5; q.len()];
        let qb: Vec<f64> = at.iter().map(|&k| q[k]).collect();
        let (ra, rb) = (a.step(&q, &v, &acc), b.step(&qb, &v, &acc));
        if ra.is_err() || rb.is_err() {
            return ra.is_err() == rb.is_err();
        }
        for (y, &k) in b.tau_c().iter().zip(&at) {
            let x = a.tau_c()[k];
            worst = (worst.0.max((x - y).abs()), worst.1.max(x.abs()));
        }
    }
    worst.0 <= 1e-9 * worst.1.max(1.0)
}
