//! The paper's printed equations, typed in, against the library.

mod common;

use common::paper::*;
use common::*;
use std::f64::consts::PI;

#[test]
fn two_link_matches_eq3_and_eq16() {
    let mut p = pipeline("two_link.urdf", &["link2/mass", "link1/mass"]);
    let mut rng = Rng::new(1);
    for _ in 0..200 {
        let (q, dq, ddq) = (
            rng.vec(2, -PI, PI),
            rng.vec(2, -3.0, 3.0),
            rng.vec(2, -5.0, 5.0),
        );
        p.step(&q, &dq, &ddq).unwrap();
        let want = eq3(&q, &dq, &ddq, 2.0, 1.5);
        let eta = eq16(&q, &dq, &ddq);
        for k in 0..2 {
            assert_close(
                "tau (eq. 3)",
                p.tau_c()[k],
                want[k],
                1e-12 * want[k].abs().max(1.0),
            );
            assert_close(
                "d tau / d m2 (eq. 16)",
                p.eta()[(k, 0)],
                eta[k],
                1e-12 * eta[k].abs().max(1.0),
            );
            // Eq. 3 is linear in m1: its m1-coefficient is eq. 3 at m1 = 1, m2 = 0 without the m2 part.
            let d_m1 = eq3(&q, &dq, &ddq, 1.0, 0.0)[k];
            assert_close(
                "d tau / d m1",
                p.eta()[(k, 1)],
                d_m1,
                1e-12 * d_m1.abs().max(1.0),
            );
        }
    }
}

/// Random regular states: the parallelogram stays away from folding flat (q2 − q4 ∈ (0.3, π − 0.3)).
fn random_states(n: usize, seed: u64) -> Vec<([f64; 3], [f64; 3], [f64; 3])> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let q4 = rng.uniform(-1.5, 1.5);
            let qa = [rng.uniform(-PI, PI), q4 + rng.uniform(0.3, PI - 0.3), q4];
            let d = |r: &mut Rng, a: f64| [r.uniform(-a, a), r.uniform(-a, a), r.uniform(-a, a)];
            (qa, d(&mut rng, 2.0), d(&mut rng, 4.0))
        })
        .collect()
}

#[test]
fn five_link_w_is_eq9() {
    let want = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 1.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, -1.0],
    ];
    for file in ["five_link.urdf", "five_link_explicit.urdf"] {
        let mut p = pipeline(file, &[]);
        for (qa, dqa, ddqa) in random_states(50, 2) {
            p.step(&qa, &dqa, &ddqa).unwrap();
            for i in 0..5 {
                for k in 0..3 {
                    assert_close(
                        &format!("{file}: W[{i}][{k}]"),
                        p.w()[(i, k)],
                        want[i][k],
                        1e-12,
                    );
                }
            }
        }
    }
}

#[test]
fn five_link_tau4_is_the_appendix_t4() {
    for file in ["five_link.urdf", "five_link_explicit.urdf"] {
        let mut p = pipeline(file, &["link3/mass", "link2/mass"]);
        for (qa, dqa, ddqa) in random_states(300, 3) {
            p.step(&qa, &dqa, &ddqa).unwrap();
            let s = eq8(qa, dqa, ddqa);
            let want = t4(&s.q, &s.dq, &s.ddq, &M, &L);
            assert_close(
                &format!("{file}: tau4c vs T[4]"),
                p.tau_c()[2],
                want,
                1e-12 * want.abs().max(1.0),
            );
            // T[4] is linear in the masses: ∂T4/∂m3 and ∂T4/∂m2 (= 0, as Fig. 4 says).
            let d_m3 = t4(&s.q, &s.dq, &s.ddq, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], &L);
            assert_close(
                "d tau4c / d m3",
                p.eta()[(2, 0)],
                d_m3,
                1e-12 * d_m3.abs().max(1.0),
            );
            assert_close("d tau4c / d m2", p.eta()[(2, 1)], 0.0, 1e-12);
            // The solved passive joints are eq. 8 (the reference puts q3 on its branch).
            for (i, name) in [(3, "q3"), (5, "q5")] {
                assert_close(name, p.q()[i - 1], s.q[i], 1e-10);
                assert_close(&format!("d{name}"), p.qd()[i - 1], s.dq[i], 1e-10);
                assert_close(&format!("dd{name}"), p.qdd()[i - 1], s.ddq[i], 1e-10);
            }
        }
    }
}

