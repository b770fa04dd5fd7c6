//! `loopdyn identify`: the robot's parameters from measured torques (docs/identification.md).

use std::path::{Path, PathBuf};

use serde_json::json;

use super::error::{Error, read};
use super::{Result, checked, gravity_arg, progress, read_robot};
use crate::identification::BaseParameters;
use crate::identification::estimate::{
    Fit, Method, Samples, check_physical, fit, own_link_of, stack,
};
use crate::identification::signals::{LowPass, derivative};
use crate::io::bag::read_topic;
use crate::io::csv::{Table, fmt_f64};
use crate::model::{Description, Model, NewInertial, with_values};
use crate::node::messages::JointState;
use crate::pipeline::Pipeline;

/// `loopdyn identify`'s options (the command line's, docs/cli.md).
#[derive(clap::Args)]
pub(super) struct Options {
    /// CSVs (t, q:<joint>, tau:<joint>, optional dq:, ddq:) or rosbag2 bags of JointState
    /// with efforts, of the actuated joints.
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Data kept out of the fit, to check the identified model on.
    #[arg(long, num_args = 1..)]
    pub validate: Vec<PathBuf>,
    /// The identified description (the input file with its values replaced).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A JSON report: base parameters (nominal, estimate, standard deviation), condition
    /// number, residuals.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// A CSV of measured, nominal and identified torques, for `loopdyn plot`.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// ols, wls or physical (every link physically consistent, drive terms ≥ 0).
    #[arg(long, value_enum, default_value_t = Method::Physical)]
    pub method: Method,
    /// Low-pass cutoff (Hz) of the zero-phase filter on positions and torques.
    #[arg(long, default_value_t = 10.0)]
    pub cutoff: f64,
    /// `physical`: the pull toward the description's values, relative to the data.
    #[arg(long, default_value_t = 1e-8)]
    pub prior_weight: f64,
    /// The JointState topic of bags.
    #[arg(long, default_value = "/joint_states")]
    pub topic: String,
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub gravity: Option<Vec<f64>>,
}

/// What one file holds, before filtering: per sample the time, and per actuated joint its
/// position, measured torque and, where recorded, velocity and acceleration.
struct Raw {
    source: String,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    dq: Option<Vec<Vec<f64>>>,
    ddq: Option<Vec<Vec<f64>>>,
    tau: Vec<Vec<f64>>,
    /// Each sample's line in a CSV (`None` for a bag: its message index is told).
    lines: Option<Vec<usize>>,
}

impl Raw {
    /// Where sample `k` is: `FILE:LINE` of a CSV, `FILE: message K` of a bag.
    fn at(&self, k: usize) -> String {
        match &self.lines {
            Some(l) => format!("{}:{}", self.source, l[k]),
            None => format!("{}: message {k}", self.source),
        }
    }
}

