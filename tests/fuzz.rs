//! Mutation fuzzing of every input loopdyn reads: URDFs with their loop annotations, JointState
//! streams into the node's processor, and (through the `loopdyn` binary) states CSVs and MCAP
//! bags. Each case is a deterministic mutation of a valid input (seeded, so a failure names the
//! case that reproduces it). The properties: no panic, no hang, no non-finite number reported as
//! a result, and every error says where (the file). Files in `tests/corpus/` (inputs that once
//! broke loopdyn) run first, every time.
//!
//! Budget: `LOOPDYN_FUZZ_CASES` cases per target (default 300; `tests/run` uses the default). A
//! long run: `LOOPDYN_FUZZ_CASES=20000 cargo test --release --test fuzz -- --nocapture`.

#![cfg(feature = "cli")]

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;

use loopdyn::node::messages::{Header, JointState, Time};
use loopdyn::node::{AccelerationSource, Outcome, Processor};
use loopdyn::{Description, Model, ParamId, Pipeline};

use common::{Rng, Scratch};

fn cases() -> u64 {
    std::env::var("LOOPDYN_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

/// Values that have broken parsers and numerics before.
#[rustfmt::skip]
const NUMBERS: &[&str] = &[
    "1e308", "-1e308", "1e-320", "nan", "NaN", "inf", "-inf", "0", "-0", "-1", "1e17", "1e6",
    "3.4e38", "", " ", "abc", "1,2", "0x10", "1e", "--1", "9999999999999999999999", "1e7",
    // and plausible ones, so that mutants reach the model, the closure and the dynamics
    "0.5", "2", "-3.2", "1e-9", "100", "0.001", "1", "-0.25", "7",
];

/// One mutation of `text`: a number replaced, bytes deleted, flipped or duplicated, a line
/// repeated or dropped, or the text cut.
fn mutate(text: &str, rng: &mut Rng) -> String {
    if text.is_empty() {
        return String::new();
    }
    let bytes = text.as_bytes();
    let mut out = bytes.to_vec();
    match rng.below(10) {
        0..=4 => {
            // A number (a run of digits, signs, dots, e) replaced by a hostile value.
            let starts: Vec<usize> = (0..bytes.len())
                .filter(|&i| {
                    bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric())
                })
                .collect();
            if let Some(&s) = starts.get(rng.below(starts.len())) {
                let mut e = s;
                while e < bytes.len() && b"0123456789.eE+-".contains(&bytes[e]) {
                    e += 1;
                }
                out.splice(s..e, rng.pick(NUMBERS).bytes());
            }
        }
        5 => {
            let s = rng.below(out.len());
            let n = 1 + rng.below(40);
            out.drain(s..(s + n).min(out.len()));
        }
        6 => {
            let k = rng.below(out.len());
            out[k] ^= 1 << rng.below(8);
        }
        7 => {
            let s = rng.below(out.len());
            let n = 1 + rng.below(200);
            let piece = out[s..(s + n).min(out.len())].to_vec();
            let at = rng.below(out.len());
            out.splice(at..at, piece);
        }
        8 => {
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.below(lines.len());
            let mut l: Vec<&str> = lines.clone();
            if rng.below(2) == 0 {
                l.insert(k, lines[k]);
            } else {
                l.remove(k);
            }
            out = l.join("\n").into_bytes();
        }
        _ => out.truncate(rng.below(out.len())),
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn corpus(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| {
        p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(kind))
    });
    files.sort();
    files
}

/// Runs `f` on `input`; a panic fails the test with the case to reproduce it.
fn no_panic<T>(what: &str, case: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(e) => {
            let why = e
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| e.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            panic!("{what} panicked on {case}: {why}");
        }
    }
}

/// A URDF through every stage that reads it, as the CLI and the node do; returns how far it
/// got (0: refused when read, 1: refused by the model, 2: refused by the closure or the
/// sensitivities, 3: stepped).
fn check_urdf(text: &str, case: &str) -> usize {
    let d = match Description::from_str(text, "fuzz.urdf") {
        Ok(d) => d,
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("fuzz.urdf"),
                "{case}: error without the file: {msg}"
            );
            return 0;
        }
    };
    let model = match Model::new(&d) {
        Ok(m) => m,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "{case}: empty error");
            return 1;
        }
    };
    let params: Vec<ParamId> = ParamId::all(&d).into_iter().take(3).collect();
    let Ok(mut p) = Pipeline::new(model, &params) else {
        return 2;
    };
    let na = p.model().n_actuated();
    let mut rng = Rng::new(case.len() as u64);
    for k in 0..5 {
        let qa: Vec<f64> = (0..na)
            .map(|_| (rng.below(2000) as f64 - 1000.0) * 1e-3)
            .collect();
        let v = vec![0.1 * k as f64; na];
        if p.step(&qa, &v, &v).is_ok() {
            let finite = p.tau_c().iter().chain(p.q()).all(|x| x.is_finite())
                && p.eta().iter().all(|x| x.is_finite());
            assert!(
                finite,
                "{case}: a step succeeded with a non-finite result: {text}"
            );
        }
    }
    3
}

