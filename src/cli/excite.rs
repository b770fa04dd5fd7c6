//! `loopdyn excite`: an excitation trajectory for identification (docs/identification.md).

use std::path::{Path, PathBuf};

use super::error::Error;
use super::progress;
use super::{Result, gravity_arg, read_robot};
use crate::identification::excitation::{ExciteError, Options, excite_observed};
use crate::io::bag::BagWriter;
use crate::io::csv::fmt_f64;
use crate::model::Model;
use crate::node::messages::{Header, JointState, Time};
use crate::node::names::Names;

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
    // The topic as `ros2 bag play` will publish it: a valid absolute ROS name.
    let topic = Names::new("loopdyn", "/", Vec::new())
        .and_then(|n| n.resolve(&out.topic))
        .map_err(|why| Error::Argument(format!("--topic {:?}: {why}", out.topic)))?;
    let bar = progress::bar("excite: search", o.iterations);
    let shown = bar.clone();
    let e = excite_observed(&model, o, move |k| shown.set_position(k));
    bar.finish_and_clear();
    let e = e.map_err(|error| match error {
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
    for &t in &e.times {
        e.series.state(t, &mut q, &mut qd, &mut qdd);
        text.push_str(&fmt_f64(t));
        for v in q.iter().chain(&qd).chain(&qdd) {
            text.push(',');
            text.push_str(&fmt_f64(*v));
        }
        text.push('\n');
    }
    // The CSV first: a bag is only begun once the trajectory is written.
    std::fs::write(&out.csv, text).map_err(|error| Error::Io {
        path: out.csv.display().to_string(),
        error,
    })?;
    if let Some(dir) = &out.bag {
        let mut bag = BagWriter::create(dir)?;
        let mut msg = JointState {
            name: names.clone(),
            ..Default::default()
        };
        for &t in &e.times {
            e.series.state(t, &mut q, &mut qd, &mut qdd);
            let ns = (t * 1e9).round() as i64;
            msg.header = Header {
                stamp: Time::from_nanos(ns),
                frame_id: String::new(),
            };
            msg.position.clone_from(&q);
            msg.velocity.clone_from(&qd);
            bag.write(&topic, "sensor_msgs/msg/JointState", ns as u64, &msg)?;
        }
        bag.finish()?;
    }
    let margin = if e.smallest_margin.is_finite() {
        format!(
            "; loop margin {:.3e} kept above {:.3e}",
            e.smallest_margin, e.margin
        )
    } else {
        String::new()
    };
    eprintln!(
        "excite: {} samples, condition number {:.4} (the search's start: {:.4}; {} trajectories evaluated){margin}",
        e.times.len(),
        e.condition,
        e.start_condition,
        e.evaluations,
    );
    Ok(())
}
