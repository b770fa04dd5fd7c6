//! Forward dynamics and trajectory sensitivity: σ from eq. 13 against finite differences of
//! simulations with the parameter perturbed; simulate(τ_c(trajectory)) returns the trajectory.

mod common;

use common::*;
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::ode::Tolerances;
use loopdyn::pipeline::Pipeline;
use loopdyn::sensitivity::Integration;
use loopdyn::simulation::simulate;

type Traj = fn(f64, &mut [f64], &mut [f64], &mut [f64]);

fn five_link_traj(t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]) {
    q.copy_from_slice(&[
        0.3 * t.sin(),
        1.2 + 0.4 * (1.3 * t).sin(),
        0.2 * (0.7 * t).cos(),
    ]);
    v.copy_from_slice(&[
        0.3 * t.cos(),
        0.52 * (1.3 * t).cos(),
        -0.14 * (0.7 * t).sin(),
    ]);
    a.copy_from_slice(&[
        -0.3 * t.sin(),
        -0.676 * (1.3 * t).sin(),
        -0.098 * (0.7 * t).cos(),
    ]);
}

fn palletizer_traj(t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]) {
    // j1_base, j2_lower_arm, j4_flange, j3_crank (URDF order of the actuated joints)
    let amp = [0.5, 0.2, 0.8, 0.25];
    let w = [0.9, 1.1, 1.7, 1.3];
    let off = [0.1, 0.05, 0.0, -0.1];
    for k in 0..4 {
        q[k] = off[k] + amp[k] * (w[k] * t).sin();
        v[k] = amp[k] * w[k] * (w[k] * t).cos();
        a[k] = -amp[k] * w[k] * w[k] * (w[k] * t).sin();
    }
}

fn pipeline_of(d: &Description, params: &[ParamId]) -> Pipeline {
    Pipeline::new(Model::with_gravity(d, [0.0, 0.0, -G]).unwrap(), params).unwrap()
}

const TIGHT: Tolerances = Tolerances {
    rtol: 1e-12,
    atol: 1e-13,
    h_min: 1e-12,
};

/// τ_c along the nominal trajectory, with the nominal parameters.
fn nominal_torque(d: &Description, traj: Traj) -> impl FnMut(f64, &mut [f64]) {
    let mut p = pipeline_of(d, &[]);
    let na = p.model().n_actuated();
    let (mut q, mut v, mut a) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    move |t, tau| {
        traj(t, &mut q, &mut v, &mut a);
        p.step(&q, &v, &a).unwrap();
        tau.copy_from_slice(p.tau_c());
    }
}

/// Simulates the robot `d` under the torques that drive the nominal robot `nominal` along `traj`.
fn run(d: &Description, nominal: &Description, traj: Traj, times: &[f64]) -> Vec<Vec<f64>> {
    let mut p = pipeline_of(d, &[]);
    let na = p.model().n_actuated();
    let (mut q0, mut v0, mut a0) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    traj(times[0], &mut q0, &mut v0, &mut a0);
    let mut tau = nominal_torque(nominal, traj);
    let (states, r) = simulate(&mut p, &mut tau, &q0, &v0, times, &TIGHT);
    r.unwrap();
    states
}

#[test]
fn forward_and_inverse_dynamics_round_trip() {
    for (file, traj) in [
        ("five_link.urdf", five_link_traj as Traj),
        ("five_link.urdf with drives", five_link_traj as Traj),
        ("palletizer.urdf with drives", palletizer_traj as Traj),
        ("palletizer.urdf", palletizer_traj),
        (
            "four_bar.urdf",
            |t, q: &mut [f64], v: &mut [f64], a: &mut [f64]| {
                q[0] = std::f64::consts::FRAC_PI_2 + 1.5 * t + 0.8 * t * t;
                v[0] = 1.5 + 1.6 * t;
                a[0] = 1.6;
            },
        ),
    ] {
        let d = match file.strip_suffix(" with drives") {
            Some(f) => with_drives(f),
            None => description(file),
        };
        let times: Vec<f64> = (0..=10).map(|k| 0.1 * k as f64).collect();
        let states = run(&d, &d, traj, &times);
        let na = states[0].len() / 2;
        for (t, s) in times.iter().zip(&states) {
            let (mut q, mut v, mut a) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
            traj(*t, &mut q, &mut v, &mut a);
            for k in 0..na {
                assert_close(&format!("{file} t = {t}: q[{k}]"), s[k], q[k], 1e-8);
                assert_close(&format!("{file} t = {t}: dq[{k}]"), s[na + k], v[k], 1e-8);
            }
        }
    }
}

fn check_sigma(file: &str, traj: Traj, params: &[&str]) {
    check_sigma_of(&description(file), file, traj, params)
}

