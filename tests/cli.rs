//! The `loopdyn` command line, end to end.

mod common;

use common::paper::*;
use std::f64::consts::PI;
use std::process::Command;

fn cli(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "loopdyn {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn inspect_gives_table_1() {
    let out = cli(&[
        "inspect",
        "--json",
        common::urdf("five_link.urdf").to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["father"], serde_json::json!([-1, 0, 1, 2, 1, 4]));
    assert_eq!(
        v["actuated"],
        serde_json::json!(["joint1", "joint2", "joint4"])
    );
    assert_eq!(v["passive"], serde_json::json!(["joint3", "joint5"]));
    assert_eq!(
        v["numbered_links"],
        serde_json::json!(["base_link", "link1", "link2", "link3", "link4", "link5"])
    );
    let params: Vec<&str> = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(
        &params[..5],
        &[
            "link1/mass",
            "link2/mass",
            "link3/mass",
            "link4/mass",
            "link5/mass"
        ]
    );
    assert!(params.contains(&"link3/iyz") && params.contains(&"joint5/origin_yaw"));
    let text = cli(&["inspect", common::urdf("five_link.urdf").to_str().unwrap()]);
    assert!(text.contains("FATHER    -1   0   1   2   1   4"), "{text}");
}

#[test]
fn solve_trajectory_17_from_csv() {
    // Eq. 17 (q1 = t, q2 = π/2 + 2t, q4 = t), with the passive joints given too (eq. 8) and
    // columns in a shuffled order.
    let mut csv = String::from(
        "ddq:joint4,t,q:joint2,q:joint1,q:joint4,dq:joint1,dq:joint2,dq:joint4,ddq:joint1,ddq:joint2,q:joint3,q:joint5\n",
    );
    let ts: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
    for &t in &ts {
        let s = eq8([t, PI / 2.0 + 2.0 * t, t], [1.0, 2.0, 1.0], [0.0; 3]);
        csv += &format!(
            "0,{t},{},{},{},1,2,1,0,0,{},{}\n",
            s.q[2], s.q[1], s.q[4], s.q[3], s.q[5]
        );
    }
    let path = std::env::temp_dir().join(format!("loopdyn-traj17-{}.csv", std::process::id()));
    std::fs::write(&path, csv).unwrap();
    let out = cli(&[
        "solve",
        common::urdf("five_link.urdf").to_str().unwrap(),
        "--states",
        path.to_str().unwrap(),
        "--params",
        "link2/mass,link3/mass",
    ]);
    let mut lines = out.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("no column {n} in {header:?}"))
    };
    for name in [
        "tau:joint1",
        "tau:joint2",
        "tau:joint4",
        "tree_tau:joint3",
        "q:joint3",
        "dq:joint5",
        "eta:link2/mass:joint4",
        "eta:link3/mass:joint1",
        "passive_deviation",
    ] {
        col(name);
    }
    assert_eq!(header.iter().filter(|h| h.starts_with("tau:")).count(), 3);
    for (line, &t) in lines.zip(&ts) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let s = eq8([t, PI / 2.0 + 2.0 * t, t], [1.0, 2.0, 1.0], [0.0; 3]);
        let fold = (PI / 2.0 + t).sin().abs();
        let tol = 1e-10 * (0.1 / fold).powi(3).max(1.0);
        assert_close(&format!("t = {t}"), v[col("t")], t, 0.0);
        assert_close(
            &format!("t = {t}: tau4c"),
            v[col("tau:joint4")],
            t4(&s.q, &s.dq, &s.ddq, &M, &L),
            tol * 10.0,
        );
        assert_close(
            "eta m2 on tau4",
            v[col("eta:link2/mass:joint4")],
            0.0,
            1e-12,
        );
        let d_m3 = t4(&s.q, &s.dq, &s.ddq, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], &L);
        assert_close(
            "eta m3 on tau4",
            v[col("eta:link3/mass:joint4")],
            d_m3,
            tol * 10.0,
        );
        assert_close("passive deviation", v[col("passive_deviation")], 0.0, 1e-9);
        // τ2c = τ2 − τ3 + τ5 of the tree (eq. 9).
        let tree = |j: &str| v[col(&format!("tree_tau:{j}"))];
        assert_close(
            "eq. 9",
            v[col("tau:joint2")],
            tree("joint2") - tree("joint3") + tree("joint5"),
            1e-9,
        );
    }
    let _ = std::fs::remove_file(path);
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    common::assert_close(
        what,
        got,
        want,
        tol.max(1e-15 * want.abs()) * want.abs().max(1.0),
    );
}

#[test]
fn gravity_option_reaches_the_dynamics() {
    let path = std::env::temp_dir().join(format!("loopdyn-g-{}.csv", std::process::id()));
    std::fs::write(
        &path,
        "t,q:joint1,q:joint2,dq:joint1,dq:joint2,ddq:joint1,ddq:joint2\n0,0.7,-0.4,0,0,0,0\n",
    )
    .unwrap();
    let out = cli(&[
        "solve",
        common::urdf("two_link.urdf").to_str().unwrap(),
        "--states",
        path.to_str().unwrap(),
        "--gravity",
        "0,0,-1.62",
    ]);
    let v: Vec<f64> = out
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    // Static eq. 3 under lunar gravity: τ1 = g (a1 (m1 + m2) sin q1 + a2 m2 sin(q1 + q2)).
    let want = 1.62 * (1.0 * 3.5 * 0.7f64.sin() + 0.8 * 1.5 * 0.3f64.sin());
    common::assert_close("tau1", v[1], want, 1e-12);
    let _ = std::fs::remove_file(path);
}
