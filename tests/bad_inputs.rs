//! Bad input gets a clear error — what, where, why — and never a panic.

mod common;

use common::Scratch;
use loopdyn::model::{Description, Model, ParamId};
use loopdyn::{Pipeline, SetupError};
use std::process::Command;

fn five_link() -> String {
    std::fs::read_to_string(common::urdf("five_link.urdf")).unwrap()
}

/// Loads `text` and returns the error message (the test fails if it loads).
fn model_error(text: &str) -> String {
    let checked = Description::from_str(text, "bad.urdf")
        .and_then(|d| Model::new(&d))
        .map_err(SetupError::from)
        .and_then(|m| Pipeline::new(m, &[]));
    match checked {
        Ok(_) => panic!("loaded, but should have been rejected"),
        Err(e) => e.to_string(),
    }
}

fn expect(text: &str, parts: &[&str]) {
    let msg = model_error(text);
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
    }
    assert!(
        msg.starts_with("bad.urdf"),
        "message {msg:?} does not name the file"
    );
}

const MINI: &str = r#"<robot name="r">
  <link name="a"/>
  <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
</robot>"#;

#[test]
fn the_minimal_robot_loads() {
    Model::new(&Description::from_str(MINI, "mini.urdf").unwrap()).unwrap();
}

#[test]
fn malformed_xml() {
    expect(
        "<robot name=\"r\">\n  <link name=\"a\">\n</robot>",
        &["bad.urdf:3", "malformed XML"],
    );
}

#[test]
fn root_element_is_not_robot() {
    expect(
        "<model name=\"r\"/>",
        &[
            "root element is <model>",
            "not a robot description loopdyn reads",
        ],
    );
    expect(
        "<sdf version=\"1.9\"><model name=\"r\"/></sdf>",
        &["bad.urdf:1", "the model floats"],
    );
    expect("<mujoco model=\"r\"/>", &["bad.urdf:1", "has no bodies"]);
}

/// An MJCF robot: a crank on a hinge, `body` inserted in its body, `extra` after the world.
fn mjcf(body: &str, extra: &str) -> String {
    format!(
        r#"<mujoco model="m">
  <worldbody>
    <body name="crank">
      <joint name="j1" axis="0 1 0"/>
      <geom type="sphere" size="0.1" pos="0.5 0 0"/>
      {body}
    </body>
  </worldbody>
  {extra}
</mujoco>"#
    )
}

#[test]
fn mjcf_mistakes_name_the_line_and_the_element() {
    Model::new(&Description::from_str(&mjcf("", ""), "m.xml").unwrap()).unwrap();
    let cases: [(&str, &str, &[&str]); 16] = [
        (
            "<freejoint/>",
            "",
            &["bad.urdf:6", "free joint", "floating base"],
        ),
        (
            "<joint name=\"b\" type=\"ball\"/>",
            "",
            &[":6", "ball joint", "<equality><connect>"],
        ),
        (
            "<joint name=\"s\" stiffness=\"3\"/>",
            "",
            &[":6", "joint 's'", "springs"],
        ),
        (
            "<joint name=\"r\" ref=\"10\"/>",
            "",
            &[":6", "joint 'r'", "ref"],
        ),
        (
            "<joint name=\"z\" axis=\"0 0 0\"/>",
            "",
            &[":6", "zero axis"],
        ),
        (
            "<geom type=\"mesh\" mesh=\"m\"/>",
            "",
            &[":6", "mesh geom", "<inertial>"],
        ),
        (
            "<inertial pos=\"0 0 0\" mass=\"-1\" diaginertia=\"1 1 1\"/>",
            "",
            &[":3", "body 'crank'", "negative mass"],
        ),
        (
            "<body name=\"crank\"/>",
            "",
            &[":6", "body 'crank' is defined twice"],
        ),
        (
            "<composite type=\"rope\"/>",
            "",
            &[":6", "<composite> is not read"],
        ),
        ("", "<include file=\"x.xml\"/>", &[":9", "<include>"]),
        (
            "",
            "<equality><connect body1=\"crank\" body2=\"nope\" anchor=\"0 0 0\"/></equality><actuator><motor joint=\"j1\"/></actuator>",
            &[":9", "body2", "'nope' is not a body"],
        ),
        (
            "<body name=\"b\"><joint name=\"j2\"/><geom size=\"0.1\"/></body>",
            "<equality><joint joint1=\"j2\" joint2=\"j1\" polycoef=\"0 1 0.5 0 0\"/></equality>",
            &[":9", "order above 1"],
        ),
        (
            "",
            "<equality><tendon tendon1=\"t\"/></equality>",
            &[":9", "<tendon> equality", "connect, weld and joint"],
        ),
        (
            "",
            "<actuator><motor name=\"m\" tendon=\"t\"/></actuator>",
            &[":9", "actuator 'm' drives a tendon"],
        ),
        (
            "<body name=\"b\"><joint name=\"j2\"/><geom size=\"0.1\"/></body>",
            "<equality><connect body1=\"b\" anchor=\"1 0 0\"/></equality>",
            &[":1", "no <actuator>"],
        ),
        (
            "",
            "<compiler angle=\"grad\"/>",
            &[":9", "<compiler angle=\"grad\">", "degree or radian"],
        ),
    ];
    for (body, extra, parts) in cases {
        expect(&mjcf(body, extra), parts);
    }
}

