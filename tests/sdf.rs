//! SDF read natively: tests/sdf/four_bar.sdf is urdf/four_bar.urdf drawn at that file's
//! reference (poses relative to joints, links and a frame; axes expressed in other frames; a
//! joint the tree meets reversed; a cut chosen in the file). Its τ_c at q equals the URDF's at
//! q + reference, and what an SDF model leaves open or gets wrong is an error naming the line.

mod common;

use loopdyn::Pipeline;
use loopdyn::model::{Description, Model, ReadOptions};

fn pipeline(d: &Description) -> Pipeline {
    Pipeline::new(Model::new(d).unwrap(), &[]).unwrap()
}

#[test]
fn an_sdf_four_bar_is_the_urdf_four_bar() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let urdf = Description::from_file(&root.join("urdf/four_bar.urdf")).unwrap();
    let sdf = Description::from_file(&root.join("tests/sdf/four_bar.sdf")).unwrap();
    assert_eq!(sdf.format(), loopdyn::model::Format::Sdf);
    let (mut a, mut b) = (pipeline(&urdf), pipeline(&sdf));
    let q0 = a.reference_q()[0];
    assert!(
        b.reference_q().iter().all(|q| q.abs() < 1e-9),
        "{:?}",
        b.reference_q()
    );
    let mut worst = 0.0f64;
    for k in 0..200 {
        let t = k as f64 * 1e-2;
        let (q, v, acc) = (
            0.8 * (1.3 * t).sin(),
            1.04 * (1.3 * t).cos(),
            -1.352 * (1.3 * t).sin(),
        );
        a.step(&[q0 + q], &[v], &[acc]).unwrap();
        b.step(&[q], &[v], &[acc]).unwrap();
        worst = worst.max((a.tau_c()[0] - b.tau_c()[0]).abs());
        // The passive joints: the same angles about the reference.
        for i in 1..3 {
            let d = (a.q()[i] - a.reference_q()[i]) - b.q()[i];
            assert!(d.abs() < 1e-9, "joint {i} at t = {t}: {d}");
        }
    }
    assert!(worst < 1e-9, "{worst}");
}

