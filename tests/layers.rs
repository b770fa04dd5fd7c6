//! The layers of `src/` import one way: every `crate::<module>` a file names (outside
//! comments) is of a lower layer than the file's own top-level module. The order is the one
//! the crate documentation states (src/lib.rs); `closure` and `dynamics` share a layer, so
//! neither may name the other.
//! `cargo test --test layers -- --nocapture` prints the module-level edge list.

use std::collections::BTreeSet;
use std::path::Path;

/// Top-level module → layer.
const LAYERS: [(&str, u32); 18] = [
    ("scalar", 0),
    ("ode", 0),
    ("interpolation", 0),
    ("spatial", 1),
    ("linalg", 1),
    ("model", 2),
    ("kinematics", 3),
    ("closure", 4),
    ("dynamics", 4),
    ("closed_chain", 5),
    ("sensitivity", 6),
    ("identification", 6),
    ("pipeline", 7),
    ("simulation", 8),
    ("node", 9),
    ("io", 10),
    ("cli", 11),
    ("lib", 12),
];

fn layer(module: &str) -> u32 {
    LAYERS
        .iter()
        .find(|(m, _)| *m == module)
        .unwrap_or_else(|| panic!("src/{module}: not in the layer list of tests/layers.rs"))
        .1
}

/// Every `crate::<name>` in `text` outside `//` comments.
fn named(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(k) = rest.find("crate::") {
            rest = &rest[k + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn imports_run_down_the_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let mut edges = BTreeSet::new();
    let mut wrong = Vec::new();
    for path in &all {
        let rel = path.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        if first == "bin" {
            continue;
        }
        let module = first.trim_end_matches(".rs").to_string();
        let text = std::fs::read_to_string(path).unwrap();
        for used in named(&text) {
            if used == module {
                continue;
            }
            edges.insert((module.clone(), used.clone()));
            if layer(&used) >= layer(&module) {
                wrong.push(format!("{}: {module} → {used}", rel.display()));
            }
        }
    }
    for (a, b) in &edges {
        println!("{a} → {b}");
    }
    assert!(
        wrong.is_empty(),
        "imports against the layer order: {wrong:#?}"
    );
}

#[test]
fn the_checker_sees_imports() {
    let text =
        "use crate::model::Model;\n// crate::node in a comment\nlet x = crate::closure::solve();";
    let n = named(text);
    assert!(n.contains("model") && n.contains("closure") && !n.contains("node"));
}