fn check_sigma_of(d: &Description, file: &str, traj: Traj, params: &[&str]) {
    let d = d.clone();
    let ids = ParamId::parse_list(
        &d,
        &params.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap();
    let p = pipeline_of(&d, &ids);
    let mut ts = p.trajectory_sensitivity().unwrap();
    let times: Vec<f64> = (0..=5).map(|k| 0.2 * k as f64).collect();
    let na = p.model().n_actuated();
    let mut sigma_at = vec![ts.sigma().clone()];
    for w in times.windows(2) {
        ts.advance(&mut |t, q, v, a| traj(t, q, v, a), w[0], w[1])
            .unwrap();
        sigma_at.push(ts.sigma().clone());
    }
    for (k, id) in ids.iter().enumerate() {
        let v0 = id.value(&d);
        let h = 1e-3 * v0.abs().max(1.0);
        // q_a(T; p) by simulation with the nominal torques, differentiated by p.
        let mut sim = |x: f64| -> Vec<f64> {
            run(&id.with_value(&d, x), &d, traj, &times)
                .into_iter()
                .flat_map(|s| s[..na].to_vec())
                .collect()
        };
        let fd = derivative(&mut sim, v0, h);
        let scale = fd.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-6);
        for (i, _) in times.iter().enumerate() {
            for a in 0..na {
                assert_close(
                    &format!("{file}: sigma[{a}] for {} at t = {}", params[k], times[i]),
                    sigma_at[i][(a, k)],
                    fd[i * na + a],
                    1e-6 * scale,
                );
            }
        }
    }
}

/// Drive terms: the armature in D_c, friction in the bias and in ∂τ_c/∂q̇_a, on the affine
/// five-link loop and the palletizer's (not affine) loops.
#[test]
fn drive_term_trajectory_sensitivity_matches_perturbed_simulations() {
    check_sigma_of(
        &with_drives("five_link.urdf"),
        "five_link.urdf with drives",
        five_link_traj,
        &[
            "joint1/viscous",
            "joint3/coulomb",
            "joint5/armature",
            "joint4/offset",
            "link2/mass",
        ],
    );
    check_sigma_of(
        &with_drives("palletizer.urdf"),
        "palletizer.urdf with drives",
        palletizer_traj,
        &[
            "push_rod_joint/viscous",
            "j3_crank/armature",
            "j1_base/coulomb",
        ],
    );
}

#[test]
fn five_link_trajectory_sensitivity_matches_perturbed_simulations() {
    check_sigma(
        "five_link.urdf",
        five_link_traj,
        &[
            "link2/mass",
            "link3/mass",
            "link5/izz",
            "joint3/origin_x",
            "link4/com_x",
        ],
    );
}

#[test]
fn palletizer_trajectory_sensitivity_matches_perturbed_simulations() {
    check_sigma(
        "palletizer.urdf",
        palletizer_traj,
        &[
            "flange/mass",
            "upper_arm/iyy",
            "wrist_pitch/origin_x",
            "lower_arm/com_z",
        ],
    );
}

#[test]
fn trajectory_17_singularity_is_reported() {
    let d = description("five_link.urdf");
    let ids = ParamId::parse_list(&d, &["link2/mass".to_string()]).unwrap();
    let p = pipeline_of(&d, &ids);
    let mut ts = p.trajectory_sensitivity().unwrap();
    let traj17 = |t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]| {
        q.copy_from_slice(&[t, std::f64::consts::FRAC_PI_2 + 2.0 * t, t]);
        v.copy_from_slice(&[1.0, 2.0, 1.0]);
        a.fill(0.0);
    };
    let err = ts
        .advance(&mut |t, q, v, a| traj17(t, q, v, a), 0.0, 2.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("singular"), "{err}");
    let t = reported_time(&err);
    assert!(
        (t - std::f64::consts::FRAC_PI_2).abs() < 0.01,
        "reported at t = {t}: {err}"
    );
}

