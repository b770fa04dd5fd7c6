//! `model::convert` between the loop-annotated URDF, URDF+ and MJCF: A → B → A gives the same
//! robot (FATHER array, joint roles, τ_c to 1e-12 on the same samples), and what the other
//! format cannot say is an error naming the element.

mod common;

use loopdyn::model::{Description, Format, Model, convert};
use loopdyn::pipeline::Pipeline;

fn robots() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<_> = ["urdf", "tests/urdfplus", "tests/mjcf"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf" || x == "xml"))
        .collect();
    v.sort();
    v
}

/// τ_c along 50 samples about the reference (every actuated joint moving), each sample's in
/// the actuated joints' name order, the motion of each joint chosen by its place in that order.
fn torques(d: &Description) -> Vec<Vec<f64>> {
    let mut p = Pipeline::new(Model::new(d).unwrap(), &[]).unwrap();
    let m = p.model().clone();
    let names = m.actuated_names();
    let mut by_name: Vec<usize> = (0..names.len()).collect();
    by_name.sort_by_key(|&k| &names[k]);
    let rank: Vec<usize> = (0..names.len())
        .map(|k| by_name.iter().position(|&b| b == k).unwrap())
        .collect();
    let qa0: Vec<f64> = m
        .actuated()
        .iter()
        .map(|&i| p.reference_q()[i - 1])
        .collect();
    (0..50)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let q: Vec<f64> = qa0
                .iter()
                .enumerate()
                .map(|(j, q0)| q0 + 0.1 * ((1.0 + rank[j] as f64) * t).sin())
                .collect();
            let v: Vec<f64> = (0..q.len()).map(|j| 0.3 + 0.1 * rank[j] as f64).collect();
            let a: Vec<f64> = (0..q.len()).map(|j| 1.0 - 0.2 * rank[j] as f64).collect();
            p.step(&q, &v, &a).unwrap();
            by_name.iter().map(|&j| p.tau_c()[j]).collect()
        })
        .collect()
}

fn same_robot(a: &Description, b: &Description, what: &str) {
    let (ma, mb) = (Model::new(a).unwrap(), Model::new(b).unwrap());
    assert_eq!(ma.father(), mb.father(), "{what}: FATHER");
    assert_eq!(ma.joint_names(), mb.joint_names(), "{what}: tree joints");
    // τ_c's order: the file's joints in a URDF, the actuators in an MJCF.
    let sorted = |m: &Model| {
        let mut v = m.actuated_names();
        v.sort();
        v
    };
    assert_eq!(sorted(&ma), sorted(&mb), "{what}: actuated");
    assert_eq!(ma.passive(), mb.passive(), "{what}: passive");
    let (ta, tb) = (torques(a), torques(b));
    let scale = ta.iter().flatten().fold(1.0f64, |s, x| s.max(x.abs()));
    for (x, y) in ta.iter().flatten().zip(tb.iter().flatten()) {
        assert!((x - y).abs() <= 1e-12 * scale, "{what}: τ_c {x} vs {y}");
    }
}

#[test]
fn round_trips_keep_the_robot() {
    let mut converted = 0;
    for path in robots() {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let d = Description::from_str(&text, &name).unwrap();
        let others = match d.format() {
            Format::Urdf => [Format::UrdfPlus, Format::Mjcf],
            Format::UrdfPlus => [Format::Urdf, Format::Mjcf],
            Format::Mjcf | Format::Sdf => [Format::Urdf, Format::UrdfPlus],
        };
        for other in others {
            converted += round_trip(&name, &text, &d, other) as usize;
        }
    }
    assert!(converted >= 24, "{converted}");
}

/// `d` (read from `text`) → `other` → back; false where `other` cannot say the robot.
fn round_trip(name: &str, text: &str, d: &Description, other: Format) -> bool {
    {
        let b = match convert(text, d, other) {
            Ok(b) => b,
            Err(e) => {
                // Beyond URDF+ among these robots: an explicit relation with an offset, a ball
                // cut; beyond MJCF: a relation of more than two joints.
                let beyond: &[(&str, &str)] = match other {
                    Format::UrdfPlus => &[
                        ("five_link_explicit.urdf", "cannot be written in URDF+"),
                        ("slider_crank.xml", "URDF+ has no spherical loop"),
                    ],
                    _ => &[
                        (
                            "five_link_explicit.urdf",
                            "MJCF's <joint> equality relates two joints",
                        ),
                        (
                            "mit_humanoid_leg.urdf",
                            "MJCF's <joint> equality relates two joints",
                        ),
                    ],
                };
                assert!(
                    beyond
                        .iter()
                        .any(|(file, why)| name.ends_with(file) && e.to_string().contains(why)),
                    "{name} → {other}: {e}"
                );
                return false;
            }
        };
        let db = Description::from_str(&b, "converted")
            .unwrap_or_else(|e| panic!("{name} → {other}: {e}\n{b}"));
        let m = Model::new(d).unwrap();
        if m.n_actuated() < m.n() {
            // Loops or couplings: the converted file says them in the other format.
            assert_eq!(db.format(), other, "{name}");
        }
        same_robot(d, &db, &format!("{name} → {other}"));
        let back = convert(&b, &db, d.format()).unwrap();
        let dback = Description::from_str(&back, "back").unwrap();
        same_robot(d, &dback, &format!("{name} → {other} → back"));
        true
    }
}

/// Names that need escaping survive, and a coupling URDF+ cannot say is refused by name.
#[test]
fn escaped_names_and_unsayable_couplings() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("urdf/four_bar.urdf"))
        .unwrap()
        .replace("\"coupler\"", "\"coupler&amp;rod\"");
    let d = Description::from_str(&text, "amp.urdf").unwrap();
    let plus = convert(&text, &d, Format::UrdfPlus).unwrap();
    assert!(
        plus.contains("<predecessor link=\"coupler&amp;rod\">"),
        "{plus}"
    );
    let back = Description::from_str(&plus, "plus").unwrap();
    same_robot(&d, &back, "escaped");
    // joint3 follows the passive joint2: URDF+ fixes a coupling's joint from independent ones.
    let text = std::fs::read_to_string(root.join("urdf/five_link.urdf")).unwrap().replace(
        "<loop:actuated joints=\"joint1 joint2 joint4\"/>",
        "<loop:actuated joints=\"joint2 joint4\"/><loop:coupling joint=\"joint1\"><loop:term joint=\"joint3\" coefficient=\"2\"/></loop:coupling>",
    );
    let d = Description::from_str(&text, "passive_term.urdf").unwrap();
    let e = convert(&text, &d, Format::UrdfPlus)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("its term 'joint3' is not an actuated joint"),
        "{e}"
    );
}

/// Drive terms (`<dynamics>`, `<loop:drive>`) go across both ways: τ_c, which carries them,
/// stays the same.
#[test]
fn drive_terms_survive_the_round_trip() {
    for file in ["five_link.urdf", "palletizer.urdf", "four_bar.urdf"] {
        let text = common::with_drives_text(file);
        let d = Description::from_str(&text, file).unwrap();
        let plus = convert(&text, &d, Format::UrdfPlus).unwrap();
        assert!(
            plus.contains(":drive joint="),
            "{file}: <loop:drive> dropped"
        );
        let dplus = Description::from_str(&plus, "converted").unwrap();
        same_robot(&d, &dplus, &format!("{file} with drives → URDF+"));
        let back = convert(&plus, &dplus, Format::Urdf).unwrap();
        same_robot(
            &d,
            &Description::from_str(&back, "back").unwrap(),
            &format!("{file} with drives → URDF+ → back"),
        );
    }
}