fn shipped_urdfs() -> Vec<(String, String)> {
    [
        "five_link",
        "five_link_explicit",
        "four_bar",
        "palletizer",
        "two_link",
    ]
    .iter()
    .map(|n| {
        let path = common::urdf(&format!("{n}.urdf"));
        (n.to_string(), std::fs::read_to_string(path).unwrap())
    })
    .collect()
}

#[test]
fn urdf_mutations() {
    for f in corpus("urdf") {
        let text = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
        no_panic("the URDF reader", &f.display().to_string(), || {
            check_urdf(&text, &f.display().to_string())
        });
    }
    let urdfs = shipped_urdfs();
    let mut rng = Rng::new(1);
    let mut reached = [0u64; 4];
    for case in 0..cases() {
        let (name, base) = rng.pick(&urdfs);
        // One to three mutations on top of each other.
        let mut text = base.clone();
        for _ in 0..1 + rng.below(3) {
            text = mutate(&text, &mut rng);
        }
        let id = format!("urdf case {case} (from {name})");
        reached[no_panic("the URDF reader", &id, || check_urdf(&text, &id))] += 1;
    }
    eprintln!(
        "urdf: {} cases: {} refused when read, {} by the model, {} by the closure or sensitivities, {} stepped",
        cases(),
        reached[0],
        reached[1],
        reached[2],
        reached[3]
    );
}

/// The next message of a hostile stream: mostly a random walk of every joint (1 kHz), one in
/// three with one thing wrong (names, lengths, values, stamps).
fn message(rng: &mut Rng, names: &[String], walk: &mut [f64], t: &mut f64) -> JointState {
    for q in walk.iter_mut() {
        *q += (rng.below(2001) as f64 - 1000.0) * 1e-6;
    }
    let mut names: Vec<String> = names.to_vec();
    let mut position = walk.to_vec();
    let mut velocity: Vec<f64> = (0..walk.len())
        .map(|_| (rng.below(200) as f64 - 100.0) * 1e-2)
        .collect();
    let mut step = 1e-3;
    let wrong = if rng.below(3) == 0 { rng.below(16) } else { 99 };
    let k = rng.below(names.len());
    match wrong {
        0 => {
            let n = rng.below(names.len());
            names.truncate(n);
            position.truncate(n);
            velocity.truncate(n);
        }
        1 => {
            names.push(names[k].clone());
            position.push(position[k]);
            velocity.push(0.0);
        }
        2 => {
            names.push("no_such_joint".into());
            position.push(0.0);
            velocity.push(0.0);
        }
        3 => {
            names.reverse();
            position.reverse();
            velocity.reverse();
        }
        4 => position[k] = f64::NAN,
        5 => velocity[k] = f64::INFINITY,
        6 => position[k] = if rng.below(2) == 0 { 1e308 } else { -1e308 },
        7 => position[k] = 1e17,
        8 => position[k] = 1570796.3267948965,
        9 => velocity[k] = 1e200,
        10 => position.push(0.0),
        11 => velocity.clear(),
        12 => step = 0.0,
        13 => step = *rng.pick(&[-0.002, -5.0, 0.5, 3.0]),
        14 => step = 1e-9,
        _ => {}
    }
    *t += step;
    let ns = (*t * 1e9) as i64;
    JointState {
        header: Header {
            stamp: Time::from_nanos(ns.max(0)),
            frame_id: String::new(),
        },
        name: names,
        position,
        velocity,
        effort: Vec::new(),
    }
}