#[test]
fn trajectory_17_geometric_and_explicit_closures_agree() {
    let mut geo = pipeline("five_link.urdf", &["link2/mass", "link3/mass"]);
    let mut exp = pipeline("five_link_explicit.urdf", &["link2/mass", "link3/mass"]);
    for k in 0..=2000 {
        let t = k as f64 * 1e-3;
        let (qa, dqa, ddqa) = ([t, PI / 2.0 + 2.0 * t, t], [1.0, 2.0, 1.0], [0.0; 3]);
        exp.step(&qa, &dqa, &ddqa).unwrap();
        geo.step(&qa, &dqa, &ddqa)
            .unwrap_or_else(|e| panic!("t = {t}: {e}"));
        // At t = π/2 the parallelogram folds flat (q2 − q4 = π), a singular configuration of
        // the geometric closure: its constraint Jacobian's condition number grows as
        // 1/|sin(q2 − q4)| and the rounding in its redundant rows reaches the accelerations
        // as its cube (measured). 1e-10 holds wherever |sin(q2 − q4)| ≥ 0.1.
        let fold = (qa[1] - qa[2]).sin().abs();
        let tol = 1e-10 * (0.1 / fold).powi(3).max(1.0);
        for a in 0..3 {
            let scale = exp.tau_c()[a].abs().max(1.0);
            assert_close(
                &format!("t = {t}: tau_c[{a}]"),
                geo.tau_c()[a],
                exp.tau_c()[a],
                tol * scale,
            );
            for s in 0..2 {
                assert_close("eta", geo.eta()[(a, s)], exp.eta()[(a, s)], tol * scale);
            }
        }
        for i in 0..5 {
            assert_close(&format!("t = {t}: q[{i}]"), geo.q()[i], exp.q()[i], 1e-10);
            assert_close(&format!("t = {t}: dq[{i}]"), geo.qd()[i], exp.qd()[i], tol);
        }
        // Trajectory 17 has no acceleration of the actuated joints, and τ4c = T[4] still holds.
        let s = eq8(qa, dqa, ddqa);
        let want = t4(&s.q, &s.dq, &s.ddq, &M, &L);
        assert_close(
            "tau4c vs T[4]",
            geo.tau_c()[2],
            want,
            tol * want.abs().max(1.0),
        );
        assert_close(
            "explicit tau4c vs T[4]",
            exp.tau_c()[2],
            want,
            1e-12 * want.abs().max(1.0),
        );
        // Fig. 4: torque 4 is independent of m2.
        assert_close("eta m2 on tau4", geo.eta()[(2, 0)], 0.0, 1e-12);
    }
}

/// τ_c · q̇_a = dE/dt, with E from closed-form positions of the bodies (no library dynamics).
fn power_balance(
    file: &str,
    traj: &dyn Fn(f64) -> (Vec<f64>, Vec<f64>, Vec<f64>),
    bodies: &dyn Fn(f64) -> Vec<(f64, [f64; 3], f64, f64)>,
) {
    // bodies(t): (mass, centre of mass, angle of the link about the plane's normal, inertia about it)
    let energy = |t: f64| -> f64 {
        let h = 1e-5;
        let (b, bp, bm) = (bodies(t), bodies(t + h), bodies(t - h));
        let mut e = 0.0;
        for k in 0..b.len() {
            let (m, p, _, i) = b[k];
            let v: Vec<f64> = (0..3)
                .map(|c| (bp[k].1[c] - bm[k].1[c]) / (2.0 * h))
                .collect();
            let w = (bp[k].2 - bm[k].2) / (2.0 * h);
            e += 0.5 * m * v.iter().map(|x| x * x).sum::<f64>() + 0.5 * i * w * w + m * G * p[2];
        }
        e
    };
    let mut p = pipeline(file, &[]);
    for k in 0..40 {
        let t = 0.05 * k as f64;
        let (qa, dqa, ddqa) = traj(t);
        p.step(&qa, &dqa, &ddqa).unwrap();
        let power: f64 = p.tau_c().iter().zip(&dqa).map(|(a, b)| a * b).sum();
        let de = derivative(&mut |s| vec![energy(s)], t, 1e-3)[0];
        assert_close(
            &format!("{file} t = {t}: power vs dE/dt"),
            power,
            de,
            1e-6 * power.abs().max(1.0),
        );
    }
}

#[test]
fn five_link_power_balance() {
    let traj = |t: f64| {
        (
            vec![
                0.3 * t.sin(),
                1.2 + 0.4 * (1.3 * t).sin(),
                0.2 * (0.7 * t).cos(),
            ],
            vec![
                0.3 * t.cos(),
                0.52 * (1.3 * t).cos(),
                -0.14 * (0.7 * t).sin(),
            ],
            vec![
                -0.3 * t.sin(),
                -0.676 * (1.3 * t).sin(),
                -0.098 * (0.7 * t).cos(),
            ],
        )
    };
    let bodies = move |t: f64| {
        let (qa, _, _) = traj(t);
        let (q1, q2, q4) = (qa[0], qa[1], qa[2]);
        // In the arm plane: horizontal distance r from the axis and height z; the plane turns with q1.
        // Link 3 is parallel to link 4 and link 5 to link 2 (eq. 8).
        let pts = [
            (2.0, 0.0, 1.0),
            (1.0, 0.5 * q2.cos(), 2.0 + 0.5 * q2.sin()),
            (
                1.0,
                q2.cos() + 0.5 * q4.cos(),
                2.0 + q2.sin() + 0.5 * q4.sin(),
            ),
            (1.0, 0.5 * q4.cos(), 2.0 + 0.5 * q4.sin()),
            (
                1.0,
                q4.cos() + 0.5 * q2.cos(),
                2.0 + q4.sin() + 0.5 * q2.sin(),
            ),
        ];
        pts.iter()
            .map(|&(m, r, z)| (m, [r * q1.cos(), r * q1.sin(), z], 0.0, 0.0))
            .collect::<Vec<_>>()
    };
    power_balance("five_link.urdf", &traj, &bodies);
    power_balance("five_link_explicit.urdf", &traj, &bodies);
}

