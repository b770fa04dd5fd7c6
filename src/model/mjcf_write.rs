//! A [`Description`] written as MJCF, so that MuJoCo simulates the same robot: links become
//! nested bodies, loop joints become `<equality>` constraints between sites at the loop
//! frames, couplings become `<joint>` equalities, actuated joints get a `<motor>`.
//!
//! - A body's frame is its link's frame (its joint at `pos` 0), except that a massless link
//!   whose only child is a moving joint is folded into that child's body as the body's first
//!   joint (MuJoCo refuses massless moving bodies; several joints in one body are MJCF's way).
//! - A revolute loop joint is two connects: at the frames' origins and one unit along the axis.
//!   A spherical loop joint is one connect, a fixed one a weld; MJCF has no prismatic equality.
//! - The reference configuration is the keyframe `reference` (the MJCF reader's reference).
//! - A root link not named `world` is a body welded to the world, so its name stays.

use std::collections::HashMap;
use std::fmt::Write;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::ModelError;
use super::annotation::{LoopFrame, LoopKind};
use super::urdf::{Description, Format, JointType, OFFSET};
use super::write::{comment, esc};

type Pose = Isometry3<f64>;

/// The smallest principal moment written (kg·m²): MuJoCo refuses a moving body with a zero one.
const MIN_MOMENT: f64 = 1e-12;

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// `pos="…" quat="…"` of a pose (both omitted where they are the identity).
fn pose_attrs(p: &Pose) -> String {
    let mut s = String::new();
    let t = p.translation.vector;
    if t != Vector3::zeros() {
        s += &format!(" pos=\"{}\"", v3(&t));
    }
    let q = p.rotation.quaternion();
    if p.rotation.angle() != 0.0 {
        s += &format!(" quat=\"{} {} {} {}\"", q.w, q.i, q.j, q.k);
    }
    s
}

struct Writer<'d> {
    d: &'d Description,
    /// Joints (indices) whose parent is each link.
    children: Vec<Vec<usize>>,
    /// Links a loop frame is on.
    framed: Vec<bool>,
    /// Joints in the order they are written (MuJoCo's joint order).
    order: Vec<usize>,
    /// The indentation of each open body.
    closing: Vec<usize>,
}

/// Indentation, deep bodies flush at twelve levels (a long chain would otherwise grow the file
/// with the square of its length).
fn pad(level: usize) -> String {
    "  ".repeat(level.min(12))
}