/// The largest error of σ and σ̇ pushed along a stream of `traj` sampled at `rate` for 2 s by
/// `integration`, against the adaptive scheme at rtol 1e-12 on the same samples (hence the
/// same Hermite nominal), each relative to the reference's largest |σ| (|σ̇|) over the run.
fn stream_error(
    d: &Description,
    params: &[&str],
    traj: Traj,
    rate: f64,
    integration: Integration,
) -> (f64, f64) {
    let ids =
        ParamId::parse_list(d, &params.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let p = pipeline_of(d, &ids);
    let mut got = p.streaming_trajectory(integration).unwrap();
    let mut want = p
        .streaming_trajectory(Integration::Adaptive(TIGHT))
        .unwrap();
    let na = p.model().n_actuated();
    let (mut q, mut v, mut a) = (vec![0.0; na], vec![0.0; na], vec![0.0; na]);
    let (mut err, mut scale) = ([0.0f64; 2], [0.0f64; 2]);
    for k in 0..=(2.0 * rate) as usize {
        let t = k as f64 / rate;
        traj(t, &mut q, &mut v, &mut a);
        got.push(t, (&q, &v, &a)).unwrap();
        want.push(t, (&q, &v, &a)).unwrap();
        for (i, (g, w)) in [(got.sigma(), want.sigma()), (got.dsigma(), want.dsigma())]
            .into_iter()
            .enumerate()
        {
            err[i] = err[i].max((g - w).amax());
            scale[i] = scale[i].max(w.amax());
        }
    }
    (err[0] / scale[0], err[1] / scale[1])
}

/// The live scheme (two-stage Gauss–Legendre, one step per sample down to 500 Hz) against the
/// adaptive one at rtol 1e-12, at 1 kHz and at slower rates (several steps per sample), on the
/// affine five-link robot (also with drive terms, and with 30 times their Coulomb friction:
/// σ̇'s decay near a velocity reversal then takes a few steps), its explicit (not affine) twin
/// and the palletizer, with inertial, geometric and drive parameters.
///
/// Measured (relative to the largest |σ|, |σ̇|): 1.8e-12 at 1 kHz and 3e-11 at 500 to 100 Hz
/// without drive terms; 4.2e-9 and 6.7e-8 with them; 1.1e-7 and 1.7e-6 (σ̇) with the heavy
/// friction. Quartering the step divides the error by ~256 (order 4) down to ~1e-14: the
/// reference is that good, and the error is the scheme's.
#[test]
fn the_live_scheme_matches_the_tight_adaptive_one() {
    const FIVE: [&str; 5] = [
        "link2/mass",
        "link3/mass",
        "link5/izz",
        "joint3/origin_x",
        "link4/com_x",
    ];
    let mut heavy_friction = with_drives_text("five_link.urdf");
    for k in 0..5 {
        let c = drive_of(k)[1];
        heavy_friction = heavy_friction.replace(
            &format!("friction=\"{c}\""),
            &format!("friction=\"{}\"", 30.0 * c),
        );
    }
    struct Case {
        name: &'static str,
        d: Description,
        params: &'static [&'static str],
        traj: Traj,
        /// Bounds at 1 kHz, and at 500, 200 and 100 Hz.
        at_1k: f64,
        slower: f64,
    }
    let cases = [
        Case {
            name: "five_link.urdf",
            d: description("five_link.urdf"),
            params: &FIVE,
            traj: five_link_traj,
            at_1k: 1e-10,
            slower: 1e-9,
        },
        Case {
            name: "five_link.urdf with drives",
            d: with_drives("five_link.urdf"),
            params: &[
                "joint1/viscous",
                "joint3/coulomb",
                "joint5/armature",
                "joint4/offset",
            ],
            traj: five_link_traj,
            at_1k: 1e-7,
            slower: 1e-6,
        },
        Case {
            name: "five_link.urdf with heavy friction",
            d: Description::from_str(&heavy_friction, "five_link.urdf").unwrap(),
            params: &["joint1/viscous", "joint3/coulomb", "link2/mass"],
            traj: five_link_traj,
            at_1k: 1e-6,
            slower: 2e-5,
        },
        Case {
            name: "five_link_explicit.urdf",
            d: description("five_link_explicit.urdf"),
            params: &FIVE,
            traj: five_link_traj,
            at_1k: 1e-10,
            slower: 1e-9,
        },
        Case {
            name: "palletizer.urdf",
            d: description("palletizer.urdf"),
            params: &[
                "flange/mass",
                "upper_arm/iyy",
                "wrist_pitch/origin_x",
                "lower_arm/com_z",
            ],
            traj: palletizer_traj,
            at_1k: 1e-10,
            slower: 1e-9,
        },
    ];
    for Case {
        name,
        d,
        params,
        traj,
        at_1k,
        slower,
    } in &cases
    {
        let mut at_rate = 0.0;
        for rate in [1000.0, 500.0, 200.0, 100.0] {
            let (s, ds) = stream_error(d, params, *traj, rate, Integration::LIVE);
            let bound = if rate == 1000.0 { *at_1k } else { *slower };
            assert!(
                s <= bound && ds <= bound,
                "{name} at {rate} Hz: sigma {s:.2e}, dsigma {ds:.2e} (bound {bound:.0e})"
            );
            if rate == 1000.0 {
                at_rate = s.max(ds);
            }
        }
        let (s, ds) = stream_error(
            d,
            params,
            *traj,
            1000.0,
            Integration::FixedStep { max_step: 0.25e-3 },
        );
        assert!(
            s.max(ds) <= (at_rate / 100.0).max(1e-13),
            "{name}: a quarter of the step leaves {:.2e} (from {at_rate:.2e})",
            s.max(ds)
        );
    }
}