pub(super) fn identify(urdf: &Path, o: &Options) -> Result<()> {
    let text = read(urdf)?;
    let d = read_robot(urdf)?;
    if !(o.cutoff > 0.0 && o.cutoff.is_finite()) {
        return Err(Error::Argument(format!(
            "--cutoff {}: must be a positive frequency (Hz)",
            o.cutoff
        )));
    }
    if !(o.prior_weight >= 0.0 && o.prior_weight.is_finite()) {
        return Err(Error::Argument(format!(
            "--prior-weight {}: must be a finite number ≥ 0",
            o.prior_weight
        )));
    }
    let gravity = gravity_arg(o.gravity.clone())?;
    let model = Model::with_gravity(&d, gravity)?;
    let nominal = checked(Pipeline::new(model.clone(), &[])?)?;
    let base = BaseParameters::of(&model).map_err(|error| Error::Base {
        source: d.source().to_string(),
        error,
    })?;
    let names = model.actuated_names();
    if names.is_empty() {
        return Err(Error::Argument(format!(
            "{}: the robot has no actuated joint, so no torque to identify it from",
            d.source()
        )));
    }
    let read = |files: &[PathBuf]| -> Result<Vec<Raw>> {
        files
            .iter()
            .map(|f| read_data(f, &names, &o.topic))
            .collect()
    };
    let (data, validate) = (read(&o.data)?, read(&o.validate)?);
    // Filtering and differentiation are the long part of a long recording: a bar over the
    // samples read (shown on a terminal only).
    let bar = progress::bar(
        "identify: filtering",
        data.iter().chain(&validate).map(|r| r.t.len() as u64).sum(),
    );
    let conditioned = |raws: Vec<Raw>| -> Result<Vec<(String, Samples)>> {
        raws.into_iter()
            .map(|raw| {
                let n = raw.t.len() as u64;
                let s = (raw.source.clone(), condition(raw, o.cutoff)?);
                bar.inc(n);
                Ok(s)
            })
            .collect()
    };
    let (data, validate) = (conditioned(data)?, conditioned(validate)?);
    bar.finish_and_clear();
    let mut all = Samples::default();
    for (_, s) in &data {
        all.append(s);
    }
    let st = stack(&model, &base, &all, 1.0 / o.cutoff);
    let data_source = o
        .data
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let estimate =
        fit(&model, &base, &st, o.method, o.prior_weight).map_err(|error| Error::Estimate {
            source: data_source.clone(),
            error,
        })?;
    if let Some(path) = &o.report {
        // Written first: an ordinary or weighted estimate that no rigid body has still has
        // its base parameters reported.
        let report = report(&base, &estimate, &st, &names, o);
        write_json(path, &report)?;
    }
    check_physical(&model, &base, &estimate.theta).map_err(|error| Error::Estimate {
        source: data_source,
        error,
    })?;
    // The identified robot, through the same reader as any other file.
    let new_text = write_urdf(&text, &d, &model, &base, &estimate)?;
    // Read back before it is written: an estimate the reader refuses is named as such.
    let identified_d =
        Description::from_str(&new_text, "the identified description (not written)")?;
    let identified = Pipeline::new(Model::with_gravity(&identified_d, gravity)?, &[])?;
    write(&o.output, &new_text)?;
    let (mut p_nominal, mut p_identified) = (nominal, identified);
    // Both models' torques at every sample, once: the residuals and the CSV come from them.
    let mut torques_of = |sets: &[(String, Samples)]| {
        sets.iter()
            .map(|(name, s)| {
                (
                    name.clone(),
                    model_torques(s, &mut p_nominal, &mut p_identified),
                )
            })
            .collect::<Vec<_>>()
    };
    let (fit_torques, validate_torques) = (torques_of(&data), torques_of(&validate));
    let rms_of = |sets: &[(String, Samples)], torques: &[(String, Vec<ModelTorques>)]| {
        sets.iter()
            .zip(torques)
            .map(|((name, s), (_, m))| (name.clone(), residuals(s, m)))
            .collect::<Vec<_>>()
    };
    let fit_rms = rms_of(&data, &fit_torques);
    let validate_rms = rms_of(&validate, &validate_torques);
    eprintln!(
        "identified {} base parameters from {} samples ({} left out: {} not closing the loops, {} near a velocity reversal); condition number {:.3e}; wrote {}",
        base.base.len(),
        st.used.len(),
        st.unclosed + st.slow,
        st.unclosed,
        st.slow,
        estimate.condition,
        o.output.display()
    );
    for (set, rms) in fit_rms.iter().chain(&validate_rms) {
        for (a, name) in names.iter().enumerate() {
            eprintln!(
                "  {set}: {name}: torque RMS residual nominal {:.4e}, identified {:.4e}",
                rms.nominal[a], rms.identified[a]
            );
        }
    }
    if let Some(path) = &o.report {
        let mut report = report(&base, &estimate, &st, &names, o);
        report["data"] = residual_json(&fit_rms, &names);
        report["validate"] = residual_json(&validate_rms, &names);
        write_json(path, &report)?;
    }
    if let Some(path) = &o.csv {
        let sets: Vec<(&Samples, &[ModelTorques])> = data
            .iter()
            .chain(&validate)
            .zip(fit_torques.iter().chain(&validate_torques))
            .map(|((_, s), (_, m))| (s, &m[..]))
            .collect();
        write(path, &torques_csv(&sets, &names))?;
    }
    Ok(())
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    write(
        path,
        &(serde_json::to_string_pretty(value).expect("plain JSON") + "\n"),
    )
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|error| Error::Io {
        path: path.display().to_string(),
        error,
    })
}