pub(crate) fn to_mjcf(d: &Description) -> Result<String, ModelError> {
    let err = |line: u32, msg: String| ModelError::at(&d.source, line, msg);
    let mut children = vec![Vec::new(); d.links.len()];
    let mut has_parent = vec![false; d.links.len()];
    for (k, j) in d.joints.iter().enumerate() {
        children[j.parent].push(k);
        has_parent[j.child] = true;
        if j.drive.values[OFFSET] != 0.0 {
            return Err(err(
                j.line,
                format!(
                    "joint '{}' has a drive offset: MJCF has no constant joint force to write it as",
                    j.name
                ),
            ));
        }
    }
    let mut framed = vec![false; d.links.len()];
    for l in &d.annotation.loops {
        for f in [&l.parent, &l.child] {
            framed[d.link(&f.link).expect("checked when read")] = true;
        }
        if l.kind == LoopKind::Prismatic {
            return Err(err(
                l.line,
                format!(
                    "loop joint '{}' is prismatic: MJCF has no equality that leaves a translation free",
                    l.name
                ),
            ));
        }
    }
    let root = (0..d.links.len())
        .find(|&l| !has_parent[l])
        .expect("a tree has a root");
    let mut w = Writer {
        d,
        children,
        framed,
        order: Vec::new(),
        closing: Vec::new(),
    };
    let mut body = String::new();
    let world = d.links[root].name == "world";
    if !world {
        body += &format!("    <body name=\"{}\">\n", esc(&d.links[root].name));
    }
    let indent = if world { 2 } else { 3 };
    let mut sites = String::new();
    w.sites(root, indent + 1, &mut sites);
    body += &sites;
    // Depth first without recursion (a chain nests as deep as it is long): each body's
    // children, then its closing tag.
    let mut todo: Vec<Option<(usize, usize)>> = w.children[root]
        .iter()
        .rev()
        .map(|&k| Some((k, indent)))
        .collect();
    while let Some(task) = todo.pop() {
        match task {
            None => {
                let level = w.closing.pop().expect("a body is open");
                let _ = writeln!(body, "{}</body>", pad(level));
            }
            Some((k, level)) => {
                let child = w.body(k, level, &mut body)?;
                todo.push(None);
                todo.extend(
                    w.children[child]
                        .iter()
                        .rev()
                        .map(|&c| Some((c, level + 1))),
                );
            }
        }
    }
    if !world {
        body += "    </body>\n";
    }
    let a = &d.annotation;
    let mut eq = String::new();
    for l in &a.loops {
        let n = esc(&l.name);
        match l.kind {
            LoopKind::Spherical => {
                let _ = writeln!(
                    eq,
                    "    <connect name=\"{n}\" site1=\"{n}__p\" site2=\"{n}__c\"/>"
                );
            }
            LoopKind::Revolute => {
                let _ = writeln!(
                    eq,
                    "    <connect name=\"{n}\" site1=\"{n}__p\" site2=\"{n}__c\"/>"
                );
                let _ = writeln!(
                    eq,
                    "    <connect name=\"{n}__axis\" site1=\"{n}__pa\" site2=\"{n}__ca\"/>"
                );
            }
            LoopKind::Fixed => {
                let _ = writeln!(
                    eq,
                    "    <weld name=\"{n}\" site1=\"{n}__p\" site2=\"{n}__c\"/>"
                );
            }
            LoopKind::Prismatic => unreachable!("refused above"),
        }
    }
    let mimics = d.joints.iter().filter_map(|j| {
        j.mimic.as_ref().map(|m| {
            (
                j.name.clone(),
                m.offset,
                vec![(m.joint.clone(), m.multiplier)],
                j.line,
            )
        })
    });
    let couplings = a
        .couplings
        .iter()
        .map(|c| (c.joint.clone(), c.offset, c.terms.clone(), c.line))
        .chain(mimics);
    let mut coupled = Vec::new();
    for (joint, offset, terms, line) in couplings {
        coupled.push(joint.clone());
        let (j2, c1) = match terms.as_slice() {
            [] => (String::new(), 0.0),
            [(t, c)] => (format!(" joint2=\"{}\"", esc(t)), *c),
            _ => {
                return Err(err(
                    line,
                    format!(
                        "the coupling of '{joint}' has {} terms: MJCF's <joint> equality relates two joints",
                        terms.len()
                    ),
                ));
            }
        };
        let _ = writeln!(
            eq,
            "    <joint joint1=\"{}\"{j2} polycoef=\"{offset} {c1} 0 0 0\"/>",
            esc(&joint)
        );
    }
    // In τ_c's order, which the reader takes from the actuators' order.
    let actuated: Vec<&str> = match &a.actuated {
        Some((names, _)) => {
            let mut names: Vec<&str> = names.iter().map(String::as_str).collect();
            if d.format != Format::Mjcf {
                names.sort_by_key(|n| d.joint(n));
            }
            names
        }
        None => d
            .joints
            .iter()
            .filter(|j| j.kind != JointType::Fixed && !coupled.contains(&j.name))
            .map(|j| j.name.as_str())
            .collect(),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<!-- {} written by loopdyn convert from {} ({}). -->",
        comment(&d.name),
        comment(&d.source),
        d.format
    );
    for w in &d.warnings {
        let note = if w.message.contains("triangle inequality") {
            " MuJoCo refuses such an inertia unless compiled with balanceinertia."
        } else {
            ""
        };
        let _ = writeln!(s, "<!-- {}{note} -->", comment(&w.message));
    }
    let _ = writeln!(s, "<mujoco model=\"{}\">", esc(&d.name));
    s += "  <compiler angle=\"radian\" autolimits=\"true\"/>\n";
    s += "  <worldbody>\n";
    s += &body;
    s += "  </worldbody>\n";
    if !eq.is_empty() {
        s += "  <equality>\n";
        s += &eq;
        s += "  </equality>\n";
    }
    if !actuated.is_empty() {
        s += "  <actuator>\n";
        for j in &actuated {
            let _ = writeln!(s, "    <motor name=\"{0}\" joint=\"{0}\"/>", esc(j));
        }
        s += "  </actuator>\n";
    }
    if !a.reference.is_empty() {
        let value: HashMap<&str, f64> = a
            .reference
            .iter()
            .map(|(j, v, _)| (j.as_str(), *v))
            .collect();
        let qpos: Vec<String> = w
            .order
            .iter()
            .map(|&k| {
                value
                    .get(d.joints[k].name.as_str())
                    .copied()
                    .unwrap_or(0.0)
                    .to_string()
            })
            .collect();
        let _ = writeln!(
            s,
            "  <keyframe>\n    <key name=\"reference\" qpos=\"{}\"/>\n  </keyframe>",
            qpos.join(" ")
        );
    }
    s += "</mujoco>\n";
    Ok(s)
}

