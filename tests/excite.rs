//! `excite`'s trajectories: at rest at the reference configuration at both ends, inside the
//! limits the URDF states (read here from its text), velocities and accelerations that are the
//! positions' derivatives (finite differences), loops that close all along, and a base
//! regressor better conditioned than a plain sine's within the same limits (the URDF's, and
//! the loops' margin from their singular configurations).

mod common;

use loopdyn::identification::BaseParameters;
use loopdyn::identification::excitation::{ExciteError, Options, condition, excite, loop_margin};
use loopdyn::model::Model;

type States = Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>;

fn options(duration: f64, iterations: u64, rate: f64) -> Options {
    Options {
        duration,
        harmonics: 4,
        base_frequency: None,
        max_velocity: None,
        max_acceleration: None,
        range: None,
        loop_margin: None,
        iterations,
        seed: 1,
        rate,
    }
}

/// `<limit lower upper velocity>` of joint `name` as the URDF text states it.
fn urdf_limit(text: &str, name: &str) -> (Option<(f64, f64)>, Option<f64>) {
    let start = text
        .find(&format!("<joint name=\"{name}\""))
        .expect("the joint is in the file");
    let body = &text[start..start + text[start..].find("</joint>").unwrap()];
    let Some(l) = body.find("<limit") else {
        return (None, None);
    };
    let tag = &body[l..l + body[l..].find("/>").unwrap()];
    let attr = |a: &str| {
        let k = tag.find(&format!("{a}=\""))? + a.len() + 2;
        tag[k..k + tag[k..].find('"')?].parse::<f64>().ok()
    };
    let range = match (attr("lower"), attr("upper")) {
        (Some(lo), Some(hi)) if lo < hi && !body.contains("type=\"continuous\"") => Some((lo, hi)),
        _ => None,
    };
    (range, attr("velocity").filter(|v| *v > 0.0))
}

/// The trajectory `excite` gives for `name`, checked against the URDF and by finite
/// differences; its states and the reference's actuated positions.
fn checked_excitation(name: &str, o: &Options) -> (States, f64, f64) {
    let text = std::fs::read_to_string(common::urdf(name)).unwrap();
    let model = Model::new(&common::description(name)).unwrap();
    let reference = common::pipeline(name, &[]).reference_q().to_vec();
    let e = excite(&model, o).unwrap();
    let na = model.n_actuated();
    let states: States = e
        .times
        .iter()
        .map(|&t| {
            let (mut q, mut qd, mut qdd) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
            e.series.state(t, &mut q, &mut qd, &mut qdd);
            (q, qd, qdd)
        })
        .collect();
    assert!((e.times.last().unwrap() - o.duration).abs() < 1e-12);
    let h = 1.0 / o.rate;
    for (a, &i) in model.actuated().iter().enumerate() {
        let joint = &model.joint_names()[i - 1];
        let (range, velocity) = urdf_limit(&text, joint);
        let q0 = reference[i - 1];
        let (lo, hi) = range.unwrap_or((q0 - 1.0, q0 + 1.0));
        let mut moved = 0.0f64;
        let peak = states.iter().fold(0.0f64, |m, (_, qd, qdd)| {
            m.max(qd[a].abs()).max(qdd[a].abs())
        });
        for (k, (q, qd, qdd)) in states.iter().enumerate() {
            assert!(
                lo - 1e-12 <= q[a] && q[a] <= hi + 1e-12,
                "{name} {joint}: q = {} outside [{lo}, {hi}] at sample {k}",
                q[a]
            );
            if let Some(v) = velocity {
                assert!(
                    qd[a].abs() <= v * (1.0 + 1e-12),
                    "{name} {joint}: q̇ = {}",
                    qd[a]
                );
            }
            moved = moved.max((q[a] - q0).abs());
            // q̇ and q̈ are the derivatives of q: central differences of the positions and
            // velocities written: their error is h²/6 · (Nω)² · the derivative's amplitude,
            // below 2e-4 of the peak for N = 4 harmonics of 1/8 Hz at 100 Hz.
            if k > 0 && k + 1 < states.len() {
                let dq = (states[k + 1].0[a] - states[k - 1].0[a]) / (2.0 * h);
                let ddq = (states[k + 1].1[a] - states[k - 1].1[a]) / (2.0 * h);
                assert!(
                    (dq - qd[a]).abs() < 1e-3 * peak,
                    "{name} {joint}: q̇ {dq} vs {} at {k}",
                    qd[a]
                );
                assert!(
                    (ddq - qdd[a]).abs() < 1e-3 * peak,
                    "{name} {joint}: q̈ {ddq} vs {} at {k}",
                    qdd[a]
                );
            }
        }
        assert!(
            moved > 0.05 * (hi - lo),
            "{name} {joint}: moves only {moved}"
        );
        // At rest at the reference at both ends: the first and last samples, and their
        // neighbours' positions (finite differences, not the series' own derivatives).
        for k in [0, states.len() - 1] {
            let (q, qd, qdd) = &states[k];
            assert!(
                (q[a] - q0).abs() < 1e-9,
                "{name} {joint}: q({k}) = {} ≠ {q0}",
                q[a]
            );
            assert!(
                qd[a].abs() < 1e-9 && qdd[a].abs() < 1e-9,
                "{name} {joint}: not at rest"
            );
        }
        let next = states[1].0[a] - q0;
        let last = states[states.len() - 2].0[a] - q0;
        // q − q0 = O(h³) at rest with q̈ = 0.
        let scale = hi - lo;
        assert!(
            next.abs() < 1e-3 * scale * (h * 20.0).powi(3).max(h),
            "{name} {joint}"
        );
        assert!(
            last.abs() < 1e-3 * scale * (h * 20.0).powi(3).max(h),
            "{name} {joint}"
        );
    }
    assert!(e.smallest_margin >= e.margin, "{name}: loop margin");
    let base = BaseParameters::of(&model).unwrap();
    let c = condition(&model, &base, &states).expect("every sample closes the loops");
    assert!(
        (c - e.condition).abs() <= 1e-6 * c,
        "{name}: condition {c} vs reported {}",
        e.condition
    );
    (states, c, e.margin)
}

