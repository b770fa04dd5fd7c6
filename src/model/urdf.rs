//! URDF text → [`Description`]: the robot as written, in plain `f64`, before numbering.
//!
//! `urdf-rs` reads the values; it does not check the tree (one root, one parent per link, links
//! that exist) and it cannot tell a missing `<inertial>` from a zero one, so this module checks
//! those on the same text with `roxmltree`, which also gives every error its line and column.

use std::collections::HashMap;

use super::ModelError;
use super::annotation::{self, Annotation};

#[derive(Clone, Debug, PartialEq)]
pub struct InertialDesc {
    pub mass: f64,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass, in the `<inertial>` frame.
    pub inertia: [f64; 6],
}

#[derive(Clone, Debug, PartialEq)]
pub struct LinkDesc {
    pub name: String,
    pub inertial: Option<InertialDesc>,
    pub line: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// `revolute` and `continuous`.
    Revolute,
    Prismatic,
    Fixed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MimicDesc {
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JointDesc {
    pub name: String,
    pub kind: JointType,
    /// Indices into [`Description::links`].
    pub parent: usize,
    pub child: usize,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    /// Unit vector in the joint frame.
    pub axis: [f64; 3],
    pub mimic: Option<MimicDesc>,
    pub line: u32,
}

/// The robot as the file states it: links and joints in file order, plus the loop annotation.
#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    pub name: String,
    /// Where the text came from, for error messages ("robot_description" for topic text).
    pub source: String,
    pub links: Vec<LinkDesc>,
    pub joints: Vec<JointDesc>,
    pub annotation: Annotation,
}

impl Description {
    pub fn from_file(path: &std::path::Path) -> Result<Description, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ModelError::new(
                path.display().to_string(),
                0,
                format!("cannot read the file: {e}"),
            )
        })?;
        Self::from_str(&text, &path.display().to_string())
    }

    pub fn from_str(text: &str, source: &str) -> Result<Description, ModelError> {
        let err = |line: u32, msg: String| ModelError::new(source.to_string(), line, msg);
        let doc = roxmltree::Document::parse(text).map_err(|e| {
            let p = e.pos();
            ModelError::new(
                source.to_string(),
                p.row,
                format!("malformed XML (column {}): {e}", p.col),
            )
        })?;
        let root = doc.root_element();
        if root.tag_name().name() != "robot" || root.tag_name().namespace().is_some() {
            return Err(err(
                line_of(&doc, root),
                format!(
                    "the root element is <{}>, not <robot>",
                    root.tag_name().name()
                ),
            ));
        }
        // Only un-prefixed <link>/<joint> are URDF (urdf-rs also takes `<x:joint>` as a joint).
        let is = |n: &roxmltree::Node, tag: &str| {
            n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace().is_none()
        };
        let link_nodes: Vec<_> = root.children().filter(|n| is(n, "link")).collect();
        let joint_nodes: Vec<_> = root.children().filter(|n| is(n, "joint")).collect();
        // What urdf-rs would only report without a line.
        for node in &link_nodes {
            let name = node.attribute("name").unwrap_or("?");
            if let Some(inode) = node.children().find(|n| is(n, "inertial")) {
                for tag in ["mass", "inertia"] {
                    if !inode.children().any(|n| is(&n, tag)) {
                        return Err(err(
                            line_of(&doc, inode),
                            format!("link '{name}': <inertial> has no <{tag}>"),
                        ));
                    }
                }
            }
        }
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| err(0, format!("invalid URDF: {e}")))?;

        let mut links = Vec::new();
        let mut link_index: HashMap<String, usize> = HashMap::new();
        for node in &link_nodes {
            let name = node
                .attribute("name")
                .ok_or_else(|| err(line_of(&doc, *node), "a <link> has no name".into()))?;
            let line = line_of(&doc, *node);
            if link_index.insert(name.to_string(), links.len()).is_some() {
                return Err(err(line, format!("link '{name}' is defined twice")));
            }
            let parsed = robot.links.iter().find(|l| l.name == name).ok_or_else(|| {
                err(
                    line,
                    format!("link '{name}' was not read by the URDF parser"),
                )
            })?;
            let inertial = match node.children().find(|n| is(n, "inertial")) {
                None => None,
                Some(inode) => {
                    let l = line_of(&doc, inode);
                    let i = &parsed.inertial;
                    let d = InertialDesc {
                        mass: i.mass.value,
                        xyz: i.origin.xyz.0,
                        rpy: i.origin.rpy.0,
                        inertia: [
                            i.inertia.ixx,
                            i.inertia.ixy,
                            i.inertia.ixz,
                            i.inertia.iyy,
                            i.inertia.iyz,
                            i.inertia.izz,
                        ],
                    };
                    check_inertial(&d).map_err(|why| err(l, format!("link '{name}': {why}")))?;
                    Some(d)
                }
            };
            links.push(LinkDesc {
                name: name.to_string(),
                inertial,
                line,
            });
        }

        let mut joints: Vec<JointDesc> = Vec::new();
        let mut parent_of: HashMap<usize, usize> = HashMap::new();
        for node in &joint_nodes {
            let line = line_of(&doc, *node);
            let name = node
                .attribute("name")
                .ok_or_else(|| err(line, "a <joint> has no name".into()))?;
            if joints.iter().any(|j| j.name == name) {
                return Err(err(line, format!("joint '{name}' is defined twice")));
            }
            let j = robot
                .joints
                .iter()
                .find(|j| j.name == name)
                .ok_or_else(|| {
                    err(
                        line,
                        format!("joint '{name}' was not read by the URDF parser"),
                    )
                })?;
            let kind = match &j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    JointType::Revolute
                }
                urdf_rs::JointType::Prismatic => JointType::Prismatic,
                urdf_rs::JointType::Fixed => JointType::Fixed,
                other => {
                    return Err(err(
                        line,
                        format!(
                            "joint '{name}' has type {other:?}: loopdyn models revolute, continuous, prismatic and fixed joints (a floating base or planar joint is not a joint of an arm)"
                        ),
                    ));
                }
            };
            let find = |l: &str, role: &str| {
                link_index.get(l).copied().ok_or_else(|| {
                    err(
                        line,
                        format!("joint '{name}' names {role} link '{l}', which is not defined"),
                    )
                })
            };
            let parent = find(&j.parent.link, "parent")?;
            let child = find(&j.child.link, "child")?;
            if parent == child {
                return Err(err(
                    line,
                    format!("joint '{name}' connects link '{}' to itself", j.parent.link),
                ));
            }
            if let Some(prev) = parent_of.insert(child, joints.len()) {
                return Err(err(
                    line,
                    format!(
                        "link '{}' has two parents: joints '{}' and '{name}' (a URDF is a tree; close a loop with <loop:loop_joint>)",
                        j.child.link, joints[prev].name
                    ),
                ));
            }
            let a = j.axis.xyz.0;
            let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if kind != JointType::Fixed && !(norm > 1e-12 && norm.is_finite()) {
                return Err(err(
                    line,
                    format!("joint '{name}' has a zero or invalid axis"),
                ));
            }
            let axis = if norm > 0.0 {
                [a[0] / norm, a[1] / norm, a[2] / norm]
            } else {
                [1.0, 0.0, 0.0]
            };
            let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
            if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
                return Err(err(
                    line,
                    format!("joint '{name}' has a non-finite <origin>"),
                ));
            }
            let mimic = j.mimic.as_ref().map(|m| MimicDesc {
                joint: m.joint.clone(),
                multiplier: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            });
            joints.push(JointDesc {
                name: name.to_string(),
                kind,
                parent,
                child,
                xyz,
                rpy,
                axis,
                mimic,
                line,
            });
        }

        let roots: Vec<&str> = (0..links.len())
            .filter(|i| !parent_of.contains_key(i))
            .map(|i| links[i].name.as_str())
            .collect();
        if links.is_empty() {
            return Err(err(line_of(&doc, root), "the robot has no links".into()));
        }
        if roots.len() != 1 {
            return Err(err(
                line_of(&doc, root),
                if roots.is_empty() {
                    "the links form a cycle: no link is the root (close a loop with <loop:loop_joint>, not a second parent)".to_string()
                } else {
                    format!(
                        "the robot has {} root links ({}): a URDF has exactly one",
                        roots.len(),
                        roots.join(", ")
                    )
                },
            ));
        }
        let annotation = annotation::parse(&doc, source)?;
        Ok(Description {
            name: robot.name.clone(),
            source: source.to_string(),
            links,
            joints,
            annotation,
        })
    }

    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}

