//! URDF text → [`Description`]: the robot as written, in plain `f64`, before numbering.
//!
//! The text is parsed once, by `roxmltree`, which gives every error its line. The links' and
//! joints' values are read from it into urdf-rs's types as urdf-rs reads them (`elements.rs`);
//! this module checks what urdf-rs does not: the tree (one root, one parent per link, links that
//! exist), a missing `<inertial>` told from a zero one, the values' ranges.

use std::collections::HashMap;

use super::annotation::{self, Annotation};
use super::elements::{Elements, is};
use super::sdf::{self, ReadOptions};
use super::{MAX_DRIVE, MAX_INERTIA, MAX_LENGTH, MAX_MASS, MAX_RPY, ModelError, ModelWarning};
use super::{mjcf, urdfplus};

/// Larger than any URDF (a 10 000-link robot's is a few MB).
pub(crate) const MAX_SIZE: u64 = 64 << 20;

/// Deeper than any URDF (robot / link / visual / geometry / mesh is 5): refused before a
/// recursive parser sees it.
const MAX_DEPTH: usize = 32;

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct InertialDesc {
    pub(crate) mass: f64,
    pub(crate) xyz: [f64; 3],
    pub(crate) rpy: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass, in the `<inertial>` frame.
    pub(crate) inertia: [f64; 6],
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LinkDesc {
    pub(crate) name: String,
    pub(crate) inertial: Option<InertialDesc>,
    pub(crate) line: u32,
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
pub(crate) struct MimicDesc {
    pub(crate) joint: String,
    pub(crate) multiplier: f64,
    pub(crate) offset: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct JointDesc {
    pub(crate) name: String,
    pub(crate) kind: JointType,
    /// Indices into [`Description::links`].
    pub(crate) parent: usize,
    pub(crate) child: usize,
    pub(crate) xyz: [f64; 3],
    pub(crate) rpy: [f64; 3],
    /// Unit vector in the joint frame.
    pub(crate) axis: [f64; 3],
    pub(crate) mimic: Option<MimicDesc>,
    pub(crate) drive: DriveDesc,
    pub(crate) limit: LimitDesc,
    pub(crate) line: u32,
}

/// What a joint's `<limit>` bounds: a range where it states `lower` or `upper` (the other
/// then 0, URDF's default), a velocity limit where `velocity` is positive; a continuous joint
/// has no range. Non-finite values bound nothing.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct LimitDesc {
    /// (lower, upper), rad or m.
    pub(crate) position: Option<(f64, f64)>,
    /// rad/s or m/s.
    pub(crate) velocity: Option<f64>,
}

/// A joint's drive terms, [`DRIVE_KINDS`] order (docs/loop-annotation.md "Drive terms"): what
/// its torque carries beside the rigid bodies'. All zero where the file states none.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct DriveDesc {
    /// viscous (N·m·s/rad), Coulomb (N·m), armature (kg·m²), offset (N·m); N and m for a
    /// prismatic joint.
    pub(crate) values: [f64; 4],
    /// Which of them the file states (`<dynamics>`, `<loop:drive>`).
    pub(crate) stated: [bool; 4],
    /// The line of the `<loop:drive>` that states the armature or offset.
    pub(crate) line: u32,
}

/// The drive terms' parameter kinds, in [`DriveDesc::values`] order.
pub(crate) const DRIVE_KINDS: [&str; 4] = ["viscous", "coulomb", "armature", "offset"];
/// The index of the offset in [`DRIVE_KINDS`]: the one term only an actuated joint has.
pub(crate) const OFFSET: usize = 3;

/// The tree the joints make, link by link: for the loop formats' reader and writer, which
/// relate the joints on the paths between two links.
pub(crate) struct LinkTree<'a> {
    joints: &'a [JointDesc],
    /// The joint above each link (`None` for the root).
    parent_joint: Vec<Option<usize>>,
}