#[test]
fn joint_state_streams() {
    let mut rng = Rng::new(2);
    let (mut published, mut total) = (0u64, 0u64);
    let mut rejected = std::collections::BTreeMap::new();
    let robots = ["five_link", "four_bar", "palletizer", "five_link_explicit"];
    for robot in robots {
        let d = common::description(&format!("{robot}.urdf"));
        let params: Vec<ParamId> = ParamId::all(&d).into_iter().take(2).collect();
        for source in [AccelerationSource::Backward, AccelerationSource::Central] {
            let p = Pipeline::new(Model::new(&d).unwrap(), &params).unwrap();
            let names: Vec<String> = p.model().joint_names().to_vec();
            let mut walk: Vec<f64> = p.q().to_vec();
            let mut proc = Processor::new(p, source);
            let mut t = 100.0;
            for case in 0..cases() * 5 {
                let msg = message(&mut rng, &names, &mut walk, &mut t);
                let id = format!("{robot} message {case}: {msg:?}");
                let r = no_panic("the processor", &id, || proc.process(&msg));
                total += 1;
                match r {
                    Ok(Outcome::Published) => published += 1,
                    Err(why) => *rejected.entry(why.key()).or_insert(0u64) += 1,
                    _ => {}
                }
                if r == Ok(Outcome::Published) {
                    let out = [proc.torques(), proc.tree_joint_states()]
                        .into_iter()
                        .chain(proc.torque_sensitivity());
                    for m in out {
                        let all = m.position.iter().chain(&m.velocity).chain(&m.effort);
                        assert!(all.clone().all(|x| x.is_finite()), "{id}: published {m:?}");
                    }
                }
            }
        }
    }
    eprintln!("joint states: {total} messages, {published} published, rejected {rejected:?}");
}

fn loopdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_loopdyn"))
        .args(args)
        .output()
        .unwrap()
}

/// A CLI run that may fail but only as documented: exit 0 or 1, no panic, an exit 0 with
/// finite numbers only.
fn check_cli(out: &std::process::Output, case: &str) -> i32 {
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stderr.contains("panicked"), "{case}: {stderr}");
    match out.status.code() {
        Some(0) => {
            let lower = stdout.to_lowercase();
            assert!(
                !lower.contains("nan") && !lower.contains("inf"),
                "{case}: {stdout}"
            );
        }
        Some(1) => assert!(
            stderr.contains("error"),
            "{case}: exit 1 without an error: {stderr}"
        ),
        other => panic!("{case}: exit {other:?}: {stderr}"),
    }
    out.status.code().unwrap_or(-1)
}

#[test]
fn csv_mutations() {
    let dir = Scratch::dir("fuzz-csv");
    let urdf = common::urdf("four_bar.urdf");
    let mut base = String::from("t,q:crank_joint,dq:crank_joint,ddq:crank_joint\n");
    for k in 0..20 {
        let t = k as f64 * 0.01;
        base.push_str(&format!("{t},{},{},0.5\n", 1.5 + t, 1.0 + 0.5 * t));
    }
    let states = dir.join("states.csv");
    let mut inputs: Vec<(String, Vec<u8>)> = corpus("csv")
        .into_iter()
        .map(|f| (f.display().to_string(), std::fs::read(&f).unwrap()))
        .collect();
    let mut rng = Rng::new(3);
    // Each case is a process: a tenth of the budget.
    for case in 0..cases() / 10 {
        let mut text = base.clone();
        for _ in 0..1 + rng.below(3) {
            text = mutate(&text, &mut rng);
        }
        inputs.push((format!("csv case {case}"), text.into_bytes()));
    }
    let mut exits = [0u64; 2];
    for (id, bytes) in inputs {
        std::fs::write(&states, &bytes).unwrap();
        let out = loopdyn(&[
            "solve",
            urdf.to_str().unwrap(),
            "--states",
            states.to_str().unwrap(),
            "--params",
            "crank/mass",
        ]);
        exits[check_cli(&out, &format!("{id}: {}", String::from_utf8_lossy(&bytes))) as usize] += 1;
    }
    eprintln!(
        "csv: {} runs of solve, {} exit 0, {} exit 1",
        exits[0] + exits[1],
        exits[0],
        exits[1]
    );
}

