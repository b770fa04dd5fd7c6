//! The closure on inputs a stream can bring: angles many turns away from the reference (the
//! same configuration as their remainder modulo 2π), and angles no double can resolve.

mod common;

use common::*;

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
