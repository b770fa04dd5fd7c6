//! The closure on inputs a stream can bring: angles many turns away from the reference (the
//! same configuration as their remainder modulo 2π), and angles no double can resolve.

mod common;

use common::*;
use loopdyn::model::{Description, Model};
use loopdyn::pipeline::Pipeline;

/// q2 = 250 000 turns + 1e-3 rad: the configuration of q2 = 1e-3, solved as that (the walk from
/// the reference takes the short way round), to within what the large angle itself resolves.
#[test]
fn whole_turns_are_the_same_configuration() {
    let turns = 250_000.0 * std::f64::consts::TAU;
    for file in ["five_link.urdf", "four_bar.urdf"] {
        let (qa, far, mass): (Vec<f64>, Vec<f64>, &str) = match file {
            "five_link.urdf" => (
                vec![0.3, 1e-3, -1.0],
                vec![0.3, 1e-3 + turns, -1.0],
                "link2/mass",
            ),
            _ => (vec![2.0], vec![2.0 + turns], "coupler/mass"),
        };
        let (dq, ddq) = (vec![0.5; qa.len()], vec![-0.2; qa.len()]);
        let mut near = pipeline(file, &[mass]);
        near.step(&qa, &dq, &ddq).unwrap();
        let mut wound = pipeline(file, &[mass]);
        wound.step(&far, &dq, &ddq).unwrap();
        // The angle's own resolution (ulp of 1.57e6 rad, 2.3e-10) times the torques' slope.
        for k in 0..qa.len() {
            let scale = near.tau_c()[k].abs().max(1.0);
            assert_close(
                &format!("{file}: tau_c[{k}]"),
                wound.tau_c()[k],
                near.tau_c()[k],
                1e-7 * scale,
            );
            assert_close(
                &format!("{file}: eta[{k}]"),
                wound.eta()[(k, 0)],
                near.eta()[(k, 0)],
                1e-7 * near.eta()[(k, 0)].abs().max(1.0),
            );
        }
        assert!(
            wound.residual() < 1e-9,
            "{file}: residual {}",
            wound.residual()
        );
    }
}

/// An angle of 1e17 rad (a spacing of 16 rad between doubles) is refused at once, and the next
/// sample of the stream solves again.
#[test]
fn unresolvable_angles_are_refused() {
    let mut p = pipeline("four_bar.urdf", &[]);
    let err = p.step(&[1e17], &[0.0], &[0.0]).unwrap_err().to_string();
    assert!(err.contains("1e17") && err.contains("1e9 rad"), "{err}");
    p.restart();
    p.step(&[2.0], &[0.0], &[0.0]).unwrap();
    assert!(p.residual() < 1e-12);
}

/// The four-bar text with its base link renamed `frame`, hung from a new root `world` by
/// `joint` (a `<joint>` element's attributes and children), `actuated` its actuated joints.
fn four_bar_on(joint: &str, actuated: &str) -> Description {
    let text = std::fs::read_to_string(urdf("four_bar.urdf")).unwrap();
    let text = text
        .replace("\"base_link\"", "\"frame\"")
        .replace(
            "<link name=\"frame\"/>",
            &format!("<link name=\"world\"/><link name=\"frame\"/><joint name=\"mount\" {joint}<parent link=\"world\"/><child link=\"frame\"/></joint>"),
        )
        .replace("joints=\"crank_joint\"", &format!("joints=\"{actuated}\""));
    Description::from_str(&text, "four_bar_on").unwrap_or_else(|e| panic!("{e}"))
}

fn rot_x(a: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = a.sin_cos();
    [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]
}

/// A planar loop whose plane is oblique in the base (the four-bar under a fixed, rotated mount)
/// or moves with a link turning across its normal (a revolute mount about x, at rest): the
/// same mechanism as the four-bar, so its crank torque is the four-bar's under gravity seen in
/// the mount's frame, whatever rows the closure keeps.
#[test]
fn planar_loops_in_a_tilted_or_moving_plane_are_the_same_mechanism() {
    let g = [0.0, 0.0, -G];
    let cases: [(&str, &str, f64); 2] = [
        (
            r#"type="fixed"><origin xyz="0.1 -0.2 0.3" rpy="0.7 0 0"/>"#,
            "crank_joint",
            0.7,
        ),
        (
            r#"type="revolute"><origin xyz="0.1 -0.2 0.3"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>"#,
            "mount crank_joint",
            0.7,
        ),
    ];
    let mut rng = Rng::new(7);
    for (joint, actuated, tilt) in cases {
        let moving = actuated.starts_with("mount");
        let mounted = Model::with_gravity(&four_bar_on(joint, actuated), g).unwrap();
        let mut p = Pipeline::new(mounted, &[]).unwrap();
        // Gravity in the mount's frame: g turned by −tilt about x.
        let local = Model::with_gravity(&description("four_bar.urdf"), rot_x(-tilt, g)).unwrap();
        let mut flat = Pipeline::new(local, &[]).unwrap();
        for _ in 0..200 {
            let (q, dq, ddq) = (
                std::f64::consts::FRAC_PI_2 + rng.uniform(-0.4, 0.4),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-5.0, 5.0),
            );
            let (qa, dqa, ddqa) = if moving {
                (vec![tilt, q], vec![0.0, dq], vec![0.0, ddq])
            } else {
                (vec![q], vec![dq], vec![ddq])
            };
            p.step(&qa, &dqa, &ddqa).unwrap();
            flat.step(&[q], &[dq], &[ddq]).unwrap();
            let crank = p.tau_c()[qa.len() - 1];
            assert_close(
                "crank torque",
                crank,
                flat.tau_c()[0],
                1e-11 * flat.tau_c()[0].abs().max(1.0),
            );
            assert!(p.residual() < 1e-13, "residual {}", p.residual());
        }
    }
}

