//! The `loopdyn` command line, end to end.

mod common;

use common::Scratch;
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
    let path = Scratch::with("traj17.csv", &csv);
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
    let path = Scratch::with(
        "g.csv",
        "t,q:joint1,q:joint2,dq:joint1,dq:joint2,ddq:joint1,ddq:joint2\n0,0.7,-0.4,0,0,0,0\n",
    );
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
}

/// A states CSV of the five-link robot's actuated joints at `times`, from `traj(t) = (q, q̇, q̈)`.
fn states_csv(
    times: impl Iterator<Item = f64>,
    traj: impl Fn(f64) -> ([f64; 3], [f64; 3], [f64; 3]),
) -> String {
    let mut csv = String::from(
        "t,q:joint1,q:joint2,q:joint4,dq:joint1,dq:joint2,dq:joint4,ddq:joint1,ddq:joint2,ddq:joint4\n",
    );
    for t in times {
        let (q, v, a) = traj(t);
        csv += &format!(
            "{t},{},{},{},{},{},{},{},{},{}\n",
            q[0], q[1], q[2], v[0], v[1], v[2], a[0], a[1], a[2]
        );
    }
    csv
}

/// `simulate`'s input from `solve`'s output: its t and tau columns.
fn torques_csv(header: &[String], rows: &[Vec<f64>]) -> String {
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    let cols = [
        col("t"),
        col("tau:joint1"),
        col("tau:joint2"),
        col("tau:joint4"),
    ];
    let mut csv = String::from("t,tau:joint1,tau:joint2,tau:joint4\n");
    for r in rows {
        csv += &format!(
            "{},{},{},{}\n",
            r[cols[0]], r[cols[1]], r[cols[2]], r[cols[3]]
        );
    }
    csv
}

fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    (
        header,
        lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect(),
    )
}

#[test]
fn trajectory_sensitivity_column_equals_finite_differences_of_simulate() {
    // A smooth trajectory with nonzero accelerations, 0.4 s at 2 kHz.
    let traj = |t: f64| {
        (
            [
                0.3 * t.sin(),
                1.2 + 0.4 * (1.3 * t).sin(),
                0.2 * (0.7 * t).cos(),
            ],
            [
                0.3 * t.cos(),
                0.52 * (1.3 * t).cos(),
                -0.14 * (0.7 * t).sin(),
            ],
            [
                -0.3 * t.sin(),
                -0.676 * (1.3 * t).sin(),
                -0.098 * (0.7 * t).cos(),
            ],
        )
    };
    let states = Scratch::with(
        "states.csv",
        &states_csv((0..=800).map(|k| k as f64 * 0.0005), traj),
    );
    let urdf = common::urdf("five_link.urdf");
    let out = cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        states.to_str().unwrap(),
        "--params",
        "link3/mass",
        "--trajectory-sensitivity",
    ]);
    let (header, rows) = parse_csv(&out);
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    // The torques that drive the nominal motion, as simulate's input.
    let torques = Scratch::with("torques.csv", &torques_csv(&header, &rows));
    let (q0, v0, _) = traj(0.0);
    let initial = format!(
        "q:joint1={},q:joint2={},q:joint4={},dq:joint1={},dq:joint2={},dq:joint4={}",
        q0[0], q0[1], q0[2], v0[0], v0[1], v0[2]
    );
    let sim = |m3: f64| -> Vec<Vec<f64>> {
        let o = cli(&[
            "simulate",
            urdf.to_str().unwrap(),
            "--torques",
            torques.to_str().unwrap(),
            "--initial",
            &initial,
            "--params-override",
            &format!("link3/mass={m3}"),
            "--rtol",
            "1e-12",
            "--atol",
            "1e-13",
        ]);
        parse_csv(&o).1
    };
    let h = 1e-3;
    let (p1, m1, p2, m2) = (
        sim(1.0 + h),
        sim(1.0 - h),
        sim(1.0 + h / 2.0),
        sim(1.0 - h / 2.0),
    );
    let nominal = sim(1.0);
    for k in (0..rows.len()).step_by(100) {
        for (a, j) in ["joint1", "joint2", "joint4"].iter().enumerate() {
            let d1 = (p1[k][1 + a] - m1[k][1 + a]) / (2.0 * h);
            let d2 = (p2[k][1 + a] - m2[k][1 + a]) / h;
            let fd = (4.0 * d2 - d1) / 3.0;
            let sigma = rows[k][col(&format!("sigma:link3/mass:{j}"))];
            common::assert_close(
                &format!("sigma {j} at row {k}"),
                sigma,
                fd,
                1e-6 * fd.abs().max(1e-4),
            );
            // The simulation with the nominal mass retraces the trajectory.
            common::assert_close(
                "round trip",
                nominal[k][1 + a],
                traj(rows[k][col("t")]).0[a],
                1e-7,
            );
        }
    }
}

