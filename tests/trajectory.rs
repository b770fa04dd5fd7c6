//! Forward dynamics and trajectory sensitivity: σ from eq. 13 against finite differences of
//! simulations with the parameter perturbed; simulate(τ_c(trajectory)) returns the trajectory.

mod common;

use common::*;
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::ode::Tolerances;
use loopdyn::pipeline::Pipeline;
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