/// The four-bar with the rocker's axis tilted by 1e-7 rad: the loop is no longer planar and
/// its revolute cut over-constrains it, so it closes in the least-squares sense, with the
/// residual reported, and τ_c moves from the exact four-bar's by about the tilt.
#[test]
fn a_nearly_planar_loop_closes_in_least_squares() {
    let text = std::fs::read_to_string(urdf("four_bar.urdf")).unwrap();
    let rocker = "<origin xyz=\"1.2 0 0\" rpy=\"0 0 0\"/>\n    <axis xyz=\"0 -1 0\"/>";
    assert!(text.contains(rocker));
    let tilted = text.replace(
        rocker,
        "<origin xyz=\"1.2 0 0\" rpy=\"0 0 0\"/>\n    <axis xyz=\"1e-7 -1 0\"/>",
    );
    let g = [0.0, 0.0, -G];
    let mut p = Pipeline::new(
        Model::with_gravity(&Description::from_str(&tilted, "tilted").unwrap(), g).unwrap(),
        &[],
    )
    .unwrap();
    let mut exact = pipeline("four_bar.urdf", &[]);
    let mut worst = 0.0f64;
    for k in 0..500 {
        let t = k as f64 * 1e-3;
        let (q, dq, ddq) = (
            std::f64::consts::FRAC_PI_2 + 0.3 * (3.0 * t).sin(),
            0.9 * (3.0 * t).cos(),
            -2.7 * (3.0 * t).sin(),
        );
        p.step(&[q], &[dq], &[ddq]).unwrap();
        exact.step(&[q], &[dq], &[ddq]).unwrap();
        worst = worst.max(p.residual());
        assert!(p.residual() < 1e-6, "residual {}", p.residual());
        assert_close(
            "tau_c",
            p.tau_c()[0],
            exact.tau_c()[0],
            1e-5 * exact.tau_c()[0].abs().max(1.0),
        );
    }
    // Over-constrained, not closed to rounding: the residual says so.
    assert!(worst > 1e-11, "worst residual {worst}");
}

/// A stream's prediction of the next sample (to third order, from the last ones) changes how
/// many Newton iterations a sample takes, never where it ends: along streams whose steps
/// vary in size, reverse, jump, or come with velocities that do not match them, every sample
/// equals the same sample solved cold, by continuation from the reference.
#[test]
fn a_stream_ends_where_a_cold_solve_does() {
    for file in [
        "four_bar.urdf",
        "urdfplus/parallel_chain_depth10_loop_size5.urdf",
    ] {
        let mut stream = pipeline(file, &[]);
        let mut cold = pipeline(file, &[]);
        let qa0: Vec<f64> = (stream.model().actuated().iter())
            .map(|&i| stream.reference_q()[i - 1])
            .collect();
        let na = qa0.len();
        let mut rng = Rng::new(7);
        let (mut t, mut iterations) = (0.0, 0);
        for k in 0..400 {
            // Mostly 1 ms steps, some shorter or longer, some back in time, some at nearly
            // the same time again (an integrator's stages), a few jumps.
            let dt = match rng.below(10) {
                0 => 3e-4,
                1 => 3e-3,
                2 => -1e-3,
                3 => 1e-9,
                4 if k % 50 == 0 => 0.2,
                _ => 1e-3,
            };
            t += dt;
            let w = |j: usize| 1.0 + (j % 7) as f64;
            let qa: Vec<f64> = (0..na).map(|j| qa0[j] + 0.1 * (w(j) * t).sin()).collect();
            // Velocities as given, zero, or ten times too large.
            let gain = match rng.below(8) {
                0 => 0.0,
                1 => 10.0,
                _ => 1.0,
            };
            let qd: Vec<f64> = (0..na)
                .map(|j| gain * 0.1 * w(j) * (w(j) * t).cos())
                .collect();
            let qdd: Vec<f64> = (0..na)
                .map(|j| -0.1 * w(j) * w(j) * (w(j) * t).sin())
                .collect();
            stream.step(&qa, &qd, &qdd).unwrap();
            iterations += stream.iterations();
            cold.restart();
            cold.step(&qa, &qd, &qdd).unwrap();
            for (i, (a, b)) in stream.q().iter().zip(cold.q()).enumerate() {
                assert!(
                    (a - b).abs() < 1e-11,
                    "{file}, sample {k}: q[{i}] {a} vs {b}"
                );
            }
            for (i, (a, b)) in stream.tau_c().iter().zip(cold.tau_c()).enumerate() {
                assert!(
                    (a - b).abs() < 1e-10 * b.abs().max(1.0),
                    "{file}, sample {k}: tau_c[{i}] {a} vs {b}"
                );
            }
        }
        // The streams' predictions do their part: about one iteration a sample or fewer.
        assert!(
            iterations < 2 * 400,
            "{file}: {iterations} Newton iterations"
        );
    }
}