/// A JointState as CDR (little-endian, with the 4-byte encapsulation header), as rosbag2
/// stores it.
fn cdr_joint_state(sec: i32, nanosec: u32, names: &[&str], q: &[f64], dq: &[f64]) -> Vec<u8> {
    let mut b = vec![0, 1, 0, 0];
    let align = |b: &mut Vec<u8>, n: usize| {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0);
        }
    };
    let string = |b: &mut Vec<u8>, s: &str| {
        align(b, 4);
        b.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
        b.extend_from_slice(s.as_bytes());
        b.push(0);
    };
    b.extend_from_slice(&sec.to_le_bytes());
    b.extend_from_slice(&nanosec.to_le_bytes());
    string(&mut b, "arm");
    align(&mut b, 4);
    b.extend_from_slice(&(names.len() as u32).to_le_bytes());
    for n in names {
        string(&mut b, n);
    }
    for seq in [q, dq, &[][..]] {
        align(&mut b, 4);
        b.extend_from_slice(&(seq.len() as u32).to_le_bytes());
        if !seq.is_empty() {
            align(&mut b, 8);
        }
        for x in seq {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b
}

/// A one-file MCAP bag of 30 JointStates of the four-bar, written with the mcap crate; `cut`
/// shortens every message's CDR to that many bytes.
fn mcap_bag(cut: Option<usize>) -> Vec<u8> {
    let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema("sensor_msgs/msg/JointState", "ros2msg", b"")
        .unwrap();
    let ch = w
        .add_channel(schema, "/joint_states", "cdr", &Default::default())
        .unwrap();
    for k in 0..30u32 {
        let t = k as f64 * 0.01;
        let mut data = cdr_joint_state(100, k * 10_000_000, &["crank_joint"], &[1.5 + t], &[1.0]);
        if let Some(n) = cut {
            data.truncate(n);
        }
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k,
            log_time: 100_000_000_000 + k as u64 * 10_000_000,
            publish_time: 0,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn bag_mutations() {
    let dir = Scratch::dir("fuzz-bag");
    let urdf = common::urdf("four_bar.urdf");
    let params = dir.join("params.yaml");
    std::fs::write(
        &params,
        format!(
            "/**:\n  ros__parameters:\n    urdf_path: {}\n",
            urdf.display()
        ),
    )
    .unwrap();
    let good = mcap_bag(None);
    let mut rng = Rng::new(4);
    // The valid bag first; then inputs that once broke the bag tool: CDR messages of 2 and 3
    // bytes, one byte overwritten, and (below) a metadata.yaml naming /dev/zero.
    let mut inputs: Vec<(String, Vec<u8>)> = vec![
        ("the valid bag".into(), good.clone()),
        ("2-byte CDR messages".into(), mcap_bag(Some(2))),
        ("3-byte CDR messages".into(), mcap_bag(Some(3))),
    ];
    for k in [40, 200, good.len() / 2, good.len() - 30] {
        let mut b = good.clone();
        b[k] = !b[k];
        inputs.push((format!("byte {k} overwritten"), b));
    }
    for case in 0..cases() / 10 {
        let mut bytes = good.clone();
        for _ in 0..1 + rng.below(4) {
            if bytes.is_empty() {
                break;
            }
            match rng.below(4) {
                0 => {
                    let k = rng.below(bytes.len());
                    bytes[k] = rng.next() as u8;
                }
                1 => {
                    let (k, n) = (rng.below(bytes.len()), bytes.len());
                    bytes[k..(k + 8).min(n)].fill(0xff);
                }
                2 => bytes.truncate(rng.below(bytes.len())),
                _ => {
                    let s = rng.below(bytes.len());
                    bytes.drain(s..(s + 1 + rng.below(64)).min(bytes.len()));
                }
            }
        }
        inputs.push((format!("bag case {case}"), bytes));
    }
    let mut exits = [0u64; 2];
    for (k, (id, bytes)) in inputs.iter().enumerate() {
        let bag = dir.join(format!("in{k}"));
        std::fs::create_dir_all(&bag).unwrap();
        std::fs::write(bag.join("in.mcap"), bytes).unwrap();
        if k == 1 {
            std::fs::write(
                bag.join("metadata.yaml"),
                "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  relative_file_paths: [/dev/zero]\n",
            )
            .unwrap();
        }
        let out_bag = dir.join(format!("out{k}"));
        let out = loopdyn(&[
            "bag",
            bag.to_str().unwrap(),
            out_bag.to_str().unwrap(),
            "--params-file",
            params.to_str().unwrap(),
        ]);
        exits[check_cli(&out, id) as usize] += 1;
        if k == 0 {
            assert_eq!(
                out.status.code(),
                Some(0),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let _ = std::fs::remove_dir_all(&bag);
        let _ = std::fs::remove_dir_all(&out_bag);
    }
    eprintln!(
        "bag: {} runs of bag, {} exit 0, {} exit 1",
        exits[0] + exits[1],
        exits[0],
        exits[1]
    );
}