/// A plain sine on every actuated joint (joint k at k + 1 times the base frequency, each as
/// large as its range and velocity limit allow, shrunk until the loops close with `margin`)
/// at the same sample times: its base regressor's condition number.
fn plain_sine(name: &str, o: &Options, margin: f64) -> f64 {
    let text = std::fs::read_to_string(common::urdf(name)).unwrap();
    let model = Model::new(&common::description(name)).unwrap();
    let reference = common::pipeline(name, &[]).reference_q().to_vec();
    let base = BaseParameters::of(&model).unwrap();
    let f = 1.0 / o.duration;
    let n = (o.duration * o.rate).round() as usize;
    let amplitude: Vec<(f64, f64)> = model
        .actuated()
        .iter()
        .enumerate()
        .map(|(a, &i)| {
            let (range, velocity) = urdf_limit(&text, &model.joint_names()[i - 1]);
            let q0 = reference[i - 1];
            let (lo, hi) = range.unwrap_or((q0 - 1.0, q0 + 1.0));
            let w = std::f64::consts::TAU * f * (a + 1) as f64;
            let amp = (hi - q0)
                .min(q0 - lo)
                .min(velocity.unwrap_or(f64::INFINITY) / w);
            (amp, w)
        })
        .collect();
    let mut shrink = 1.0;
    loop {
        let states: States = (0..=n)
            .map(|k| {
                let t = k as f64 / o.rate;
                let mut s = (vec![], vec![], vec![]);
                for (a, &i) in model.actuated().iter().enumerate() {
                    let (amp, w) = (shrink * amplitude[a].0, amplitude[a].1);
                    s.0.push(reference[i - 1] + amp * (w * t).sin());
                    s.1.push(amp * w * (w * t).cos());
                    s.2.push(-amp * w * w * (w * t).sin());
                }
                s
            })
            .collect();
        if loop_margin(&model, &states).is_some_and(|m| m >= margin) {
            return condition(&model, &base, &states).expect("the loops close");
        }
        shrink *= 0.95;
        assert!(shrink > 1e-3, "{name}: no plain sine closes the loops");
    }
}

#[test]
fn better_conditioned_than_a_plain_sine_within_the_limits() {
    for (name, iterations) in [
        ("four_bar.urdf", 400),
        ("five_link.urdf", 400),
        ("palletizer.urdf", 150),
    ] {
        let o = options(8.0, iterations, 100.0);
        let (_, c, margin) = checked_excitation(name, &o);
        let sine = plain_sine(name, &o, margin);
        eprintln!("{name}: excite {c:.1}, plain sine {sine:.1}");
        assert!(
            c < sine,
            "{name}: excite {c} not below a plain sine's {sine}"
        );
    }
}

#[test]
fn the_search_lowers_the_condition_number() {
    let model = Model::new(&common::description("five_link.urdf")).unwrap();
    let few = excite(&model, &options(8.0, 1, 100.0)).unwrap();
    let many = excite(&model, &options(8.0, 400, 100.0)).unwrap();
    // One iteration is the start (or a step from it); more only keep what is better. Where
    // the search ends depends on rounding in the closure (0.53 of the start, measured).
    assert!(many.condition < 0.6 * many.start_condition, "{many:?}");
    assert!(many.condition <= few.condition);
    assert_eq!(few.start_condition, many.start_condition);
}

#[test]
fn velocity_and_acceleration_options_bound_the_motion() {
    let model = Model::new(&common::description("five_link.urdf")).unwrap();
    let mut o = options(8.0, 100, 100.0);
    o.max_velocity = Some(0.3);
    o.max_acceleration = Some(0.5);
    o.range = Some(0.4);
    let e = excite(&model, &o).unwrap();
    let (mut q, mut qd, mut qdd) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]);
    let (mut vmax, mut amax, mut dmax) = (0.0f64, 0.0f64, 0.0f64);
    for &t in &e.times {
        e.series.state(t, &mut q, &mut qd, &mut qdd);
        for a in 0..3 {
            vmax = vmax.max(qd[a].abs());
            amax = amax.max(qdd[a].abs());
            dmax = dmax.max((q[a] - e.series.start[a]).abs());
        }
    }
    assert!(vmax <= 0.3 * (1.0 + 1e-12) && amax <= 0.5 * (1.0 + 1e-12) && dmax <= 0.4 + 1e-12);
    // A motion nonetheless (a search may keep joints below their limits, not at rest).
    assert!(dmax > 0.05, "{vmax} {amax} {dmax}");
}