impl Writer<'_> {
    /// The sites of the loop frames on `link`.
    fn sites(&self, link: usize, indent: usize, out: &mut String) {
        let pad = pad(indent);
        let name = &self.d.links[link].name;
        for l in &self.d.annotation.loops {
            let n = esc(&l.name);
            for (f, side) in [(&l.parent, "p"), (&l.child, "c")] {
                if &f.link != name {
                    continue;
                }
                let p = frame_pose(f);
                let _ = writeln!(out, "{pad}<site name=\"{n}__{side}\"{}/>", pose_attrs(&p));
                if l.kind == LoopKind::Revolute {
                    // The axis is the same vector in both frames once they coincide.
                    let axis = Vector3::from(l.axis);
                    let at = p.transform_point(&axis.into()).coords;
                    let _ = writeln!(
                        out,
                        "{pad}<site name=\"{n}__{side}a\" pos=\"{}\"/>",
                        v3(&at)
                    );
                }
            }
        }
    }

    /// Opens the body of joint `k`'s child, with the massless links below it folded in
    /// (their joints first); returns the link whose children come next.
    fn body(&mut self, mut k: usize, indent: usize, out: &mut String) -> Result<usize, ModelError> {
        let d = self.d;
        let mut folded = Vec::new();
        loop {
            let j = &d.joints[k];
            let massless = d.links[j.child]
                .inertial
                .as_ref()
                .is_none_or(|i| i.mass == 0.0 && i.inertia.iter().all(|x| *x == 0.0));
            let only = self.children[j.child].as_slice();
            folded.push(k);
            if j.kind != JointType::Fixed
                && massless
                && !self.framed[j.child]
                && only.len() == 1
                && d.joints[only[0]].kind != JointType::Fixed
            {
                k = only[0];
            } else {
                break;
            }
        }
        let j = &d.joints[k];
        let link = &d.links[j.child];
        // Body pose: the product of the folded joints' origins; each joint's axis and pos in
        // the body's frame are its own frame seen from the body (joint i acts before the
        // origins that follow it).
        let origins: Vec<Pose> = folded
            .iter()
            .map(|&f| pose(d.joints[f].xyz, d.joints[f].rpy))
            .collect();
        let body_pose = origins.iter().fold(Pose::identity(), |a, b| a * b);
        let pad = pad(indent);
        let _ = writeln!(
            out,
            "{pad}<body name=\"{}\"{}>",
            esc(&link.name),
            pose_attrs(&body_pose)
        );
        for (i, &f) in folded.iter().enumerate() {
            let jf = &d.joints[f];
            if jf.kind == JointType::Fixed {
                continue;
            }
            let tail = origins[i + 1..]
                .iter()
                .fold(Pose::identity(), |a, b| a * b)
                .inverse();
            let axis = tail.rotation * Vector3::from(jf.axis);
            let pos = tail.translation.vector;
            let mut attrs = format!(" name=\"{}\"", esc(&jf.name));
            if jf.kind == JointType::Prismatic {
                attrs += " type=\"slide\"";
            }
            if pos != Vector3::zeros() {
                attrs += &format!(" pos=\"{}\"", v3(&pos));
            }
            attrs += &format!(" axis=\"{}\"", v3(&axis));
            if let Some((lo, hi)) = jf.limit.position {
                attrs += &format!(" range=\"{lo} {hi}\"");
            }
            for (value, name) in jf
                .drive
                .values
                .iter()
                .zip(["damping", "frictionloss", "armature"])
            {
                if *value != 0.0 {
                    attrs += &format!(" {name}=\"{value}\"");
                }
            }
            let _ = writeln!(out, "{pad}  <joint{attrs}/>");
            self.order.push(f);
        }
        if let Some(i) = &link.inertial
            && (i.mass != 0.0 || i.inertia.iter().any(|x| *x != 0.0))
        {
            let [xx, xy, xz, yy, yz, zz] = i.inertia;
            let r = UnitQuaternion::from_euler_angles(i.rpy[0], i.rpy[1], i.rpy[2]);
            // Principal axes: MuJoCo wants positive principal moments in a moving body, so a
            // zero one (a thin rod about its axis) is written as MIN_MOMENT.
            let e = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz).symmetric_eigen();
            let mut axes = e.eigenvectors;
            if axes.determinant() < 0.0 {
                axes.column_mut(2).neg_mut();
            }
            let principal = r * UnitQuaternion::from_matrix(&axes);
            let q = principal.quaternion();
            let m = e.eigenvalues.map(|v| v.max(MIN_MOMENT));
            let _ = writeln!(
                out,
                "{pad}  <inertial pos=\"{} {} {}\" quat=\"{} {} {} {}\" mass=\"{}\" diaginertia=\"{} {} {}\"/>",
                i.xyz[0], i.xyz[1], i.xyz[2], q.w, q.i, q.j, q.k, i.mass, m[0], m[1], m[2]
            );
        }
        self.sites(j.child, indent + 1, out);
        self.closing.push(indent);
        Ok(j.child)
    }
}

fn frame_pose(f: &LoopFrame) -> Pose {
    pose(f.xyz, f.rpy)
}