impl<'a> LinkTree<'a> {
    pub(crate) fn new(links: usize, joints: &'a [JointDesc]) -> Self {
        let mut parent_joint = vec![None; links];
        for (k, j) in joints.iter().enumerate() {
            parent_joint[j.child] = Some(k);
        }
        LinkTree {
            joints,
            parent_joint,
        }
    }

    /// `link` and its ancestors, up to the root.
    pub(crate) fn ancestors(&self, mut link: usize) -> Vec<usize> {
        let mut a = vec![link];
        while let Some(k) = self.parent_joint[link] {
            link = self.joints[k].parent;
            a.push(link);
        }
        a
    }

    /// The nearest common ancestor of links `a` and `b`.
    pub(crate) fn common_ancestor(&self, a: usize, b: usize) -> usize {
        let up = self.ancestors(a);
        *self
            .ancestors(b)
            .iter()
            .find(|l| up.contains(l))
            .expect("a tree's links share the root")
    }

    /// The moving joints from `link` up to its ancestor `stop` (exclusive), nearest first.
    pub(crate) fn path(&self, mut link: usize, stop: usize) -> Vec<usize> {
        let mut js = Vec::new();
        while link != stop {
            let Some(k) = self.parent_joint[link] else {
                break;
            };
            if self.joints[k].kind != JointType::Fixed {
                js.push(k);
            }
            link = self.joints[k].parent;
        }
        js
    }
}

/// The robot as the file states it: links and joints in file order, plus the loop annotation.
#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    pub(crate) name: String,
    /// Where the text came from, for error messages ("robot_description" for topic text).
    pub(crate) source: String,
    pub(crate) links: Vec<LinkDesc>,
    pub(crate) joints: Vec<JointDesc>,
    pub(crate) annotation: Annotation,
    /// What loads but no rigid body has (see [`Description::warnings`]).
    pub(crate) warnings: Vec<ModelWarning>,
    pub(crate) format: Format,
}

/// The robot description formats loopdyn reads, told apart by their content.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Format {
    /// URDF, closed chains in loopdyn's annotation (docs/loop-annotation.md).
    #[serde(rename = "urdf")]
    Urdf,
    /// URDF+ (Chignoli et al. 2024): `<loop>`, `<coupling>`, `independent` joints.
    #[serde(rename = "urdf+")]
    UrdfPlus,
    /// MuJoCo's MJCF: closed chains as `<equality>` constraints.
    #[serde(rename = "mjcf")]
    Mjcf,
    /// SDFormat: a model whose joints may form loops (cut where loopdyn chooses).
    #[serde(rename = "sdf")]
    Sdf,
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Format::Urdf => "URDF",
            Format::UrdfPlus => "URDF+",
            Format::Mjcf => "MJCF",
            Format::Sdf => "SDF",
        })
    }
}

impl Description {
    /// Reads a URDF file with its loop annotation.
    pub fn from_file(path: &std::path::Path) -> Result<Description, ModelError> {
        Self::from_file_with(path, &ReadOptions::default())
    }