#[test]
fn what_cannot_be_excited_is_refused() {
    let model = Model::new(&common::description("five_link.urdf")).unwrap();
    let refused = |o: Options| excite(&model, &o).unwrap_err().to_string();
    let mut o = options(8.0, 10, 100.0);
    o.harmonics = 1;
    assert!(refused(o).contains("--harmonics 1: must be at least 2"));
    let mut o = options(8.0, 10, 100.0);
    o.base_frequency = Some(0.3);
    assert!(
        refused(o).contains("must be a whole number of them"),
        "not whole periods"
    );
    let mut o = options(8.0, 10, 100.0);
    o.loop_margin = Some(1e3);
    assert!(refused(o).contains("at the reference configuration"));
    let mut o = options(8.0, 10, 1.0);
    o.harmonics = 5;
    assert!(refused(o).contains("not below half the rate"));
    let mut o = options(f64::NAN, 10, 100.0);
    o.harmonics = 5;
    assert!(refused(o).contains("--duration NaN"));
    // A reference on the edge of the range: no room to move.
    let text = std::fs::read_to_string(common::urdf("palletizer.urdf"))
        .unwrap()
        .replacen(
            "<limit lower=\"-3.14\" upper=\"3.14\"",
            "<limit lower=\"0\" upper=\"3.14\"",
            1,
        );
    let d = loopdyn::model::Description::from_str(&text, "edge.urdf").unwrap();
    let m = Model::new(&d).unwrap();
    match excite(&m, &options(8.0, 10, 100.0)) {
        Err(ExciteError::NoRoom { joint, .. }) => assert_eq!(joint, "j1_base"),
        other => panic!("{other:?}"),
    }
}

/// A limit (range and speed) on a joint the closure moves (passive in five_link.urdf, coupled
/// in five_link_explicit.urdf) holds at every sample: its position from the closure solved by a
/// pipeline along the written samples, not excite's own walk.
#[test]
fn passive_and_coupled_joints_stay_in_their_limits() {
    for name in ["five_link.urdf", "five_link_explicit.urdf"] {
        let plain = common::pipeline(name, &[]);
        let j5 = plain.model().joint_index("joint5").unwrap();
        let q50 = plain.reference_q()[j5 - 1];
        let (lo5, hi5) = (q50 - 0.3, q50 + 0.3);
        let text = std::fs::read_to_string(common::urdf(name)).unwrap().replacen(
            "<joint name=\"joint5\" type=\"continuous\">",
            &format!("<joint name=\"joint5\" type=\"revolute\"><limit lower=\"{lo5}\" upper=\"{hi5}\" effort=\"1\" velocity=\"0.6\"/>"),
            1,
        );
        assert!(text.contains(&format!("upper=\"{hi5}\"")), "{name}");
        let d = loopdyn::model::Description::from_str(&text, name).unwrap();
        let model = Model::new(&d).unwrap();
        let e = excite(&model, &options(8.0, 60, 100.0)).unwrap();
        let mut p = loopdyn::pipeline::Pipeline::new(model.clone(), &[]).unwrap();
        let na = model.n_actuated();
        let (mut q, mut qd, mut qdd) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &t in &e.times {
            e.series.state(t, &mut q, &mut qd, &mut qdd);
            p.step(&q, &qd, &qdd).unwrap();
            let (q5, v5) = (p.q()[j5 - 1], p.qd()[j5 - 1]);
            assert!(v5.abs() <= 0.6 + 1e-9, "{name}: q̇5 = {v5} at t = {t}");
            assert!(
                (lo5 - 1e-9..=hi5 + 1e-9).contains(&q5),
                "{name}: q5 = {q5} at t = {t} outside [{lo5}, {hi5}]"
            );
            (lo, hi) = (lo.min(q5), hi.max(q5));
        }
        // Without the limit joint 5 would swing by about ±2 rad: the limit binds.
        assert!(hi - lo > 0.1, "{name}: joint5 moves only over [{lo}, {hi}]");
    }
}

#[test]
fn sample_counts_and_harmonics_are_checked() {
    let model = Model::new(&common::description("five_link.urdf")).unwrap();
    let refused = |o: Options| excite(&model, &o).unwrap_err().to_string();
    let o = options(2.0, 10, 100.3);
    assert!(refused(o).contains("must be a whole number of them, so that the last sample"));
    let mut o = options(2.0, 10, 1e4);
    o.harmonics = 51;
    assert!(refused(o).contains("--harmonics 51: at most 50"));
}