#[test]
fn plot_writes_png_and_svg_of_the_requested_size() {
    let csv = Scratch::with("plot.csv", "t,a,b\n0,0,1\n0.5,1,0.5\n1,0.5,2\n");
    for (ext, w, h) in [("png", 640u32, 400u32), ("svg", 800, 500)] {
        let out = Scratch::file(&format!("plot.{ext}"));
        cli(&[
            "plot",
            csv.to_str().unwrap(),
            "--x",
            "t",
            "--y",
            "a,b",
            "-o",
            out.to_str().unwrap(),
            "--width",
            &w.to_string(),
            "--height",
            &h.to_string(),
            "--title",
            "test",
        ]);
        let bytes = std::fs::read(&out).unwrap();
        if ext == "png" {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            assert_eq!(&bytes[12..16], b"IHDR");
            let be = |o: usize| u32::from_be_bytes(bytes[o..o + 4].try_into().unwrap());
            assert_eq!((be(16), be(20)), (w, h));
        } else {
            let text = String::from_utf8(bytes).unwrap();
            let doc = roxmltree::Document::parse(&text).unwrap();
            let root = doc.root_element();
            assert_eq!(root.tag_name().name(), "svg");
            assert_eq!(
                (root.attribute("width"), root.attribute("height")),
                (Some(w.to_string().as_str()), Some(h.to_string().as_str()))
            );
            let texts: Vec<&str> = doc
                .descendants()
                .filter(|n| n.has_tag_name("text"))
                .filter_map(|n| n.text())
                .map(str::trim)
                .collect();
            assert!(
                texts.contains(&"a")
                    && texts.contains(&"b")
                    && texts.contains(&"t")
                    && texts.contains(&"test"),
                "legend, axis label and title: {texts:?}"
            );
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args([
            "plot",
            csv.to_str().unwrap(),
            "--y",
            "nope",
            "-o",
            "/tmp/x.png",
        ])
        .output()
        .unwrap();
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("no column 'nope'")
    );
}

/// `loopdyn plot` of `csv`'s columns `ys` to a PNG, decoded.
fn plot_png(csv: &std::path::Path, ys: &str, name: &str) -> resvg::tiny_skia::Pixmap {
    let out = Scratch::file(&format!("{name}.png"));
    cli(&[
        "plot",
        csv.to_str().unwrap(),
        "--y",
        ys,
        "-o",
        out.to_str().unwrap(),
        "--width",
        "640",
        "--height",
        "400",
    ]);
    resvg::tiny_skia::Pixmap::decode_png(&std::fs::read(&out).unwrap()).unwrap()
}

#[test]
fn plot_png_draws_the_tail_of_j() {
    // Three plots that differ only in the second legend entry: 20 j, 20 l, or one x. The first
    // entry, 30 m, sets the legend's width whatever the widths of j and l. The ink an entry adds
    // over the x is then its text's; plotters' bitmap text drew only the j's dots.
    let (m, j, l) = ("m".repeat(30), "j".repeat(20), "l".repeat(20));
    let csv = Scratch::with(
        "plot_j.csv",
        &format!("t,{m},{j},{l},x\n0,0,0,0,0\n1,1,1,1,1\n"),
    );
    let ink = |p: &resvg::tiny_skia::Pixmap| -> f64 {
        p.pixels()
            .iter()
            .map(|c| 765.0 - (c.red() as f64 + c.green() as f64 + c.blue() as f64))
            .sum()
    };
    let base = ink(&plot_png(&csv, &format!("{m},x"), "plot_x"));
    let ink_j = ink(&plot_png(&csv, &format!("{m},{j}"), "plot_j")) - base;
    let ink_l = ink(&plot_png(&csv, &format!("{m},{l}"), "plot_l")) - base;
    assert!(ink_l > 20.0 * 255.0, "{ink_l}");
    assert!(
        ink_j > 0.6 * ink_l,
        "ink of 20 j: {ink_j}, of 20 l: {ink_l}"
    );
}

#[test]
fn plot_labels_the_y_axis_with_the_unit() {
    let csv = Scratch::with(
        "plot_units.csv",
        "t,tau:joint1,tree_tau:joint3,eta:link2/mass:joint1,eta:link2/com_x:joint1,a\n\
         0,0,1,2,3,4\n1,1,2,3,4,5\n",
    );
    let out = Scratch::file("units.svg");
    let texts = |ys: &str| -> Vec<String> {
        cli(&[
            "plot",
            csv.to_str().unwrap(),
            "--y",
            ys,
            "-o",
            out.to_str().unwrap(),
        ]);
        let text = std::fs::read_to_string(&out).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .map(|t| t.trim().to_string())
            .collect()
    };
    for (ys, label) in [
        ("tau:joint1,tree_tau:joint3", "τ (N·m)"),
        ("eta:link2/mass:joint1", "eta:link2/mass:joint1 (N·m/kg)"),
        ("eta:link2/mass:joint1,eta:link2/com_x:joint1", "∂τ/∂p"),
        ("tau:joint1,eta:link2/mass:joint1", "value"),
        ("tau:joint1,a", "value"),
        ("a", "a"),
    ] {
        let t = texts(ys);
        assert!(
            t.iter().any(|t| t == label),
            "--y {ys}: {label} not in {t:?}"
        );
    }
}

#[test]
fn simulate_stops_at_trajectory_17s_singular_instant() {
    // Trajectory 17's torques (from solve), then forward dynamics from its initial state: every
    // mass reaches the joint-1 axis at t = π/2, where D_c is singular.
    let traj17 = |t: f64| ([t, PI / 2.0 + 2.0 * t, t], [1.0, 2.0, 1.0], [0.0; 3]);
    let states = Scratch::with(
        "t17.csv",
        &states_csv((0..=2000).map(|k| k as f64 * 1e-3), traj17),
    );
    let urdf = common::urdf("five_link_explicit.urdf");
    let (header, rows) = parse_csv(&cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        states.to_str().unwrap(),
    ]));
    let torques = Scratch::with("t17_tau.csv", &torques_csv(&header, &rows));
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args([
            "simulate",
            urdf.to_str().unwrap(),
            "--torques",
            torques.to_str().unwrap(),
            "--initial",
            &format!("q:joint2={},dq:joint1=1,dq:joint2=2,dq:joint4=1", PI / 2.0),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("singular"), "{err}");
    let t = common::reported_time(&err);
    assert!((t - PI / 2.0).abs() < 1e-2, "{err}");
    // Until close to there it retraced the trajectory (the drift grows as D_c degenerates).
    let (_, sim) = parse_csv(&String::from_utf8_lossy(&out.stdout));
    assert!(sim.len() > 1500);
    for r in sim.iter().step_by(100).filter(|r| r[0] < 1.4) {
        common::assert_close("q1 = t", r[1], r[0], 1e-6);
    }
}

/// A link whose principal moments no rigid body has loads; the commands say so on stderr and
/// `inspect` lists it in its report.
#[test]
fn inspect_names_a_suspect_link() {
    let dir = Scratch::dir("suspect");
    let urdf = dir.join("odd.urdf");
    let text = std::fs::read_to_string(common::urdf("two_link.urdf")).unwrap();
    let (before, after) = text.split_once("<inertia ").unwrap();
    let (_, rest) = after.split_once("/>").unwrap();
    let odd = format!(
        r#"{before}<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.1"/>{rest}"#
    );
    std::fs::write(&urdf, odd).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args([
            "terms",
            urdf.to_str().unwrap(),
            "--q",
            "0,0",
            "--dq",
            "0,0",
            "--ddq",
            "0,0",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning: ") && stderr.contains("triangle inequality"),
        "{stderr}"
    );
    // inspect puts them in its report (once, not on stderr too).
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args(["inspect", "--json", urdf.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success() && out.stderr.is_empty());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let w = v["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].as_str().unwrap().contains("odd.urdf:"), "{w:?}");
    let text = cli(&["inspect", urdf.to_str().unwrap()]);
    assert!(text.contains("warnings (loaded as given)"), "{text}");
}
