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