    /// Reads a robot description file, with the choices an SDF model leaves open.
    pub fn from_file_with(
        path: &std::path::Path,
        options: &ReadOptions,
    ) -> Result<Description, ModelError> {
        let unreadable = |why: String| ModelError {
            source: path.display().to_string(),
            line: None,
            message: why,
        };
        // Only a regular file of bounded size: a FIFO or a device would block or never end.
        let meta = std::fs::metadata(path).map_err(|e| ModelError::unreadable(path, &e))?;
        if !meta.is_file() {
            return Err(unreadable(
                "not a regular file (a robot description is read whole)".into(),
            ));
        }
        if meta.len() > MAX_SIZE {
            return Err(unreadable(format!(
                "{} bytes: larger than the {MAX_SIZE} a robot description may have",
                meta.len()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::unreadable(path, &e))?;
        Self::from_str_with(&text, &path.display().to_string(), options)
    }

    /// Reads URDF text; `source` names it in errors (a file name, `robot_description (topic)`).
    pub fn from_str(text: &str, source: &str) -> Result<Description, ModelError> {
        Self::from_str_with(text, source, &ReadOptions::default())
    }

    /// Reads a robot description, with the choices an SDF model leaves open (`options`).
    pub fn from_str_with(
        text: &str,
        source: &str,
        options: &ReadOptions,
    ) -> Result<Description, ModelError> {
        let err = |line: u32, msg: String| ModelError::at(source, line, msg);
        if text.len() as u64 > MAX_SIZE {
            return Err(err(
                1,
                format!(
                    "{} bytes: larger than the {MAX_SIZE} a robot description may have",
                    text.len()
                ),
            ));
        }
        let doc = roxmltree::Document::parse(text).map_err(|e| {
            let p = e.pos();
            ModelError::at(
                source,
                p.row,
                format!("malformed XML (column {}): {e}", p.col),
            )
        })?;
        let lines = Lines::new(text);
        let root = doc.root_element();
        if sdf::is_sdf(root) {
            return sdf::parse(&doc, &lines, source, options);
        }
        if !options.is_default() {
            return Err(err(
                lines.of(root),
                "the reading options (--fixed-base, --cut, --lock, --actuated; the node's fixed_base, cut_joints, locked_joints, actuated_joints) choose how an SDF model is read; this file is not SDF".into(),
            ));
        }
        if mjcf::is_mjcf(root) {
            return mjcf::parse(&doc, &lines, source);
        }
        let robot = read_robot(&doc, &lines, source)?;
        // In the order of `robot`'s links and joints.
        let link_nodes: Vec<_> = root.children().filter(|n| is(n, "link")).collect();
        let joint_nodes: Vec<_> = root.children().filter(|n| is(n, "joint")).collect();

        let mut links = Vec::new();
        let mut warnings = Vec::new();
        let mut link_index: HashMap<String, usize> = HashMap::new();
        for (node, parsed) in link_nodes.iter().zip(&robot.links) {
            let name = node
                .attribute("name")
                .ok_or_else(|| err(lines.of(*node), "a <link> has no name".into()))?;
            let line = lines.of(*node);
            if link_index.insert(name.to_string(), links.len()).is_some() {
                return Err(err(line, format!("link '{name}' is defined twice")));
            }
            let inertial = match node.children().find(|n| is(n, "inertial")) {
                None => None,
                Some(inode) => {
                    let l = lines.of(inode);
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
                    let suspect = check_inertial(&d)
                        .map_err(|why| err(l, format!("link '{name}': {why}")))?;
                    if let Some(why) = suspect {
                        warnings.push(ModelWarning {
                            source: source.to_string(),
                            line: l,
                            message: format!("link '{name}': {why}"),
                        });
                    }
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
        let mut joint_names: std::collections::HashSet<&str> = Default::default();
        let mut parent_of: HashMap<usize, usize> = HashMap::new();
        for (node, j) in joint_nodes.iter().zip(&robot.joints) {
            let line = lines.of(*node);
            let name = node
                .attribute("name")
                .ok_or_else(|| err(line, "a <joint> has no name".into()))?;
            if !joint_names.insert(name) {
                return Err(err(line, format!("joint '{name}' is defined twice")));
            }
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
            if xyz.iter().any(|v| v.abs() > MAX_LENGTH) || rpy.iter().any(|v| v.abs() > MAX_RPY) {
                return Err(err(
                    line,
                    format!(
                        "joint '{name}' has an <origin> xyz=\"{} {} {}\" rpy=\"{} {} {}\" beyond ±{MAX_LENGTH:e} m or ±{MAX_RPY:e} rad",
                        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
                    ),
                ));
            }
            let mut drive = DriveDesc::default();
            if let (Some(dy), Some(dnode)) =
                (&j.dynamics, node.children().find(|n| is(n, "dynamics")))
            {
                for (k, attr, v) in [(0, "damping", dy.damping), (1, "friction", dy.friction)] {
                    // A fixed joint never moves: URDF tools ignore its <dynamics>, and so does loopdyn.
                    if dnode.attribute(attr).is_none() || kind == JointType::Fixed {
                        continue;
                    }
                    check_drive_value(DRIVE_KINDS[k], v).map_err(|why| {
                        err(
                            lines.of(dnode),
                            format!("joint '{name}': <dynamics {attr}>: {why}"),
                        )
                    })?;
                    drive.values[k] = v;
                    drive.stated[k] = true;
                }
            }
            let limit = match node.children().find(|n| is(n, "limit")) {
                Some(l) if kind != JointType::Fixed => {
                    // Checked as numbers above (NUMBERS).
                    let value = |a: &str| {
                        l.attribute(a)
                            .and_then(|v| v.trim().parse::<f64>().ok())
                            .filter(|v| v.is_finite())
                    };
                    let continuous = j.joint_type == urdf_rs::JointType::Continuous;
                    LimitDesc {
                        // A bound not stated is 0, as URDF defines it; neither stated: none.
                        position: match (value("lower"), value("upper")) {
                            _ if continuous => None,
                            (None, None) => None,
                            (lo, hi) => Some((lo.unwrap_or(0.0), hi.unwrap_or(0.0))),
                        },
                        velocity: value("velocity").filter(|v| *v > 0.0),
                    }
                }
                _ => LimitDesc::default(),
            };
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
                drive,
                limit,
                line,
            });
        }

        let roots: Vec<&str> = (0..links.len())
            .filter(|i| !parent_of.contains_key(i))
            .map(|i| links[i].name.as_str())
            .collect();
        if links.is_empty() {
            return Err(err(lines.of(root), "the robot has no links".into()));
        }
        if roots.len() != 1 {
            return Err(err(
                lines.of(root),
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
        // One root does not make a tree: links on a cycle of their own are reached from no root.
        let root = (0..links.len())
            .find(|i| !parent_of.contains_key(i))
            .expect("one root");
        let mut reached = vec![false; links.len()];
        // (parent, child) sorted: each link's children found by bisection, not by a scan of
        // every joint (quadratic in a large tree).
        let mut edges: Vec<(usize, usize)> = joints.iter().map(|j| (j.parent, j.child)).collect();
        edges.sort_unstable();
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            reached[l] = true;
            let first = edges.partition_point(|&(p, _)| p < l);
            let children = edges[first..].iter().take_while(|&&(p, _)| p == l);
            stack.extend(children.map(|&(_, c)| c));
        }
        if let Some(l) = reached.iter().position(|r| !r) {
            let cycle: Vec<&str> = (0..links.len())
                .filter(|&k| !reached[k])
                .map(|k| links[k].name.as_str())
                .collect();
            return Err(err(
                joints[parent_of[&l]].line,
                format!(
                    "links {} form a cycle apart from the root '{}' (close a loop with <loop:loop_joint>, not a second parent)",
                    cycle.join(", "),
                    links[root].name
                ),
            ));
        }
        let mut annotation = annotation::parse(&doc, &lines, source)?;
        apply_drives(&annotation, &mut joints, source)?;
        let format = if urdfplus::is_urdf_plus(doc.root_element()) {
            // URDF+ says what the annotation would; the additions allowed are a reference and drives.
            let a = &annotation;
            if let Some(line) = a
                .loops
                .first()
                .map(|l| l.line)
                .or(a.couplings.first().map(|c| c.line))
                .or(a.actuated.as_ref().map(|a| a.1))
            {
                return Err(err(
                    line,
                    "the file is URDF+ (it has <loop>, <coupling> or independent=\"...\") and also loopdyn's loop annotation: describe the loops in one of the two (<loop:reference> and <loop:drive> may go with either)".into(),
                ));
            }
            let reference = std::mem::take(&mut annotation.reference);
            let drives = std::mem::take(&mut annotation.drives);
            annotation = urdfplus::parse(&doc, &lines, source, &links, &joints, &mut warnings)?;
            annotation.reference = reference;
            annotation.drives = drives;
            Format::UrdfPlus
        } else {
            Format::Urdf
        };
        Ok(Description {
            name: robot.name,
            source: source.to_string(),
            links,
            joints,
            annotation,
            warnings,
            format,
        })
    }

    /// The format the file was read as.
    pub fn format(&self) -> Format {
        self.format
    }

    /// What the file states that loads but is physically suspect, with file and line: a link
    /// whose principal moments break the triangle inequality (I₁ + I₂ ≥ I₃; no rigid body has
    /// them, but the inertia is positive semi-definite as any other accepted one, so the
    /// dynamics are computed as given, as GRBDA and Pinocchio do; identified or hand-written
    /// values often look so), and a URDF+ coupling that marks none of its joints dependent.
    pub fn warnings(&self) -> &[ModelWarning] {
        &self.warnings
    }

    /// The robot's name (`<robot name>`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the text came from, as errors name it.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Every link's inertial and every joint's drive terms checked again (as when they were
    /// read): for a description whose values were changed after reading (`ParamId::with_value`).
    #[cfg(feature = "cli")]
    pub(crate) fn check_values(&self) -> Result<(), ModelError> {
        for link in &self.links {
            if let Some(i) = &link.inertial {
                check_inertial(i).map_err(|why| {
                    ModelError::at(
                        &self.source,
                        link.line,
                        format!("link '{}': {why}", link.name),
                    )
                })?;
            }
        }
        for j in &self.joints {
            for (kind, v) in DRIVE_KINDS.iter().zip(j.drive.values) {
                check_drive_value(kind, v).map_err(|why| {
                    ModelError::at(&self.source, j.line, format!("joint '{}': {why}", j.name))
                })?;
            }
        }
        Ok(())
    }

    pub(crate) fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub(crate) fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}

/// The links, joints and materials as urdf-rs's types, once the document has passed the checks
/// that need no values: its depth, its root, every number written as one.
pub(super) fn read_robot(
    doc: &roxmltree::Document,
    lines: &Lines,
    source: &str,
) -> Result<urdf_rs::Robot, ModelError> {
    let err = |line: u32, msg: String| ModelError::at(source, line, msg);
    let root = doc.root_element();
    if let Some(deep) = root
        .descendants()
        .find(|n| n.is_element() && n.ancestors().count() > MAX_DEPTH)
    {
        return Err(err(
            lines.of(deep),
            format!(
                "<{}> is nested deeper than {MAX_DEPTH} elements: no robot description is",
                deep.tag_name().name()
            ),
        ));
    }
    if root.tag_name().name() != "robot" || root.tag_name().namespace().is_some() {
        return Err(err(
            lines.of(root),
            format!(
                "the root element is <{}>, not <robot>: not a robot description loopdyn reads (it reads URDF with the loop annotation, URDF+, MJCF and SDF)",
                root.tag_name().name()
            ),
        ));
    }
    // Only un-prefixed elements are URDF (elements.rs).
    let urdf = |n: &roxmltree::Node| ["link", "joint", "material"].iter().any(|t| is(n, t));
    for node in root.children().filter(urdf) {
        check_values(lines, node).map_err(|(line, msg)| err(line, msg))?;
    }
    Elements::new(root, lines, source).robot(root)
}

/// The line of every node of one document, from its newlines' offsets found once (roxmltree's
/// own `text_pos_at` scans the text from its start at every call: quadratic in a file's size).
pub(crate) struct Lines(Vec<usize>);

impl Lines {
    pub(crate) fn new(text: &str) -> Lines {
        Lines(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        )
    }

    /// The 1-based line where `node` starts.
    pub(crate) fn of(&self, node: roxmltree::Node) -> u32 {
        let at = node.range().start;
        (self.0.partition_point(|&newline| newline < at) + 1) as u32
    }
}

/// The attributes urdf-rs parses as numbers in every URDF version (`elements.rs` checks those
/// of 1.1 and 1.2), checked wherever they are in a link or joint: element, attribute, how many
/// numbers.
const NUMBERS: [(&str, &str, usize); 32] = [
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("axis", "xyz", 3),
    ("mass", "value", 1),
    ("inertia", "ixx", 1),
    ("inertia", "ixy", 1),
    ("inertia", "ixz", 1),
    ("inertia", "iyy", 1),
    ("inertia", "iyz", 1),
    ("inertia", "izz", 1),
    ("limit", "lower", 1),
    ("limit", "upper", 1),
    ("limit", "effort", 1),
    ("limit", "velocity", 1),
    ("dynamics", "damping", 1),
    ("dynamics", "friction", 1),
    ("mimic", "multiplier", 1),
    ("mimic", "offset", 1),
    ("box", "size", 3),
    ("cylinder", "radius", 1),
    ("cylinder", "length", 1),
    ("capsule", "radius", 1),
    ("capsule", "length", 1),
    ("sphere", "radius", 1),
    ("mesh", "scale", 3),
    ("color", "rgba", 4),
    ("calibration", "rising", 1),
    ("calibration", "falling", 1),
    ("safety_controller", "soft_lower_limit", 1),
    ("safety_controller", "soft_upper_limit", 1),
    ("safety_controller", "k_position", 1),
    ("safety_controller", "k_velocity", 1),
];

/// Attributes a `<link>`, `<joint>` or `<material>` (and what is inside it) must have, or must
/// have right.
fn check_values(lines: &Lines, top: roxmltree::Node) -> Result<(), (u32, String)> {
    let what = format!(
        "{} '{}'",
        top.tag_name().name(),
        top.attribute("name").unwrap_or("?")
    );
    let is_joint = top.tag_name().name() == "joint";
    for node in top.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        let line = lines.of(node);
        let required = |attr: &str| {
            node.attribute(attr)
                .map(|_| ())
                .ok_or_else(|| (line, format!("{what}: <{tag}> has no '{attr}' attribute")))
        };
        if node.tag_name().namespace().is_some() {
            continue;
        }
        match tag {
            "link" | "joint" if node == top => required("name")?,
            "parent" | "child" if is_joint => required("link")?,
            "mimic" => required("joint")?,
            _ => {}
        }
        if node == top && is_joint {
            required("type")?;
        }
        // Elements that urdf-rs takes once per parent, refusing a second (`elements.rs` reads
        // the first).
        let once: &[&str] = match tag {
            "joint" => &[
                "origin",
                "axis",
                "parent",
                "child",
                "limit",
                "dynamics",
                "mimic",
                "calibration",
                "safety_controller",
            ],
            "inertial" => &["origin", "mass", "inertia"],
            "link" => &["inertial"],
            "visual" | "collision" => &["origin", "geometry", "material"],
            "material" => &["color", "texture"],
            _ => &[],
        };
        for t in once {
            let mut same = node
                .children()
                .filter(|c| c.is_element() && c.tag_name().name() == *t)
                .filter(|c| c.tag_name().namespace().is_none());
            if let (Some(_), Some(second)) = (same.next(), same.next()) {
                return Err((
                    lines.of(second),
                    format!("{what}: <{tag}> has a second <{t}>"),
                ));
            }
        }
        for (_, attr, count) in NUMBERS.iter().filter(|(t, _, _)| *t == tag) {
            let Some(text) = node.attribute(*attr) else {
                continue;
            };
            let mut words = text.split_whitespace();
            let numbers = (&mut words)
                .take(*count)
                .filter(|v| v.parse::<f64>().is_ok())
                .count();
            if numbers != *count || words.next().is_some() {
                let want = if *count == 1 {
                    "a number".to_string()
                } else {
                    format!("{count} numbers")
                };
                return Err((
                    line,
                    format!("{what}: <{tag} {attr}=\"{text}\"> must be {want}"),
                ));
            }
        }
    }
    Ok(())
}

/// `<loop:drive>`'s armature and offset onto the joints they name.
fn apply_drives(
    annotation: &Annotation,
    joints: &mut [JointDesc],
    source: &str,
) -> Result<(), ModelError> {
    for d in &annotation.drives {
        let err = |msg: String| ModelError::at(source, d.line, msg);
        let j = joints
            .iter_mut()
            .find(|j| j.name == d.joint)
            .ok_or_else(|| {
                let cut = annotation.loops.iter().any(|l| l.name == d.joint);
                err(if cut {
                    format!(
                        "<loop:drive>: '{}' is a loop joint, which has no drive terms (the cut carries no torque of its own)",
                        d.joint
                    )
                } else {
                    format!("<loop:drive>: '{}' is not a joint of the URDF", d.joint)
                })
            })?;
        if j.kind == JointType::Fixed {
            return Err(err(format!(
                "<loop:drive>: joint '{}' is fixed; only a moving joint has drive terms",
                d.joint
            )));
        }
        if j.drive.line != 0 {
            return Err(err(format!(
                "<loop:drive>: joint '{}' has a second <loop:drive> (the first is on line {})",
                d.joint, j.drive.line
            )));
        }
        for (k, v) in [(2, d.armature), (OFFSET, d.offset)] {
            if let Some(v) = v {
                check_drive_value(DRIVE_KINDS[k], v)
                    .map_err(|why| err(format!("<loop:drive> of '{}': {why}", d.joint)))?;
                j.drive.values[k] = v;
                j.drive.stated[k] = true;
            }
        }
        j.drive.line = d.line;
    }
    Ok(())
}

/// A drive term's value: finite and bounded; friction and armature not negative (the offset
/// has either sign).
pub(crate) fn check_drive_value(kind: &str, v: f64) -> Result<(), String> {
    if !v.is_finite() || v.abs() > MAX_DRIVE {
        return Err(format!(
            "{kind} {v:e} is not a finite number within ±{MAX_DRIVE:e}"
        ));
    }
    if kind != DRIVE_KINDS[OFFSET] && v < 0.0 {
        return Err(format!(
            "{kind} {v} is negative (no drive has negative {kind})"
        ));
    }
    Ok(())
}

/// A negative mass or an inertia that is not positive semi-definite is an error; principal
/// moments no rigid body has (the triangle inequality broken) are `Ok(Some(why))`.
pub(crate) fn check_inertial(d: &InertialDesc) -> Result<Option<String>, String> {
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
    if d.mass > MAX_MASS {
        return Err(format!("mass {} kg beyond {MAX_MASS:e} kg", d.mass));
    }
    if d.xyz.iter().any(|v| v.abs() > MAX_LENGTH) || d.rpy.iter().any(|v| v.abs() > MAX_RPY) {
        return Err(format!(
            "<origin> xyz=\"{} {} {}\" rpy=\"{} {} {}\" beyond ±{MAX_LENGTH:e} m or ±{MAX_RPY:e} rad",
            d.xyz[0], d.xyz[1], d.xyz[2], d.rpy[0], d.rpy[1], d.rpy[2]
        ));
    }
    if d.inertia.iter().any(|v| v.abs() > MAX_INERTIA) {
        return Err(format!(
            "an inertia entry beyond ±{MAX_INERTIA:e} kg m² ({:?})",
            d.inertia
        ));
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
        return Ok(Some(format!(
            "the principal moments {:.4e}, {:.4e}, {:.4e} violate the triangle inequality (no rigid body has them); loaded as given",
            s[0], s[1], s[2]
        )));
    }
    Ok(None)
}