/// A CSV (`t`, `q:<joint>`, `tau:<joint>`, optional `dq:`, `ddq:`) or a rosbag2 bag of
/// JointState with efforts.
fn read_data(path: &Path, names: &[String], topic: &str) -> Result<Raw> {
    let source = path.display().to_string();
    if path.is_dir() || path.extension().is_some_and(|e| e == "mcap" || e == "db3") {
        return read_bag(path, names, topic);
    }
    let table = Table::parse(&read(path)?, &source)?;
    let argument = |why: String| Error::Argument(format!("{source}: {why}"));
    let col = |prefix: &str, j: &str| table.column(&format!("{prefix}:{j}"));
    // Every column is one of these, and velocities or accelerations come for every joint or none.
    for h in &table.header {
        let known = h == "t"
            || ["q", "dq", "ddq", "tau"].iter().any(|p| {
                h.strip_prefix(p)
                    .and_then(|r| r.strip_prefix(':'))
                    .is_some_and(|j| names.iter().any(|n| n == j))
            });
        if !known {
            return Err(argument(format!(
                "unknown column '{h}' (expected t and q:, tau:, optional dq:, ddq: of the actuated joints {})",
                names.join(", ")
            )));
        }
    }
    for prefix in ["dq", "ddq"] {
        let given = names.iter().filter(|j| col(prefix, j).is_some()).count();
        if given != 0 && given != names.len() {
            return Err(argument(format!(
                "{prefix}: columns for {given} of the {} actuated joints: give them for every joint or none",
                names.len()
            )));
        }
    }
    let t = table
        .column("t")
        .ok_or_else(|| argument("no column 't'".into()))?;
    let mut qc = Vec::new();
    let mut tc = Vec::new();
    for j in names {
        qc.push(col("q", j).ok_or_else(|| argument(format!("no column 'q:{j}'")))?);
        tc.push(col("tau", j).ok_or_else(|| {
            argument(format!(
                "no column 'tau:{j}' (the measured torque of every actuated joint is what is fitted)"
            ))
        })?);
    }
    let optional =
        |prefix: &str| -> Option<Vec<usize>> { names.iter().map(|j| col(prefix, j)).collect() };
    let pick = |cols: &[usize]| -> Vec<Vec<f64>> {
        table
            .rows
            .iter()
            .map(|r| cols.iter().map(|&c| r[c]).collect())
            .collect()
    };
    Ok(Raw {
        t: table.rows.iter().map(|r| r[t]).collect(),
        q: pick(&qc),
        dq: optional("dq").map(|c| pick(&c)),
        ddq: optional("ddq").map(|c| pick(&c)),
        tau: pick(&tc),
        lines: Some(table.lines.clone()),
        source,
    })
}

fn read_bag(path: &Path, names: &[String], topic: &str) -> Result<Raw> {
    let source = path.display().to_string();
    let messages: Vec<(u64, JointState)> = read_topic(path, topic)?;
    let argument = |why: String| Error::Argument(format!("{source}: {why}"));
    if messages.is_empty() {
        return Err(argument(format!("no messages on {topic}")));
    }
    let mut raw = Raw {
        source: source.clone(),
        t: Vec::new(),
        q: Vec::new(),
        dq: Some(Vec::new()),
        ddq: None,
        tau: Vec::new(),
        lines: None,
    };
    for (k, (log_time, m)) in messages.iter().enumerate() {
        let stamp = m.header.stamp.sec as f64 + 1e-9 * m.header.stamp.nanosec as f64;
        let t = if stamp > 0.0 {
            stamp
        } else {
            *log_time as f64 * 1e-9
        };
        let mut q = Vec::new();
        let mut dq = Vec::new();
        let mut tau = Vec::new();
        for j in names {
            let i =
                m.name.iter().position(|n| n == j).ok_or_else(|| {
                    argument(format!("message {k} on {topic} has no joint '{j}'"))
                })?;
            q.push(*m.position.get(i).ok_or_else(|| {
                argument(format!("message {k} on {topic}: no position of '{j}'"))
            })?);
            tau.push(*m.effort.get(i).ok_or_else(|| {
                argument(format!(
                    "message {k} on {topic}: no effort of '{j}' (identification fits the measured torques: record JointState with effort)"
                ))
            })?);
            dq.push(m.velocity.get(i).copied());
        }
        raw.t.push(t);
        raw.q.push(q);
        raw.tau.push(tau);
        match (dq.iter().all(Option::is_some), raw.dq.as_mut()) {
            (true, Some(v)) => v.push(dq.into_iter().flatten().collect()),
            _ => raw.dq = None,
        }
    }
    Ok(raw)
}

