//! Load time of a robot: the URDF read (parsed, checked and its values read), the model built,
//! the loops closed and checked, the pipeline set up with every link mass as a sensitivity
//! parameter (the node's default). Median of repeated loads, by stage; and the first sample
//! after the load (at the reference configuration, at rest), which is not part of the load
//! but is where memory the load left untouched is first written.
//! usage: cargo bench --bench load [-- SIZES] (default: 250 500 1000 2000 4000)
//! Prints the table and writes it, with the date, the machine and the command, to
//! docs/speed/load.md.
//! Robots: the bundled five-link robot, four-bar and palletizer, and generated trees of each
//! size (a serial chain, a binary tree).

use std::hint::black_box;
use std::time::{Duration, Instant};

use loopdyn::model::{Description, Model, ParamId};
use loopdyn::pipeline::Pipeline;

const LINK: &str = r#"<inertial><origin xyz="0.05 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn joint(name: &str, parent: &str, child: &str, xyz: &str, axis: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"#
    )
}

/// A chain of `n` revolute joints; `parent(i)` names link i's parent (0 = base).
fn tree(name: &str, n: usize, parent: impl Fn(usize) -> usize) -> String {
    let mut s = format!(r#"<robot name="{name}"><link name="l0"/>"#);
    for i in 1..=n {
        s += &format!(r#"<link name="l{i}">{LINK}</link>"#);
        let axis = if i % 2 == 1 { "0 0 1" } else { "0 1 0" };
        s += &joint(
            &format!("j{i}"),
            &format!("l{}", parent(i)),
            &format!("l{i}"),
            "0.1 0 0",
            axis,
        );
    }
    s + "</robot>"
}

/// Median (of `runs`) time of each stage, and of the first sample.
fn time(text: &str, runs: usize) -> [Duration; 4] {
    let mut t = vec![[Duration::ZERO; 4]; runs];
    for r in t.iter_mut() {
        let s = Instant::now();
        let d = Description::from_str(text, "bench.urdf").unwrap();
        r[0] = s.elapsed();
        let s = Instant::now();
        let m = Model::new(&d).unwrap();
        r[1] = s.elapsed();
        let s = Instant::now();
        let mut p = Pipeline::new(m, &ParamId::masses(&d)).unwrap();
        r[2] = s.elapsed();
        let qa: Vec<f64> = p
            .model()
            .actuated()
            .iter()
            .map(|&j| p.reference_q()[j - 1])
            .collect();
        let rest = vec![0.0; qa.len()];
        let s = Instant::now();
        p.step(&qa, &rest, &rest).unwrap();
        r[3] = s.elapsed();
        black_box(p);
    }
    std::array::from_fn(|k| {
        let mut v: Vec<Duration> = t.iter().map(|r| r[k]).collect();
        v.sort();
        v[v.len() / 2]
    })
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![250, 500, 1000, 2000, 4000]
    } else {
        sizes
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let mut robots: Vec<(String, String)> = ["five_link", "four_bar", "palletizer"]
        .iter()
        .map(|r| {
            let text = std::fs::read_to_string(format!("{root}/urdf/{r}.urdf")).unwrap();
            (r.to_string(), text)
        })
        .collect();
    for &n in &sizes {
        robots.push((format!("chain {n}"), tree("chain", n, |i| i - 1)));
        robots.push((format!("binary tree {n}"), tree("tree", n, |i| i / 2)));
    }
    println!(
        "{:<24} {:>10} {:>10} {:>11} {:>10} {:>14}",
        "robot", "read ms", "model ms", "pipeline ms", "total ms", "1st sample ms"
    );
    let mut rows = Vec::new();
    for (name, text) in &robots {
        let runs = if text.len() > 1_000_000 { 3 } else { 9 };
        let t = time(text, runs);
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let (read, model, pipeline, first) = (ms(t[0]), ms(t[1]), ms(t[2]), ms(t[3]));
        let total = read + model + pipeline;
        println!(
            "{name:<24} {read:>10.3} {model:>10.3} {pipeline:>11.3} {total:>10.3} {first:>14.3}"
        );
        rows.push(format!(
            "| {name} | {read:.3} | {model:.3} | {pipeline:.3} | {total:.3} | {first:.3} |"
        ));
    }
    let sh = |cmd: &str| {
        std::process::Command::new("sh")
            .args(["-c", cmd])
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default()
    };
    let page = format!(
        "# Load time\n\nWritten by `cargo bench --bench load`; do not edit by hand.\n\n\
         - date: {}\n- machine: {}, {} cores, Linux {}\n- command: `cargo bench --bench load -- {}`\n\
         - method: each robot loaded 9 times (3 above 1 MB), median per stage: the read \
         (the XML parsed once, checked with lines, its values read into urdf-rs's types), the \
         model (FATHER array, roles, numbers), the pipeline (loops closed and checked at the \
         reference, η set up for every link mass, the node's default). The last column, not \
         part of the load, is the first sample after it (at the reference configuration, at \
         rest): the first to write W and η, which the load leaves to the kernel to zero.\n\n\
         | robot | read ms | model ms | pipeline ms | total ms | first sample ms |\n|---|---:|---:|---:|---:|---:|\n{}\n",
        sh("date -u '+%Y-%m-%d %H:%M UTC'"),
        sh("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'"),
        sh("nproc"),
        sh("uname -r"),
        sizes
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(" "),
        rows.join("\n")
    );
    let out = format!("{root}/docs/speed/load.md");
    std::fs::write(&out, page).unwrap_or_else(|e| panic!("{out}: {e}"));
}