pub(crate) fn line_of(doc: &roxmltree::Document, node: roxmltree::Node) -> u32 {
    doc.text_pos_at(node.range().start).row
}

fn check_inertial(d: &InertialDesc) -> Result<(), String> {
    let all = std::iter::once(d.mass)
        .chain(d.xyz)
        .chain(d.rpy)
        .chain(d.inertia);
    if all.into_iter().any(|v| !v.is_finite()) {
        return Err("<inertial> has a non-finite value".into());
    }
    if d.mass < 0.0 {
        return Err(format!("negative mass {}", d.mass));
    }
    let [xx, xy, xz, yy, yz, zz] = d.inertia;
    let m = nalgebra::Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    let ev = m.symmetric_eigenvalues();
    let scale = ev.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-12);
    let tol = 1e-9 * scale;
    if ev.iter().any(|&e| e < -tol) {
        return Err(format!(
            "the inertia tensor is not positive semi-definite (eigenvalues {:.3e}, {:.3e}, {:.3e})",
            ev[0], ev[1], ev[2]
        ));
    }
    let mut s = [ev[0], ev[1], ev[2]];
    s.sort_by(f64::total_cmp);
    if s[0] + s[1] < s[2] - tol {
        return Err(format!(
            "the principal moments {:.4e}, {:.4e}, {:.4e} violate the triangle inequality (no rigid body has them)",
            s[0], s[1], s[2]
        ));
    }
    Ok(())
}