/// The four-bar's closure in closed form (circle intersection), on the reference's branch.
fn four_bar_angles(theta: f64) -> (f64, f64) {
    let (a, b, c, d) = (0.5, 1.3, 0.9, 1.2);
    let ax = [a * theta.cos(), a * theta.sin()];
    let e0 = [d - ax[0], -ax[1]];
    let dist = (e0[0] * e0[0] + e0[1] * e0[1]).sqrt();
    let e = [e0[0] / dist, e0[1] / dist];
    let x = (b * b - c * c + dist * dist) / (2.0 * dist);
    let h = (b * b - x * x).sqrt();
    let bp = [ax[0] + x * e[0] - h * e[1], ax[1] + x * e[1] + h * e[0]];
    let phi = (bp[1] - ax[1]).atan2(bp[0] - ax[0]);
    let psi = bp[1].atan2(bp[0] - d);
    (phi, psi)
}

#[test]
fn four_bar_power_balance_catches_the_jdot_qdot_term() {
    let theta = |t: f64| PI / 2.0 + 1.5 * t + 0.8 * t * t;
    let traj = move |t: f64| (vec![theta(t)], vec![1.5 + 1.6 * t], vec![1.6]);
    let bodies = move |t: f64| {
        let th = theta(t);
        let (phi, psi) = four_bar_angles(th);
        // Rotation about −y by angle α: (x, z) ↦ (x cos α − z sin α, x sin α + z cos α).
        let rot =
            |x: f64, z: f64, al: f64| (x * al.cos() - z * al.sin(), x * al.sin() + z * al.cos());
        let crank = rot(0.25, 0.01, th);
        let (cx, cz) = rot(0.65, 0.0, phi);
        let rocker = rot(0.45, -0.02, psi);
        vec![
            (1.0, [crank.0, 0.0, crank.1], th, 0.0213),
            (
                2.0,
                [0.5 * th.cos() + cx, 0.02, 0.5 * th.sin() + cz],
                phi,
                0.2822,
            ),
            (1.5, [1.2 + rocker.0, 0.0, rocker.1], psi, 0.1014),
        ]
    };
    power_balance("four_bar.urdf", &traj, &bodies);
    // And the passive angles are the circle intersection's.
    let mut p = pipeline("four_bar.urdf", &[]);
    for k in 0..100 {
        let t = 0.02 * k as f64;
        let (qa, dqa, ddqa) = traj(t);
        p.step(&qa, &dqa, &ddqa).unwrap();
        let (phi, psi) = four_bar_angles(qa[0]);
        assert_close("coupler", p.deviation(2, phi - qa[0]), 0.0, 1e-10);
        assert_close("rocker", p.deviation(3, psi), 0.0, 1e-10);
    }
}

#[test]
fn affine_closures_are_found_and_agree_with_newton() {
    // A parallelogram's passive joints are affine in the actuated ones; a general four-bar's
    // are not.
    for (file, affine) in [
        ("five_link.urdf", true),
        ("palletizer.urdf", true),
        ("four_bar.urdf", false),
    ] {
        let p = pipeline(file, &[]);
        assert_eq!(p.is_affine(), affine, "{file}");
    }
    // Every sample through the affine shortcut equals Newton's solution of the loops.
    let mut fast = pipeline("five_link.urdf", &["link2/mass", "link3/mass"]);
    let mut newton = pipeline("five_link.urdf", &["link2/mass", "link3/mass"]);
    newton.disable_affine_closure();
    for (q, dq, ddq) in random_states(200, 5) {
        fast.step(&q, &dq, &ddq).unwrap();
        newton.step(&q, &dq, &ddq).unwrap();
        for k in 0..3 {
            let scale = newton.tau_c()[k].abs().max(1.0);
            assert_close("tau_c", fast.tau_c()[k], newton.tau_c()[k], 1e-10 * scale);
            for p in 0..2 {
                let (a, b) = (fast.eta()[(k, p)], newton.eta()[(k, p)]);
                assert_close("eta", a, b, 1e-10 * b.abs().max(1.0));
            }
        }
        assert_eq!(fast.iterations(), 0);
    }
}