/// Filtered, differentiated, decimated samples (docs/identification.md "Signals").
fn condition(raw: Raw, cutoff: f64) -> Result<Samples> {
    let n = raw.t.len();
    let argument = |why: String| Error::Argument(format!("{}: {why}", raw.source));
    if n < 10 {
        return Err(argument(format!(
            "{n} samples: too few to filter and differentiate"
        )));
    }
    if let Some(k) = raw.t.iter().position(|t| !t.is_finite()) {
        return Err(Error::Argument(format!(
            "{}: the time is not finite",
            raw.at(k)
        )));
    }
    if let Some(k) = (1..n).find(|&k| raw.t[k] <= raw.t[k - 1]) {
        return Err(Error::Argument(format!(
            "{}: the time {} does not increase (the previous sample's is {})",
            raw.at(k),
            raw.t[k],
            raw.t[k - 1]
        )));
    }
    let check = |rows: &[Vec<f64>], what: &str| -> Result<()> {
        match rows.iter().position(|r| r.iter().any(|v| !v.is_finite())) {
            Some(k) => Err(Error::Argument(format!(
                "{}: a {what} is not finite",
                raw.at(k)
            ))),
            None => Ok(()),
        }
    };
    check(&raw.q, "position")?;
    check(&raw.tau, "torque")?;
    if let Some(rows) = &raw.dq {
        check(rows, "velocity")?;
    }
    if let Some(rows) = &raw.ddq {
        check(rows, "acceleration")?;
    }
    let mut steps: Vec<f64> = raw.t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let rate = 1.0 / steps[steps.len() / 2];
    if cutoff >= 0.45 * rate {
        return Err(argument(format!(
            "--cutoff {cutoff} Hz is not below the sampling rate's half ({:.1} Hz)",
            rate / 2.0
        )));
    }
    let lp = LowPass::new(cutoff, rate);
    let na = raw.q[0].len();
    let column = |rows: &[Vec<f64>], a: usize| rows.iter().map(|r| r[a]).collect::<Vec<f64>>();
    let mut scratch = Vec::new();
    let mut filtered = |rows: &[Vec<f64>], a: usize| {
        let mut x = column(rows, a);
        lp.filtfilt(&mut x, &mut scratch);
        x
    };
    let (mut q, mut dq, mut ddq, mut tau) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for a in 0..na {
        let qa = filtered(&raw.q, a);
        let v = match &raw.dq {
            Some(rows) => filtered(rows, a),
            None => {
                let mut v = vec![0.0; n];
                derivative(&raw.t, &qa, &mut v);
                v
            }
        };
        let acc = match &raw.ddq {
            Some(rows) => filtered(rows, a),
            None => {
                let mut acc = vec![0.0; n];
                derivative(&raw.t, &v, &mut acc);
                acc
            }
        };
        q.push(qa);
        dq.push(v);
        ddq.push(acc);
        tau.push(filtered(&raw.tau, a));
    }
    // 2.5 samples per period of the cutoff: the filtered noise of neighbours is then nearly
    // independent, as the covariance of the estimate assumes. The ends, where the filter saw
    // the reflection, go.
    let keep = ((rate / (2.5 * cutoff)).floor() as usize).max(1);
    let edge = (rate / cutoff).ceil() as usize;
    let mut out = Samples::default();
    let mut k = edge;
    while k + edge < n {
        out.t.push(raw.t[k]);
        out.qa.push((0..na).map(|a| q[a][k]).collect());
        out.qda.push((0..na).map(|a| dq[a][k]).collect());
        out.qdda.push((0..na).map(|a| ddq[a][k]).collect());
        out.tau.push((0..na).map(|a| tau[a][k]).collect());
        k += keep;
    }
    if out.t.is_empty() {
        return Err(argument(format!(
            "{n} samples span {:.3} s: no sample is left once one period of the {cutoff} Hz cutoff is trimmed at each end (the filter saw the reflection there)",
            raw.t[n - 1] - raw.t[0]
        )));
    }
    Ok(out)
}

