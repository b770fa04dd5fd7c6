#![allow(dead_code)]
//! Helpers shared by the integration tests: a seeded random generator, loading, finite
//! differences, scratch files. Nothing here computes dynamics.

pub mod paper;

use loopdyn::model::{Description, Model, ParamId};
use loopdyn::pipeline::Pipeline;

pub const G: f64 = 9.81;

/// A scratch file or directory in the temporary directory, `loopdyn-<process>-<k>-<name>` (`k`
/// counts this process's, so tests running side by side never share one), removed with what it
/// holds when dropped, so that runs leave nothing behind; a failing test's is kept, and named
/// on stderr.
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    /// The path, nothing there.
    pub fn file(name: &str) -> Scratch {
        static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("loopdyn-{}-{k}-{name}", std::process::id()));
        remove(&path);
        Scratch(path)
    }

    /// The path, an empty directory there.
    pub fn dir(name: &str) -> Scratch {
        let s = Scratch::file(name);
        std::fs::create_dir_all(&s.0).unwrap();
        s
    }

    /// A file holding `text`.
    pub fn with(name: &str, text: &str) -> Scratch {
        let s = Scratch::file(name);
        std::fs::write(&s.0, text).unwrap();
        s
    }
}

fn remove(path: &std::path::Path) {
    let _ = std::fs::remove_dir_all(path).or_else(|_| std::fs::remove_file(path));
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {}", self.0.display());
        } else {
            remove(&self.0);
        }
    }
}

/// A bundled robot (urdf/) or a test robot (tests/).
pub fn urdf(name: &str) -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let bundled = root.join("urdf").join(name);
    if bundled.exists() {
        bundled
    } else {
        root.join("tests").join(name)
    }
}

pub fn description(name: &str) -> Description {
    Description::from_file(&urdf(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn pipeline(name: &str, params: &[&str]) -> Pipeline {
    let d = description(name);
    let ids = ParamId::parse_list(
        &d,
        &params.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap();
    let model = Model::with_gravity(&d, [0.0, 0.0, -G]).unwrap_or_else(|e| panic!("{e}"));
    Pipeline::new(model, &ids).unwrap_or_else(|e| panic!("{e}"))
}

/// xorshift64*: deterministic, dependency-free.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    /// An index below `n` (0 for an empty range).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// Richardson-extrapolated central difference of a vector function (error O(h⁴)).
pub fn derivative(f: &mut dyn FnMut(f64) -> Vec<f64>, x: f64, h: f64) -> Vec<f64> {
    let mut central = |h: f64| {
        let (a, b) = (f(x + h), f(x - h));
        a.iter()
            .zip(&b)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect::<Vec<f64>>()
    };
    let d1 = central(h);
    let d2 = central(h / 2.0);
    d1.iter()
        .zip(&d2)
        .map(|(a, b)| (4.0 * b - a) / 3.0)
        .collect()
}

/// The time in an error message of the form "... at t = 1.570789: why".
pub fn reported_time(err: &str) -> f64 {
    let after = err
        .split("t = ")
        .nth(1)
        .unwrap_or_else(|| panic!("no 't = ' in {err:?}"));
    after
        .split(':')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap_or_else(|e| panic!("{e} in {err:?}"))
}

pub fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.15e}, want {want:.15e} (|diff| {:.3e} > {tol:.1e})",
        (got - want).abs()
    );
}

/// The drive terms [`with_drives`] gives joint `k` (tree order) of a robot: viscous, Coulomb,
/// armature, and for an actuated joint `a` (URDF order of the actuated joints) its offset.
pub fn drive_of(k: usize) -> [f64; 3] {
    [
        0.2 + 0.1 * k as f64,
        0.3 + 0.05 * k as f64,
        0.01 + 0.004 * k as f64,
    ]
}
pub fn offset_of(a: usize) -> f64 {
    if a.is_multiple_of(2) {
        0.15 + 0.1 * a as f64
    } else {
        -0.2
    }
}

/// A robot's URDF text with drive terms on every moving joint: `<dynamics damping friction>`
/// and `<loop:drive armature>`, with an offset on the actuated joints ([`drive_of`],
/// [`offset_of`]).
pub fn with_drives_text(name: &str) -> String {
    let text = std::fs::read_to_string(urdf(name)).unwrap();
    let plain = Model::new(&description(name)).unwrap();
    let mut out = text.clone();
    let mut annotation = String::new();
    for (k, joint) in plain.joint_names().iter().enumerate() {
        let [viscous, coulomb, armature] = drive_of(k);
        let start = out
            .find(&format!("<joint name=\"{joint}\""))
            .unwrap_or_else(|| panic!("{name}: no <joint name=\"{joint}\""));
        let end = start + out[start..].find("</joint>").unwrap();
        out.insert_str(
            end,
            &format!("<dynamics damping=\"{viscous}\" friction=\"{coulomb}\"/>"),
        );
        let offset = plain
            .actuated()
            .iter()
            .position(|&i| i == k + 1)
            .map(|a| format!(" offset=\"{}\"", offset_of(a)))
            .unwrap_or_default();
        annotation.push_str(&format!(
            "<loop:drive joint=\"{joint}\" armature=\"{armature}\"{offset}/>\n"
        ));
    }
    if !out.contains("xmlns:loop=") {
        out = out.replacen(
            "<robot ",
            "<robot xmlns:loop=\"https://github.com/loopdyn/urdf-loop\" ",
            1,
        );
    }
    out.replace("</robot>", &(annotation + "</robot>"))
}

pub fn with_drives(name: &str) -> Description {
    Description::from_str(&with_drives_text(name), name).unwrap_or_else(|e| panic!("{e}"))
}

/// Perturbed values of every inertial parameter (±30 % masses, centres moved, inertias made
/// full) and of every drive term.
pub fn perturbed(d: &Description, seed: u64) -> Description {
    let mut rng = Rng::new(seed);
    let mut d = d.clone();
    for p in ParamId::all(&d) {
        let name = p.name(&d);
        let v = p.value(&d);
        let kind = name.rsplit_once('/').unwrap().1;
        let new = match kind {
            "mass" => v * (1.0 + 0.3 * rng.vec(1, -1.0, 1.0)[0]),
            "com_x" | "com_y" | "com_z" => v + rng.vec(1, -0.05, 0.05)[0],
            "ixx" | "iyy" | "izz" => v + rng.vec(1, 0.02, 0.05)[0],
            "ixy" | "ixz" | "iyz" => v + rng.vec(1, -0.005, 0.005)[0],
            "viscous" | "coulomb" | "armature" => v * (1.0 + 0.3 * rng.vec(1, -1.0, 1.0)[0]),
            "offset" => v + rng.vec(1, -0.1, 0.1)[0],
            _ => continue,
        };
        d = p.with_value(&d, new);
    }
    d
}

/// A standard normal sample (Box–Muller).
pub fn gaussian(rng: &mut Rng) -> f64 {
    let (u, v) = (rng.uniform(1e-300, 1.0), rng.uniform(0.0, 1.0));
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}
