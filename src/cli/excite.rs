//! `loopdyn excite`: an excitation trajectory for identification (docs/identification.md).

use std::path::{Path, PathBuf};

use super::error::Error;
use super::{Result, gravity_arg, read_robot};
use crate::identification::excitation::{ExciteError, Options, excite as optimize};
use crate::io::bag::BagWriter;
use crate::io::csv::fmt_f64;
use crate::model::Model;
use crate::node::messages::{Header, JointState, Time};

pub(super) struct Output {
    pub csv: PathBuf,
    pub bag: Option<PathBuf>,
    pub topic: String,
    pub gravity: Option<Vec<f64>>,
}

pub(super) fn excite(urdf: &Path, o: &Options, out: &Output) -> Result<()> {
    let d = read_robot(urdf)?;
    let model = Model::with_gravity(&d, gravity_arg(out.gravity.clone())?)?;
    if let Some(bag) = &out.bag
        && bag.exists()
    {
        return Err(Error::Argument(format!(
            "--bag {}: already exists",
            bag.display()
        )));
    }
    let e = optimize(&model, o).map_err(|error| match error {
        ExciteError::Option(why) => Error::Argument(why),
        error => Error::Excite {
            source: d.source().to_string(),
            error,
        },
    })?;
    let names = model.actuated_names();
    let na = names.len();
    let (mut q, mut qd, mut qdd) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let mut text = String::from("t");
    for kind in ["q", "dq", "ddq"] {
        for n in &names {
            text.push_str(&format!(",{kind}:{n}"));
        }
    }
    text.push('\n');
    let mut bag = match &out.bag {
        Some(dir) => Some(BagWriter::create(dir)?),
        None => None,
    };
    let mut msg = JointState {
        name: names.clone(),
        ..Default::default()
    };
    for &t in &e.times {
        e.series.state(t, &mut q, &mut qd, &mut qdd);
        text.push_str(&fmt_f64(t));
        for v in q.iter().chain(&qd).chain(&qdd) {
            text.push(',');
            text.push_str(&fmt_f64(*v));
        }
        text.push('\n');
        if let Some(b) = bag.as_mut() {
            let ns = (t * 1e9).round() as i64;
            msg.header = Header {
                stamp: Time::from_nanos(ns),
                frame_id: String::new(),
            };
            msg.position.clone_from(&q);
            msg.velocity.clone_from(&qd);
            b.write(&out.topic, "sensor_msgs/msg/JointState", ns as u64, &msg)?;
        }
    }
    std::fs::write(&out.csv, text).map_err(|error| Error::Io {
        path: out.csv.display().to_string(),
        error,
    })?;
    if let Some(b) = bag {
        b.finish()?;
    }
    eprintln!(
        "excite: {} samples, condition number {:.4} (the search's start: {:.4}; {} trajectories evaluated); loop margin {:.3e} kept above {:.3e}",
        e.times.len(),
        e.condition,
        e.start_condition,
        e.evaluations,
        e.smallest_margin,
        e.margin
    );
    Ok(())
}