/// The identified description's text: every moving link's inertial and every moving joint's
/// drive terms from θ.
fn write_urdf(
    text: &str,
    d: &Description,
    model: &Model,
    base: &BaseParameters,
    estimate: &Fit,
) -> Result<String> {
    let mut links = Vec::new();
    for i in 1..=model.n() {
        let [xx, xy, xz, yy, yz, zz, mx, my, mz, m] = own_link_of(model, base, &estimate.theta, i);
        // A massless link (its mass moves nothing the data saw) keeps no first moment.
        let massless = m <= 1e-12 * (xx.abs() + yy.abs() + zz.abs()).max(1.0);
        let (m, c) = if massless {
            (0.0, [0.0; 3])
        } else {
            (m, [mx / m, my / m, mz / m])
        };
        // I about the centre of mass: I_o − m (|c|² 𝟙 − c cᵀ), its rounding below zero clipped.
        let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let i_c = nalgebra::Matrix3::new(
            xx - m * (cc - c[0] * c[0]),
            xy + m * c[0] * c[1],
            xz + m * c[0] * c[2],
            xy + m * c[0] * c[1],
            yy - m * (cc - c[1] * c[1]),
            yz + m * c[1] * c[2],
            xz + m * c[0] * c[2],
            yz + m * c[1] * c[2],
            zz - m * (cc - c[2] * c[2]),
        );
        let e = i_c.symmetric_eigen();
        let vt = e.eigenvectors.transpose();
        let i_c = e.eigenvectors
            * nalgebra::Matrix3::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0)))
            * vt;
        links.push(NewInertial {
            link: model.moving_link_index(i),
            mass: m,
            com: c,
            inertia: [
                i_c[(0, 0)],
                i_c[(0, 1)],
                i_c[(0, 2)],
                i_c[(1, 1)],
                i_c[(1, 2)],
                i_c[(2, 2)],
            ],
        });
    }
    let mut drives = Vec::new();
    let theta = &base.theta;
    for i in 1..=model.n() {
        let value = |kind: &str| {
            let name = format!("{}/{kind}", model.joint_names()[i - 1]);
            theta
                .names
                .iter()
                .position(|n| *n == name)
                .map_or(0.0, |j| estimate.theta[j])
        };
        let actuated = model.actuated().contains(&i);
        drives.push((
            model.description_joint(i),
            [
                value("viscous"),
                value("coulomb"),
                value("armature"),
                value("offset"),
            ],
            actuated,
        ));
    }
    Ok(with_values(text, d, &links, &drives)?)
}

struct Rms {
    nominal: Vec<f64>,
    identified: Vec<f64>,
}

/// τ_c of both models at sample `k` of a set (samples whose loops do not close are left out).
struct ModelTorques {
    k: usize,
    nominal: Vec<f64>,
    identified: Vec<f64>,
}