fn sdf_error(text: &str, options: &ReadOptions) -> String {
    match Description::from_str_with(text, "bad.sdf", options).and_then(|d| Model::new(&d)) {
        Ok(_) => panic!("loaded, but should have been refused:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn sdf_mistakes_name_the_line_and_the_element() {
    let four = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/sdf/four_bar.sdf"),
    )
    .unwrap();
    let none = ReadOptions::default();
    let line = |pattern: &str| {
        let at = four.find(pattern).unwrap();
        format!("bad.sdf:{}:", four[..at].matches('\n').count() + 1)
    };
    let (joint, cut, model, pose) = (
        line("<joint name=\"coupler_joint\""),
        line("<joint name=\"coupler_rocker\""),
        line("<model"),
        line("<pose relative_to=\"crank\">"),
    );
    let floating = four.replace(
        "<parent>world</parent>\n      <child>base_link</child>",
        "<parent>base_link</parent>\n      <child>crank</child>",
    );
    let cases: Vec<(String, ReadOptions, Vec<&str>)> = vec![
        ("<sdf version=\"1.9\"/>".into(), none.clone(), vec!["bad.sdf:1", "0 <model> elements"]),
        ("<sdf version=\"1.9\"><world name=\"w\"/></sdf>".into(), none.clone(), vec!["bad.sdf:1", "<world>"]),
        (four.replace("<joint name=\"world_joint\" type=\"fixed\">\n      <parent>world</parent>\n      <child>base_link</child>\n    </joint>", ""), none.clone(), vec!["the model floats", "--fixed-base"]),
        (four.replace("<child>coupler</child>", "<child>nope</child>"), none.clone(), vec![joint.as_str(), "child link 'nope'"]),
        (four.replace("type=\"revolute\"", "type=\"screw\""), none.clone(), vec![cut.as_str(), "type 'screw'"]),
        (four.replace("<loop:actuated joints=\"crank_joint\"/>", ""), none.clone(), vec![model.as_str(), "say which joints are driven"]),
        (four.replace("0.5 0 0 0 0 0", "0.5 0 0 0 0"), none.clone(), vec![pose.as_str(), "<pose> has 5 numbers"]),
        (four.replace("relative_to=\"coupler_tip\"", "relative_to=\"nope\""), none.clone(), vec![cut.as_str(), "frame 'nope'"]),
        (four.replace("<loop:cut joint=\"coupler_rocker\"/>", "<loop:cut joint=\"crank_joint\"/>"), none.clone(), vec!["actuated joint 'crank_joint' is cut"]),
        (four.replace("type=\"revolute\">", "type=\"universal\">"), none.clone(), vec![cut.as_str(), "universal and would be cut"]),
        (four.clone(), ReadOptions { lock: vec!["nope".into()], ..none.clone() }, vec!["joint 'nope' (to cut or lock)"]),
        (floating, none.clone(), vec!["bad.sdf:"]),
        (std::fs::read_to_string(common::urdf("four_bar.urdf")).unwrap(), ReadOptions { fixed_base: true, ..none.clone() }, vec!["this file is not SDF"]),
    ];
    for (text, options, parts) in cases {
        let e = sdf_error(&text, &options);
        for p in parts {
            assert!(e.contains(p), "{e:?} lacks {p:?}");
        }
    }
}

/// A universal or ball joint in the tree is revolute joints through massless links: the same
/// robot as the URDF that says so.
#[test]
fn universal_and_ball_joints_in_the_tree_are_revolute_chains() {
    let inertial = "<inertial><pose>0.1 0 -0.5 0 0 0</pose><mass>2</mass><inertia><ixx>0.1</ixx><ixy>0.01</ixy><ixz>0</ixz><iyy>0.2</iyy><iyz>0</iyz><izz>0.3</izz></inertia></inertial>";
    let urdf_link = r#"<link name="arm"><inertial><origin xyz="0.1 0 -0.5"/><mass value="2"/><inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial></link>"#;
    let sdf = |joint: &str| {
        format!(
            r#"<sdf version="1.9"><model name="m">
  <joint name="fix" type="fixed"><parent>world</parent><child>base</child></joint>
  <link name="base"><pose>0 0 1 0 0 0</pose></link>
  <link name="arm"><pose>0 0 1 0 0 0.3</pose>{inertial}</link>
  {joint}
</model></sdf>"#
        )
    };
    let urdf = |joints: &[(&str, &str, &str, &str)]| {
        let mut s = String::from(
            r#"<robot name="m"><link name="world"/><link name="base"/><joint name="fix" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 1"/></joint>"#,
        );
        s += urdf_link;
        for (name, parent, child, axis) in joints {
            if *child != "arm" {
                s += &format!(r#"<link name="{child}"/>"#);
            }
            let origin = if *parent == "base" {
                r#"<origin rpy="0 0 0.3"/>"#
            } else {
                ""
            };
            s += &format!(
                r#"<joint name="{name}" type="continuous"><parent link="{parent}"/><child link="{child}"/>{origin}<axis xyz="{axis}"/></joint>"#
            );
        }
        s + "</robot>"
    };
    let universal = sdf(
        r#"<joint name="u" type="universal"><parent>base</parent><child>arm</child><axis><xyz>1 0 0</xyz></axis><axis2><xyz>0 1 0</xyz></axis2></joint>"#,
    );
    let ball =
        sdf(r#"<joint name="b" type="ball"><parent>base</parent><child>arm</child></joint>"#);
    let cases = [
        (
            universal,
            urdf(&[
                ("u__1", "base", "u__link1", "1 0 0"),
                ("u__2", "u__link1", "arm", "0 1 0"),
            ]),
        ),
        (
            ball,
            urdf(&[
                ("b__x", "base", "b__link1", "1 0 0"),
                ("b__y", "b__link1", "b__link2", "0 1 0"),
                ("b__z", "b__link2", "arm", "0 0 1"),
            ]),
        ),
    ];
    for (sdf, urdf) in cases {
        let a = Description::from_str(&sdf, "joint.sdf").unwrap();
        let b = Description::from_str(&urdf, "joint.urdf").unwrap();
        let (mut pa, mut pb) = (pipeline(&a), pipeline(&b));
        assert_eq!(pa.model().actuated_names(), pb.model().actuated_names());
        let n = pa.model().n_actuated();
        for k in 0..20 {
            let t = k as f64 * 0.05;
            let q: Vec<f64> = (0..n).map(|j| 0.4 * (t + j as f64).sin()).collect();
            let v: Vec<f64> = (0..n).map(|j| 0.5 * (t - j as f64).cos()).collect();
            let acc: Vec<f64> = (0..n).map(|j| 0.7 - 0.3 * j as f64).collect();
            pa.step(&q, &v, &acc).unwrap();
            pb.step(&q, &v, &acc).unwrap();
            for (x, y) in pa.tau_c().iter().zip(pb.tau_c()) {
                assert!((x - y).abs() < 1e-12 * x.abs().max(1.0), "{x} vs {y}");
            }
        }
    }
}

/// Without `--actuated` or `<loop:actuated>`, the joints a gz-sim controller plugin drives are
/// the actuated ones: the same robot as the annotated file.
#[test]
fn controller_plugins_name_the_actuated_joints() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let four = std::fs::read_to_string(root.join("tests/sdf/four_bar.sdf")).unwrap();
    let annotated = "<loop:actuated joints=\"crank_joint\"/>";
    assert!(four.contains(annotated));
    let plugin = four.replace(
        annotated,
        "<plugin filename=\"gz-sim-joint-position-controller-system\" name=\"gz::sim::systems::JointPositionController\">\n      <joint_name>crank_joint</joint_name>\n    </plugin>\n    <plugin filename=\"gz-sim-joint-state-publisher-system\" name=\"gz::sim::systems::JointStatePublisher\">\n      <joint_name>coupler_joint</joint_name>\n    </plugin>",
    );
    let (a, b) = (
        Description::from_str(&four, "annotated.sdf").unwrap(),
        Description::from_str(&plugin, "plugin.sdf").unwrap(),
    );
    let (mut pa, mut pb) = (pipeline(&a), pipeline(&b));
    assert_eq!(pa.model().actuated_names(), pb.model().actuated_names());
    pa.step(&[0.3], &[0.5], &[-1.0]).unwrap();
    pb.step(&[0.3], &[0.5], &[-1.0]).unwrap();
    assert_eq!(pa.tau_c(), pb.tau_c());
    let empty = plugin.replace(
        "<joint_name>crank_joint</joint_name>",
        "<joint_name> </joint_name>",
    );
    let e = Description::from_str(&empty, "empty.sdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty <joint_name>"), "{e}");
}
