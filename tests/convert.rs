//! `model::convert` between the loop-annotated URDF and URDF+: A → B → A gives the same robot
//! (FATHER array, joint roles, τ_c to 1e-12 on the same samples), and what URDF+ cannot say is
//! an error naming the element.

mod common;

use loopdyn::model::{Description, Format, Model, convert};
use loopdyn::pipeline::Pipeline;

fn robots() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<_> = ["urdf", "tests/urdfplus"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    v.sort();
    v
}

/// τ_c along 50 samples about the reference (every actuated joint moving).
fn torques(d: &Description) -> Vec<Vec<f64>> {
    let mut p = Pipeline::new(Model::new(d).unwrap(), &[]).unwrap();
    let m = p.model().clone();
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
                .map(|(j, q0)| q0 + 0.1 * ((1.0 + j as f64) * t).sin())
                .collect();
            let v: Vec<f64> = (0..q.len()).map(|j| 0.3 + 0.1 * j as f64).collect();
            let a: Vec<f64> = (0..q.len()).map(|j| 1.0 - 0.2 * j as f64).collect();
            p.step(&q, &v, &a).unwrap();
            p.tau_c().to_vec()
        })
        .collect()
}

fn same_robot(a: &Description, b: &Description, what: &str) {
    let (ma, mb) = (Model::new(a).unwrap(), Model::new(b).unwrap());
    assert_eq!(ma.father(), mb.father(), "{what}: FATHER");
    assert_eq!(ma.joint_names(), mb.joint_names(), "{what}: tree joints");
    assert_eq!(ma.actuated_names(), mb.actuated_names(), "{what}: actuated");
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
        let other = match d.format() {
            Format::Urdf => Format::UrdfPlus,
            Format::UrdfPlus => Format::Urdf,
        };
        let b = match convert(&text, &d, other) {
            Ok(b) => b,
            Err(e) => {
                // Only an explicit relation with an offset is beyond URDF+ among these robots.
                assert!(
                    name.ends_with("five_link_explicit.urdf")
                        && e.to_string().contains("cannot be written in URDF+"),
                    "{name}: {e}"
                );
                continue;
            }
        };
        let db = Description::from_str(&b, "converted")
            .unwrap_or_else(|e| panic!("{name} → {other}: {e}\n{b}"));
        let m = Model::new(&d).unwrap();
        if m.n_actuated() < m.n() {
            // Loops or couplings: the converted file says them in the other format.
            assert_eq!(db.format(), other, "{name}");
        }
        same_robot(&d, &db, &format!("{name} → {other}"));
        let back = convert(&b, &db, d.format()).unwrap();
        let dback = Description::from_str(&back, "back").unwrap();
        same_robot(&d, &dback, &format!("{name} → {other} → back"));
        converted += 1;
    }
    assert!(converted >= 10, "{converted}");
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