/// Both models' τ_c along the samples `s`, each reached from the one before.
fn model_torques(s: &Samples, pn: &mut Pipeline, pi: &mut Pipeline) -> Vec<ModelTorques> {
    pn.restart();
    pi.restart();
    let mut out = Vec::new();
    for k in 0..s.t.len() {
        let x = (&s.qa[k][..], &s.qda[k][..], &s.qdda[k][..]);
        if pn.step(x.0, x.1, x.2).is_err() || pi.step(x.0, x.1, x.2).is_err() {
            pn.restart();
            pi.restart();
            continue;
        }
        out.push(ModelTorques {
            k,
            nominal: pn.tau_c().to_vec(),
            identified: pi.tau_c().to_vec(),
        });
    }
    out
}

/// Each actuator's RMS of measured − model torque over `s`, for both models.
fn residuals(s: &Samples, torques: &[ModelTorques]) -> Rms {
    let na = s.tau.first().map_or(0, |t| t.len());
    let (mut sn, mut si) = (vec![0.0; na], vec![0.0; na]);
    for m in torques {
        for a in 0..na {
            sn[a] += (s.tau[m.k][a] - m.nominal[a]).powi(2);
            si[a] += (s.tau[m.k][a] - m.identified[a]).powi(2);
        }
    }
    let rms = |v: Vec<f64>| {
        v.into_iter()
            .map(|x| (x / torques.len().max(1) as f64).sqrt())
            .collect()
    };
    Rms {
        nominal: rms(sn),
        identified: rms(si),
    }
}

fn report(
    base: &BaseParameters,
    fit: &Fit,
    st: &crate::identification::estimate::Stack,
    names: &[String],
    o: &Options,
) -> serde_json::Value {
    let nominal = base.values(&base.theta.values);
    let parameters: Vec<_> = (0..base.base.len())
        .map(|k| {
            json!({
                "expression": base.expression(k),
                "nominal": nominal[k],
                "estimate": fit.beta[k],
                "std": fit.beta_std[k],
                "relative_std_percent": 100.0 * fit.beta_std[k] / fit.beta[k].abs().max(f64::MIN_POSITIVE),
            })
        })
        .collect();
    json!({
        "method": o.method.name(),
        "cutoff_hz": o.cutoff,
        "prior_weight": o.prior_weight,
        "samples": {"used": st.used.len(), "unclosed": st.unclosed, "near_reversal": st.slow},
        "condition_number": fit.condition,
        "residual_std": per_joint(names, &fit.sigma),
        "base_parameters": parameters,
        "standard_parameters": base.theta.names.iter().zip(&base.theta.values).zip(&fit.theta).map(|((n, v0), v)| json!({"name": n, "nominal": v0, "estimate": v})).collect::<Vec<_>>(),
    })
}

/// `{joint: value}` of one value per actuated joint.
fn per_joint(names: &[String], v: &[f64]) -> serde_json::Map<String, serde_json::Value> {
    names
        .iter()
        .cloned()
        .zip(v.iter().map(|x| json!(x)))
        .collect()
}

/// Each file's torque RMS residuals, nominal and identified, per joint.
fn residual_json(sets: &[(String, Rms)], names: &[String]) -> serde_json::Value {
    sets.iter()
        .map(|(file, r)| {
            json!({
                "file": file,
                "rms_nominal": per_joint(names, &r.nominal),
                "rms_identified": per_joint(names, &r.identified),
            })
        })
        .collect()
}

/// `t, tau_measured:<j>, tau_nominal:<j>, tau_identified:<j>` over every data and validation
/// sample, for `loopdyn plot`.
fn torques_csv(sets: &[(&Samples, &[ModelTorques])], names: &[String]) -> String {
    let mut header = vec!["t".to_string()];
    for kind in ["tau_measured", "tau_nominal", "tau_identified"] {
        header.extend(names.iter().map(|j| format!("{kind}:{j}")));
    }
    let mut out = header.join(",") + "\n";
    for (s, torques) in sets {
        for m in *torques {
            let mut row = vec![fmt_f64(s.t[m.k])];
            row.extend(s.tau[m.k].iter().map(|v| fmt_f64(*v)));
            row.extend(m.nominal.iter().map(|v| fmt_f64(*v)));
            row.extend(m.identified.iter().map(|v| fmt_f64(*v)));
            out += &(row.join(",") + "\n");
        }
    }
    out
}