#[test]
fn inertial_without_inertia() {
    let t = MINI.replace(
        r#"<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
        "",
    );
    expect(&t, &["bad.urdf:3", "link 'b'", "has no <inertia>"]);
}

#[test]
fn inertial_without_mass() {
    let t = MINI.replace(r#"<mass value="1"/>"#, "");
    expect(&t, &["link 'b'", "no <mass>"]);
}

#[test]
fn negative_mass() {
    expect(
        &MINI.replace(r#"<mass value="1"/>"#, r#"<mass value="-2"/>"#),
        &["link 'b'", "negative mass"],
    );
}

#[test]
fn impossible_inertia() {
    let t = MINI.replace(r#"ixx="1" ixy="0""#, r#"ixx="1" ixy="3""#);
    expect(&t, &["not positive semi-definite"]);
}

/// Principal moments no rigid body has (1 + 1 < 5), but a positive-definite inertia: the
/// dynamics are defined, so the robot loads as given, with a warning naming the link and line.
#[test]
fn a_link_breaking_the_triangle_inequality_loads_with_a_warning() {
    let t = MINI.replace(
        r#"ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1""#,
        r#"ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="5""#,
    );
    let d = Description::from_str(&t, "odd.urdf").unwrap();
    let w: Vec<String> = d.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(w.len(), 1, "{w:?}");
    for part in ["odd.urdf:3", "link 'b'", "triangle inequality"] {
        assert!(w[0].contains(part), "warning {w:?} lacks {part:?}");
    }
    // Used as written: the joint's torque is izz·q̈ about z (no gravity along the axis).
    let mut p = Pipeline::new(Model::new(&d).unwrap(), &[]).unwrap();
    p.step(&[0.3], &[0.0], &[2.0]).unwrap();
    assert!((p.tau_c()[0] - 10.0).abs() < 1e-12, "{:?}", p.tau_c());
    assert!(
        Description::from_str(MINI, "mini.urdf")
            .unwrap()
            .warnings()
            .is_empty()
    );
}

#[test]
fn two_parents() {
    let t = MINI.replace("</robot>", r#"<link name="c"/><joint name="k" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#);
    expect(
        &t,
        &[
            "link 'b' has two parents",
            "'j'",
            "'k'",
            "<loop:loop_joint>",
        ],
    );
}

#[test]
fn a_cycle() {
    let t = MINI.replace(
        "</robot>",
        r#"<joint name="k" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    expect(&t, &["cycle"]);
}

#[test]
fn a_cycle_beside_the_tree() {
    let t = MINI.replace(
        "</robot>",
        r#"<link name="c"/><link name="d"/>
  <joint name="k" type="fixed"><parent link="c"/><child link="d"/></joint>
  <joint name="l" type="fixed"><parent link="d"/><child link="c"/></joint></robot>"#,
    );
    expect(&t, &["bad.urdf:7", "links c, d form a cycle", "root 'a'"]);
}

#[test]
fn two_roots() {
    let t = MINI.replace("</robot>", r#"<link name="c"/></robot>"#);
    expect(&t, &["2 root links", "a", "c"]);
}

#[test]
fn joint_to_a_missing_link() {
    expect(
        &MINI.replace(r#"<child link="b"/>"#, r#"<child link="nope"/>"#),
        &[
            "bad.urdf:4",
            "joint 'j'",
            "child link 'nope'",
            "not defined",
        ],
    );
}

#[test]
fn floating_joint() {
    expect(
        &MINI.replace(r#"type="revolute""#, r#"type="floating""#),
        &["joint 'j'", "Floating"],
    );
}

#[test]
fn zero_axis() {
    expect(
        &MINI.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#),
        &["joint 'j'", "zero or invalid axis"],
    );
}

#[test]
fn duplicate_joint() {
    let t = MINI.replace("</robot>", r#"<link name="c"/><joint name="j" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#);
    expect(&t, &["joint 'j' is defined twice"]);
}

#[test]
fn bad_loop_type() {
    expect(
        &five_link().replace(
            r#"name="cut35" type="revolute""#,
            r#"name="cut35" type="hinge""#,
        ),
        &["loop joint 'cut35'", "type 'hinge'"],
    );
}

#[test]
fn loop_to_an_unknown_link() {
    expect(
        &five_link().replace(r#"<loop:child link="link5""#, r#"<loop:child link="link9""#),
        &["loop joint 'cut35'", "'link9' is not a link"],
    );
}

#[test]
fn unknown_actuated_joint() {
    expect(
        &five_link().replace(
            r#"joints="joint1 joint2 joint4""#,
            r#"joints="joint1 joint2 joint7""#,
        ),
        &["actuated joint 'joint7' is not a joint"],
    );
}

#[test]
fn loop_without_actuated_set() {
    expect(
        &five_link().replace(r#"<loop:actuated joints="joint1 joint2 joint4"/>"#, ""),
        &["needs <loop:actuated"],
    );
}

#[test]
fn actuated_set_that_the_loop_constrains() {
    // Four actuated joints on a one-degree-of-freedom-less mechanism: joint 5 cannot follow.
    expect(
        &five_link().replace(
            r#"joints="joint1 joint2 joint4""#,
            r#"joints="joint1 joint2 joint4 joint5""#,
        ),
        &["constrain the actuated joints"],
    );
}

#[test]
fn passive_joint_without_loop() {
    let t = std::fs::read_to_string(common::urdf("five_link_explicit.urdf")).unwrap();
    let t = t.replace(
        r#"<loop:coupling joint="joint5" offset="0">"#,
        r#"<loop:coupling joint="joint9" offset="0">"#,
    );
    expect(&t, &["coupled joint 'joint9' is not a joint"]);
    let t = std::fs::read_to_string(common::urdf("five_link_explicit.urdf")).unwrap();
    let start = t.find(r#"<loop:coupling joint="joint5""#).unwrap();
    let end = start + t[start..].find("</loop:coupling>").unwrap() + "</loop:coupling>".len();
    let t = format!("{}{}", &t[..start], &t[end..]);
    expect(&t, &["joint5", "neither actuated nor coupled"]);
}

#[test]
fn coupling_cycle() {
    let t = std::fs::read_to_string(common::urdf("five_link_explicit.urdf")).unwrap();
    let t = t
        .replace(
            r#"<loop:term joint="joint2" coefficient="1"/>"#,
            r#"<loop:term joint="joint3" coefficient="1"/>"#,
        )
        .replace(
            r#"<loop:term joint="joint2" coefficient="-1"/>"#,
            r#"<loop:term joint="joint5" coefficient="-1"/>"#,
        );
    expect(&t, &["explicit relations form a cycle", "joint3", "joint5"]);
}

#[test]
fn loop_that_cannot_close() {
    // Link 5's frame 0.5 m off: the tips can never meet (l2 + l3 = 2 < distance needed is fine,
    // but out of the arm's plane no planar joint can reach).
    expect(
        &five_link().replace(
            r#"<loop:child link="link5" xyz="1 0 0""#,
            r#"<loop:child link="link5" xyz="1 0.5 0""#,
        ),
        &["do not close", "cut35"],
    );
}

#[test]
fn unknown_annotation_element() {
    expect(
        &five_link()
            .replace("<loop:reference>", "<loop:refrence>")
            .replace("</loop:reference>", "</loop:refrence>"),
        &["unknown annotation element <loop:refrence>"],
    );
}

#[test]
fn parameter_names() {
    let d = Description::from_file(&common::urdf("five_link.urdf")).unwrap();
    assert!(
        ParamId::parse(&d, "link9/mass")
            .unwrap_err()
            .to_string()
            .contains("no link named 'link9'")
    );
    assert!(
        ParamId::parse(&d, "link2/weight")
            .unwrap_err()
            .to_string()
            .contains("unknown kind 'weight'")
    );
    assert!(
        ParamId::parse(&d, "joint2/origin_q")
            .unwrap_err()
            .to_string()
            .contains("unknown kind")
    );
    assert!(
        ParamId::parse(&d, "mass")
            .unwrap_err()
            .to_string()
            .contains("not of the form")
    );
    assert!(
        ParamId::parse(&d, "base_link/mass")
            .unwrap_err()
            .to_string()
            .contains("has no <inertial>")
    );
    assert_eq!(
        ParamId::parse(&d, "joint3/origin_x").unwrap().name(&d),
        "joint3/origin_x"
    );
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn csv_error(csv: &str, parts: &[&str]) {
    let path = Scratch::file(&format!(
        "bad-{:x}.csv",
        csv.len() * 31 + csv.bytes().map(|b| b as usize).sum::<usize>()
    ));
    std::fs::write(&path, csv).unwrap();
    let urdf = common::urdf("five_link.urdf");
    let (ok, _, err) = cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        path.to_str().unwrap(),
    ]);
    assert!(!ok, "accepted {csv:?}");
    assert!(!err.contains("panicked"), "{err}");
    for p in parts {
        assert!(err.contains(p), "stderr {err:?} lacks {p:?}");
    }
}

const HEAD: &str =
    "t,q:joint1,q:joint2,q:joint4,dq:joint1,dq:joint2,dq:joint4,ddq:joint1,ddq:joint2,ddq:joint4";

#[test]
fn csv_unknown_joint_column() {
    csv_error(
        &format!("{HEAD},q:joint9\n0,0,1.5,0,1,2,1,0,0,0,0\n"),
        &[":1:", "column 'q:joint9'", "not a joint"],
    );
}

#[test]
fn csv_nan() {
    csv_error(
        &format!("{HEAD}\n0,0,1.5,0,1,2,1,0,0,0\n0.001,NaN,1.5,0,1,2,1,0,0,0\n"),
        &[":3:", "column 'q:joint1'", "not finite"],
    );
}

#[test]
fn csv_missing_actuated_column() {
    let head = HEAD.replace(",ddq:joint4", "");
    csv_error(
        &format!("{head}\n0,0,1.5,0,1,2,1,0,0\n"),
        &["missing column 'ddq:joint4'"],
    );
}

#[test]
fn csv_ragged_row() {
    csv_error(
        &format!("{HEAD}\n0,0,1.5,0,1,2,1,0,0\n"),
        &[":2:", "9 values", "10 columns"],
    );
}

#[test]
fn csv_bad_quantity_and_duplicate() {
    csv_error(
        &format!("{HEAD},torque:joint1\n"),
        &["column 'torque:joint1'", "unknown quantity"],
    );
    csv_error(
        &format!("{HEAD},q:joint1\n"),
        &["column 'q:joint1'", "appears twice"],
    );
    csv_error("", &["empty"]);
}

#[test]
fn cli_unknown_parameter_and_missing_file() {
    let urdf = common::urdf("five_link.urdf");
    let (ok, _, err) = cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        "/nonexistent.csv",
        "--params",
        "link2/weight",
    ]);
    assert!(!ok && err.contains("unknown kind 'weight'"), "{err}");
    let (ok, _, err) = cli(&["inspect", "/nonexistent.urdf"]);
    assert!(
        !ok && err.contains("/nonexistent.urdf") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn urdf_rs_failures_name_their_line_and_element() {
    expect(
        &MINI.replace(
            r#"<axis xyz="0 0 1"/>"#,
            r#"<origin xyz="1 2"/><axis xyz="0 0 1"/>"#,
        ),
        &[
            "bad.urdf:4",
            "joint 'j'",
            "<origin xyz=\"1 2\">",
            "3 numbers",
        ],
    );
    expect(
        &MINI.replace(r#"<mass value="1"/>"#, r#"<mass value="abc"/>"#),
        &["bad.urdf:3", "link 'b'", "<mass value=\"abc\">", "a number"],
    );
    expect(
        &MINI.replace(
            r#"<axis xyz="0 0 1"/>"#,
            "<origin xyz=\"0 0 1\"/>\n<origin xyz=\"0 0 2\"/><axis xyz=\"0 0 1\"/>",
        ),
        &["bad.urdf:5", "joint 'j'", "second <origin>"],
    );
    expect(
        &MINI.replace(r#"<parent link="a"/>"#, "<parent/>"),
        &["bad.urdf:4", "<parent> has no 'link'"],
    );
}

/// Nesting that would overflow a recursive parser's stack is refused before one sees it, by
/// the library and by the command line (no abort).
#[test]
fn deeply_nested_xml_is_refused() {
    let deep = format!(
        "<robot name=\"r\">\n<link name=\"a\">{}{}</link></robot>",
        "<x>".repeat(14_000),
        "</x>".repeat(14_000)
    );
    expect(&deep, &["bad.urdf:2", "nested deeper than"]);
    let path = Scratch::with("deep.urdf", &deep);
    let (ok, _, err) = cli(&["inspect", path.to_str().unwrap()]);
    assert!(!ok && err.contains("nested deeper than"), "{err}");
}

/// MJCF bodies nest: a 5000-link chain is read and modelled in a thread with a 256 KiB stack
/// (nothing recurses per link), and nesting deeper than any robot is refused.
#[test]
fn deep_mjcf_chains_read_and_deeper_ones_are_refused() {
    let chain = |n: usize| {
        let body = "<body pos=\"0.1 0 0\"><joint axis=\"0 1 0\"/><geom size=\"0.01\"/>";
        format!(
            "<mujoco>\n<worldbody>{}{}</worldbody></mujoco>",
            body.repeat(n),
            "</body>".repeat(n)
        )
    };
    let text = chain(5000);
    let read = std::thread::Builder::new()
        .stack_size(256 << 10)
        .spawn(move || {
            let d = Description::from_str(&text, "chain.xml").unwrap();
            Model::new(&d).map(|m| m.n())
        })
        .unwrap()
        .join()
        .expect("no stack overflow");
    assert_eq!(read.unwrap(), 5000);
    let deep = chain(200_000);
    let e = Description::from_str(&deep, "deep.xml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("deep.xml:2") && e.contains("nested deeper than"),
        "{e}"
    );
}

#[test]
fn csv_with_a_byte_order_mark_is_read() {
    let csv = Scratch::with(
        "bom.csv",
        &format!("\u{feff}{HEAD}\n0,0,1.5,0,1,2,1,0,0,0\n"),
    );
    let urdf = common::urdf("five_link.urdf");
    let (ok, out, err) = cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.starts_with("t,tau:joint1"), "{out}");
}

/// Finite but huge inputs: an error naming the row and column, never a NaN with exit 0.
#[test]
fn huge_inputs_give_an_error_not_a_nan() {
    let urdf = common::urdf("five_link.urdf");
    let csv = Scratch::with("huge.csv", &format!("{HEAD}\n0,0,1.5,0,1e200,2,1,0,0,0\n"));
    let (ok, out, err) = cli(&[
        "solve",
        urdf.to_str().unwrap(),
        "--states",
        csv.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains(":2:") && err.contains("not finite"),
        "{err}"
    );
    assert!(!out.to_lowercase().contains("nan"), "{out}");
    let (ok, out, err) = cli(&[
        "terms",
        urdf.to_str().unwrap(),
        "--q",
        "0,1.5,0,0,0",
        "--dq",
        "1e200,0,0,0,0",
        "--ddq",
        "0,0,0,0,0",
    ]);
    assert!(!ok && err.contains("not finite"), "{err}");
    assert!(!out.to_lowercase().contains("nan"), "{out}");
}

#[test]
fn simulate_overrides_are_checked_as_the_file_is() {
    let urdf = common::urdf("five_link.urdf");
    let torques = Scratch::with(
        "tau.csv",
        "t,tau:joint1,tau:joint2,tau:joint4\n0,0,0,0\n0.1,0,0,0\n",
    );
    let (ok, _, err) = cli(&[
        "simulate",
        urdf.to_str().unwrap(),
        "--torques",
        torques.to_str().unwrap(),
        "--params-override",
        "link2/mass=-1",
    ]);
    assert!(
        !ok && err.contains("link 'link2'") && err.contains("negative mass"),
        "{err}"
    );
}

#[test]
fn plot_of_values_at_the_ends_of_the_doubles_returns() {
    let csv = Scratch::with("extreme.csv", "t,y\n0,-1e308\n1,1e308\n");
    let out = Scratch::file("extreme.svg");
    let mut child = Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args([
            "plot",
            csv.to_str().unwrap(),
            "--y",
            "y",
            "-o",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("plot did not return within 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(
        !status.success() && err.contains("no axis can be drawn"),
        "{err}"
    );
}

/// A device or a FIFO would be read forever: only a regular file is a robot description.
#[test]
fn only_regular_files_are_read() {
    let e = Description::from_file(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
}

/// `solve --trajectory` on a bad trajectory: the file (and line, for YAML), the message and
/// point, why; exit 1.
#[test]
fn bad_trajectories_are_refused_with_the_reason() {
    let urdf = common::urdf("five_link.urdf");
    let head = "joint_names: [joint1, joint2, joint4]\npoints:\n";
    let p = |q: &str, t: u32| {
        format!("- positions: [{q}]\n  time_from_start: {{sec: {t}, nanosec: 0}}\n")
    };
    for (name, yaml, parts) in [
        (
            "unknown",
            "joint_names: [joint1, joint2, joint4, gripper]\npoints:\n- {positions: [0, 0, 0, 0], time_from_start: {sec: 0, nanosec: 0}}\n".to_string(),
            &["unknown.yaml: trajectory 0: 'gripper' is not a joint of the robot"][..],
        ),
        (
            "missing",
            "joint_names: [joint1, joint2]\npoints:\n- {positions: [0, 0], time_from_start: {sec: 0, nanosec: 0}}\n".into(),
            &["does not name actuated joint 'joint4'"][..],
        ),
        (
            "twice",
            "joint_names: [joint1, joint2, joint4, joint1]\npoints:\n- {positions: [0, 0, 0, 0], time_from_start: {sec: 0, nanosec: 0}}\n".into(),
            &["'joint1' is named twice"][..],
        ),
        (
            "length",
            format!("{head}{}", p("0.1, 0.2", 0)),
            &["point 0: positions has 2 values for 3 joint names"][..],
        ),
        (
            "time",
            format!("{head}{}{}", p("0.1, 1.2, 0.3", 1), p("0.1, 1.2, 0.3", 1)),
            &["point 1: time_from_start does not increase"][..],
        ),
        (
            "nan",
            format!("{head}{}", p("0.1, .nan, 0.3", 0)),
            &["point 0: positions is not finite"][..],
        ),
        (
            "syntax",
            format!(
                "---\n{head}{}---\n{head}- positions: oops\n",
                p("0.1, 1.2, 0.3", 0)
            ),
            &[
                "syntax.yaml:9:14:",
                "message 1: points[0].positions: invalid type",
            ][..],
        ),
        ("empty", "# nothing\n".into(), &["no trajectory"][..]),
    ] {
        let path = Scratch::with(&format!("{name}.yaml"), &yaml);
        let (ok, _, err) = cli(&[
            "solve",
            urdf.to_str().unwrap(),
            "--trajectory",
            path.to_str().unwrap(),
        ]);
        assert!(!ok, "{name}: accepted");
        for part in parts {
            assert!(err.contains(part), "{name}: {err:?} lacks {part:?}");
        }
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

/// URDF+ errors name the file, the line and the element.
#[test]
fn urdf_plus_mistakes() {
    let four_bar = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/urdfplus/four_bar.urdf"),
    )
    .unwrap();
    let cases = [
        (
            four_bar.replace(r#"<successor link="link3">"#, r#"<successor link="link9">"#),
            vec!["bad.urdf:86", "loop 'loop1'", "link 'link9', which is not defined"],
        ),
        (
            four_bar.replace(r#"<loop name="loop1" type="revolute">"#, r#"<loop name="loop1" type="planar">"#),
            vec!["bad.urdf:82", "type 'planar'"],
        ),
        (
            four_bar
                .replace(r#"<predecessor link="link2">"#, r#"<other link="link2">"#)
                .replace("</predecessor>", "</other>"),
            vec!["bad.urdf:82", "loop 'loop1' has no <predecessor>"],
        ),
        (
            four_bar.replace(
                "</robot>",
                r#"<coupling name="loop1"><predecessor link="link1"/><successor link="link3"/></coupling></robot>"#,
            ),
            vec!["coupling 'loop1': a loop or coupling of that name is defined already"],
        ),
        (
            four_bar.replace(
                r#"<robot name="four_bar""#,
                r#"<robot xmlns:loop="https://github.com/loopdyn/urdf-loop" name="four_bar""#,
            )
            .replace("</robot>", r#"<loop:actuated joints="joint1"/></robot>"#),
            vec!["also loopdyn's loop annotation"],
        ),
        (
            four_bar.replace(
                "</robot>",
                r#"<coupling name="c"><predecessor link="link2"/><successor link="link3"/><ratio value="2"/></coupling></robot>"#,
            ),
            vec!["1 couplings (the first 'c') fix 2 joints", "joint2, joint3"],
        ),
    ];
    for (text, parts) in cases {
        expect(&text, &parts);
    }
}
