//! SDFormat (1.4–1.11) → the same [`Description`] a URDF gives. An SDF `<model>` is a graph:
//! its joints may close loops. loopdyn makes the spanning tree from the base and cuts the rest:
//!
//! - **Poses**: every link, joint and `<frame>` pose is resolved to the model frame (its
//!   `relative_to`, or 1.5–1.7's `frame`; defaults: a link's is the model's, a joint's its child
//!   link's, a frame's its `attached_to`), as the SDF places the model with every joint at 0.
//!   loopdyn's link frame is its tree joint's frame (URDF's convention); inertials and loop
//!   frames are moved into it.
//! - **Base**: a joint from `world` fixes the model (or drives it from the world). A model
//!   without one floats: refused, or fixed at its canonical link (`canonical_link`, else the first
//!   link) with `fixed_base`.
//! - **Cuts**: the tree takes the joints in this order and cuts each one that would close a
//!   loop: fixed, actuated, revolute/prismatic, universal, ball; the file's order within each.
//!   So unactuated joints are cut first, ball joints before all. `cut` names joints to cut
//!   instead. A cut revolute, prismatic, ball or fixed joint is a loop joint of that type.
//! - **Joints in the tree**: revolute, continuous, prismatic, fixed; a universal joint is two
//!   revolute joints through a massless link (`JOINT__1`), a ball joint three (about the joint
//!   frame's x, y, z through `JOINT__1`, `JOINT__2`: singular where the second is at ±π/2, so the
//!   reference, all joints at 0, is far from it). A tree joint met from its child's side is
//!   reversed: its axis negated, so q means the same.
//! - **Actuated joints**: `actuated` (command line) or `<loop:actuated joints>` in the model,
//!   else the `<joint_name>`s of the model's gz-sim joint controller plugins;
//!   with no loop every joint is. `lock` makes joints fixed at 0 (e.g. springs);
//!   `<loop:lock joint>`, `<loop:cut joint>` and `<loop:fixed_base/>` say the same in the file.
//! - Defaults as SDFormat's: an `<inertial>` without `<mass>` is 1 kg, without `<inertia>` the
//!   unit inertia; a link without `<inertial>` gets both (with a warning); axis `0 0 1`.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::annotation::{Annotation, LoopFrame, LoopJointDesc, LoopKind, NAMESPACE};
use super::mjcf::xyz_rpy;
use super::urdf::{
    DRIVE_KINDS, Description, DriveDesc, Format, InertialDesc, JointDesc, JointType, LimitDesc,
    Lines, LinkDesc, check_drive_value, check_inertial,
};
use super::{MAX_LENGTH, ModelError, ModelWarning};

type Pose = Isometry3<f64>;
type Res<T> = Result<T, ModelError>;

/// How to read a description where the file leaves a choice (SDF's graph of joints).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// Fix a floating model at its canonical link.
    pub fixed_base: bool,
    /// Joints to cut (loop joints), whatever the automatic rule would choose.
    pub cut: Vec<String>,
    /// Joints held fixed at 0.
    pub lock: Vec<String>,
    /// The actuated joints.
    pub actuated: Option<Vec<String>>,
}

impl ReadOptions {
    pub(crate) fn is_default(&self) -> bool {
        *self == ReadOptions::default()
    }
}

pub(crate) fn is_sdf(root: roxmltree::Node) -> bool {
    root.tag_name().name() == "sdf" && root.tag_name().namespace().is_none()
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Universal,
    Ball,
}

struct SdfJoint<'a, 'i> {
    node: roxmltree::Node<'a, 'i>,
    name: String,
    kind: Kind,
    /// Link indices (0 is the world).
    parent: usize,
    child: usize,
    /// Unit axes in the joint frame (the second for a universal joint).
    axes: Vec<Vector3<f64>>,
    limit: LimitDesc,
    drive: DriveDesc,
}

fn is(n: &roxmltree::Node, tag: &str) -> bool {
    n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace().is_none()
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| is(c, tag))
}

struct Reader<'s> {
    source: &'s str,
    lines: &'s Lines,
}

impl Reader<'_> {
    fn err(&self, n: roxmltree::Node, msg: String) -> ModelError {
        ModelError::at(self.source, self.lines.of(n), msg)
    }

    fn numbers(&self, n: roxmltree::Node, what: &str) -> Res<Vec<f64>> {
        n.text()
            .unwrap_or("")
            .split_whitespace()
            .map(|s| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && v.abs() <= 1e16)
                    .ok_or_else(|| self.err(n, format!("{what}: '{s}' is not a finite number")))
            })
            .collect()
    }

    fn number(&self, parent: roxmltree::Node, tag: &str) -> Res<Option<f64>> {
        match child(parent, tag) {
            None => Ok(None),
            Some(n) => {
                let v = self.numbers(n, &format!("<{tag}>"))?;
                if v.len() != 1 {
                    return Err(self.err(n, format!("<{tag}> must be one number")));
                }
                Ok(Some(v[0]))
            }
        }
    }

    /// A `<pose>` element's transform and the frame it is relative to (`None`: the default).
    fn pose(&self, n: roxmltree::Node) -> Res<(Pose, Option<String>)> {
        let Some(p) = child(n, "pose") else {
            return Ok((Pose::identity(), None));
        };
        let v = self.numbers(p, "<pose>")?;
        let degrees = p.attribute("degrees") == Some("true");
        let a = |x: f64| if degrees { x.to_radians() } else { x };
        let rotation = match (
            p.attribute("rotation_format").unwrap_or("euler_rpy"),
            v.len(),
        ) {
            ("euler_rpy", 6) | ("euler_rpy", 0) if v.is_empty() => UnitQuaternion::identity(),
            ("euler_rpy", 6) => UnitQuaternion::from_euler_angles(a(v[3]), a(v[4]), a(v[5])),
            ("quat_xyzw", 7) => {
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]))
            }
            (f, k) => {
                return Err(self.err(
                    p,
                    format!("<pose> has {k} numbers: x y z roll pitch yaw (or x y z and a quaternion with rotation_format=\"quat_xyzw\"; rotation_format '{f}')"),
                ));
            }
        };
        if v.iter().take(3).any(|x| x.abs() > MAX_LENGTH) {
            return Err(self.err(p, format!("<pose> beyond ±{MAX_LENGTH:e} m")));
        }
        let t = if v.len() >= 3 {
            Translation3::new(v[0], v[1], v[2])
        } else {
            Translation3::identity()
        };
        let relative = p
            .attribute("relative_to")
            .or(p.attribute("frame"))
            .filter(|f| !f.is_empty())
            .map(str::to_string);
        Ok((Pose::from_parts(t, rotation), relative))
    }
}

/// The model's frames: name → (pose relative to, default frame, element).
struct Frames<'a, 'i> {
    own: HashMap<String, (Pose, String, roxmltree::Node<'a, 'i>)>,
    resolved: HashMap<String, Pose>,
}

impl Frames<'_, '_> {
    /// Pose of frame `name` in the model frame.
    fn resolve(&mut self, r: &Reader, name: &str, at: roxmltree::Node) -> Res<Pose> {
        let mut chain = Vec::new();
        let mut cur = name.to_string();
        let mut pose = Pose::identity();
        loop {
            if cur == "__model__" || cur == "world" || cur.is_empty() {
                break;
            }
            if let Some(p) = self.resolved.get(&cur) {
                pose = *p * pose;
                break;
            }
            let Some((p, rel, _)) = self.own.get(&cur) else {
                return Err(r.err(
                    at,
                    format!("frame '{cur}' is not a link, joint or frame of the model"),
                ));
            };
            if chain.contains(&cur) {
                return Err(r.err(
                    at,
                    format!(
                        "the poses of {} are relative to each other in a cycle",
                        chain.join(", ")
                    ),
                ));
            }
            chain.push(cur.clone());
            pose = *p * pose;
            cur = rel.clone();
        }
        self.resolved.insert(name.to_string(), pose);
        Ok(pose)
    }
}

/// A gz-sim (or Ignition Gazebo) system that drives the joints its `<joint_name>`s name: a
/// joint controller, position controller, trajectory controller or applied joint force.
fn is_joint_controller(plugin: &roxmltree::Node) -> bool {
    let system = plugin.attribute("name").unwrap_or("");
    let system = system.rsplit("::").next().unwrap_or(system);
    matches!(
        system,
        "JointController"
            | "JointPositionController"
            | "JointTrajectoryController"
            | "ApplyJointForce"
    )
}

pub(crate) fn parse(
    doc: &roxmltree::Document,
    lines: &Lines,
    source: &str,
    options: &ReadOptions,
) -> Res<Description> {
    let r = Reader { source, lines };
    let root = doc.root_element();
    let models: Vec<_> = root.children().filter(|c| is(c, "model")).collect();
    if let Some(w) = child(root, "world") {
        return Err(r.err(
            w,
            "an SDF <world>: give loopdyn the robot's <model> file".into(),
        ));
    }
    let [model] = models.as_slice() else {
        return Err(r.err(
            root,
            format!(
                "an SDF file with {} <model> elements: loopdyn reads one",
                models.len()
            ),
        ));
    };
    let model = *model;
    let mut options = options.clone();
    let mut actuated_line = lines.of(model);
    for n in model
        .children()
        .filter(|c| c.is_element() && c.tag_name().namespace() == Some(NAMESPACE))
    {
        let attr = |a: &str| {
            n.attribute(a)
                .ok_or_else(|| r.err(n, format!("<loop:{}> has no '{a}'", n.tag_name().name())))
        };
        match n.tag_name().name() {
            "actuated" => {
                actuated_line = lines.of(n);
                options.actuated.get_or_insert_with(|| attr("joints").map(|v| v.split_whitespace().map(str::to_string).collect()).unwrap_or_default());
            }
            "cut" => options.cut.push(attr("joint")?.to_string()),
            "lock" => options.lock.push(attr("joint")?.to_string()),
            "fixed_base" => options.fixed_base = true,
            other => return Err(r.err(n, format!("unknown annotation element <loop:{other}> in an SDF model (known: actuated, cut, lock, fixed_base)"))),
        }
    }
    if options.actuated.is_none() {
        // The joints a Gazebo controller plugin drives, when neither the command line nor the
        // model's annotation says.
        let driven: Vec<_> = model
            .children()
            .filter(|c| is(c, "plugin") && is_joint_controller(c))
            .flat_map(|p| p.children().filter(|c| is(c, "joint_name")))
            .collect();
        if let Some(first) = driven.first() {
            actuated_line = lines.of(first.parent().unwrap_or(*first));
            let mut names: Vec<String> = Vec::new();
            for n in &driven {
                let name = n.text().unwrap_or("").trim().to_string();
                if name.is_empty() {
                    return Err(r.err(*n, "an empty <joint_name> in a controller plugin".into()));
                }
                if !names.contains(&name) {
                    names.push(name);
                }
            }
            options.actuated = Some(names);
        }
    }
    if let Some(n) = model
        .children()
        .find(|c| is(c, "model") || is(c, "include"))
    {
        return Err(r.err(
            n,
            format!(
                "<{}> inside the model: loopdyn reads one flat model",
                n.tag_name().name()
            ),
        ));
    }

    let link_nodes: Vec<_> = model.children().filter(|c| is(c, "link")).collect();
    let joint_nodes: Vec<_> = model.children().filter(|c| is(c, "joint")).collect();
    let mut frames = Frames {
        own: HashMap::new(),
        resolved: HashMap::new(),
    };
    let mut link_index: HashMap<String, usize> = HashMap::new();
    let name_of = |n: roxmltree::Node| {
        n.attribute("name")
            .map(str::to_string)
            .ok_or_else(|| r.err(n, format!("a <{}> has no name", n.tag_name().name())))
    };
    for (k, n) in link_nodes.iter().enumerate() {
        let name = name_of(*n)?;
        let (p, rel) = r.pose(*n)?;
        if frames
            .own
            .insert(name.clone(), (p, rel.unwrap_or_default(), *n))
            .is_some()
            || name == "world"
        {
            return Err(r.err(
                *n,
                format!("'{name}' names two frames of the model (or the world)"),
            ));
        }
        link_index.insert(name, k + 1);
    }
    let mut joint_child = Vec::new();
    for n in &joint_nodes {
        let name = name_of(*n)?;
        let c = child(*n, "child")
            .and_then(|c| c.text())
            .map(str::trim)
            .unwrap_or("")
            .to_string();
        let (p, rel) = r.pose(*n)?;
        if frames
            .own
            .insert(name.clone(), (p, rel.unwrap_or(c.clone()), *n))
            .is_some()
        {
            return Err(r.err(*n, format!("'{name}' names two frames of the model")));
        }
        joint_child.push(c);
    }
    for n in model.children().filter(|c| is(c, "frame")) {
        let name = name_of(n)?;
        let (p, rel) = r.pose(n)?;
        let attached = n.attribute("attached_to").unwrap_or("").to_string();
        if frames
            .own
            .insert(name.clone(), (p, rel.unwrap_or(attached), n))
            .is_some()
        {
            return Err(r.err(n, format!("'{name}' names two frames of the model")));
        }
    }

    // Links: the world first.
    let mut links = vec![LinkDesc {
        name: "world".into(),
        inertial: None,
        line: lines.of(model),
    }];
    let mut world_pose = vec![Pose::identity()];
    let mut inertial_pose = vec![None];
    let mut warnings = Vec::new();
    for n in &link_nodes {
        let name = name_of(*n)?;
        let pose = frames.resolve(&r, &name, *n)?;
        let (inertial, at) = match child(*n, "inertial") {
            None => {
                warnings.push(ModelWarning {
                    source: source.into(),
                    line: lines.of(*n),
                    message: format!("link '{name}' has no <inertial>: SDFormat's default (1 kg, unit inertia) is used"),
                });
                (default_inertial(), pose)
            }
            Some(i) => {
                let (p, rel) = r.pose(i)?;
                let base = match rel {
                    None => pose,
                    Some(f) => frames.resolve(&r, &f, i)?,
                };
                let mass = r.number(i, "mass")?.unwrap_or(1.0);
                let mut d = default_inertial();
                d.mass = mass;
                if let Some(t) = child(i, "inertia") {
                    let get = |tag: &str, dflt: f64| r.number(t, tag).map(|v| v.unwrap_or(dflt));
                    d.inertia = [
                        get("ixx", 1.0)?,
                        get("ixy", 0.0)?,
                        get("ixz", 0.0)?,
                        get("iyy", 1.0)?,
                        get("iyz", 0.0)?,
                        get("izz", 1.0)?,
                    ];
                }
                if let Some(why) =
                    check_inertial(&d).map_err(|why| r.err(i, format!("link '{name}': {why}")))?
                {
                    warnings.push(ModelWarning {
                        source: source.into(),
                        line: lines.of(i),
                        message: format!("link '{name}': {why}"),
                    });
                }
                (d, base * p)
            }
        };
        links.push(LinkDesc {
            name,
            inertial: Some(inertial),
            line: lines.of(*n),
        });
        world_pose.push(pose);
        inertial_pose.push(Some(at));
    }

    // Joints.
    let mut joints: Vec<SdfJoint> = Vec::new();
    for (k, n) in joint_nodes.iter().enumerate() {
        let name = name_of(*n)?;
        let find = |role: &str, l: &str| -> Res<usize> {
            if l == "world" {
                return Ok(0);
            }
            link_index.get(l).copied().ok_or_else(|| {
                r.err(
                    *n,
                    format!(
                        "joint '{name}' names {role} link '{l}', which is not a link of the model"
                    ),
                )
            })
        };
        let parent_name = child(*n, "parent")
            .and_then(|c| c.text())
            .map(str::trim)
            .unwrap_or("");
        let parent = find("parent", parent_name)?;
        let child_link = find("child", &joint_child[k])?;
        if parent == child_link {
            return Err(r.err(
                *n,
                format!(
                    "joint '{name}' connects link '{}' to itself",
                    links[parent].name
                ),
            ));
        }
        let ty = n.attribute("type").unwrap_or("");
        let mut kind = match ty {
            "revolute" => Kind::Revolute,
            "continuous" => Kind::Continuous,
            "prismatic" => Kind::Prismatic,
            "fixed" => Kind::Fixed,
            "universal" => Kind::Universal,
            "ball" => Kind::Ball,
            other => {
                return Err(r.err(*n, format!("joint '{name}' has type '{other}': loopdyn reads revolute, continuous, prismatic, fixed, universal and ball joints")));
            }
        };
        if options.lock.contains(&name) {
            kind = Kind::Fixed;
        }
        let joint_pose = frames.resolve(&r, &name, *n)?;
        let mut axes = Vec::new();
        let mut limit = LimitDesc::default();
        let mut drive = DriveDesc::default();
        for (k, tag) in ["axis", "axis2"].into_iter().enumerate() {
            let needed = match kind {
                Kind::Revolute | Kind::Continuous | Kind::Prismatic => k == 0,
                Kind::Universal => true,
                Kind::Fixed | Kind::Ball => false,
            };
            let Some(a) = child(*n, tag) else {
                if needed {
                    axes.push(Vector3::z());
                }
                continue;
            };
            let xyz = child(a, "xyz");
            let v = match xyz {
                Some(x) => r.numbers(x, "<axis><xyz>")?,
                None => vec![0.0, 0.0, 1.0],
            };
            if v.len() != 3 {
                return Err(r.err(
                    a,
                    format!("joint '{name}': <{tag}><xyz> must have three numbers"),
                ));
            }
            let mut axis = Vector3::new(v[0], v[1], v[2]);
            // Into the joint frame: from the frame it is expressed in.
            let frame = match (
                xyz.and_then(|x| x.attribute("expressed_in")),
                child(a, "use_parent_model_frame")
                    .and_then(|u| u.text())
                    .map(str::trim),
            ) {
                (Some(f), _) => Some(frames.resolve(&r, f, a)?),
                (None, Some("true") | Some("1")) => Some(Pose::identity()),
                _ => None,
            };
            if let Some(f) = frame {
                axis = joint_pose.rotation.inverse() * (f.rotation * axis);
            }
            let axis = axis
                .try_normalize(1e-12)
                .ok_or_else(|| r.err(a, format!("joint '{name}' has a zero axis")))?;
            if needed {
                axes.push(axis);
            }
            if k == 0 {
                if let Some(l) = child(a, "limit") {
                    let lo = r.number(l, "lower")?.filter(|v| v.abs() < 1e15);
                    let hi = r.number(l, "upper")?.filter(|v| v.abs() < 1e15);
                    limit.position = match (lo, hi) {
                        _ if kind == Kind::Continuous => None,
                        (Some(lo), Some(hi)) if lo <= hi => Some((lo, hi)),
                        _ => None,
                    };
                    limit.velocity = r.number(l, "velocity")?.filter(|v| *v > 0.0);
                }
                if let Some(d) = child(a, "dynamics") {
                    for (k, tag) in [(0, "damping"), (1, "friction")] {
                        if let Some(v) = r.number(d, tag)? {
                            check_drive_value(DRIVE_KINDS[k], v).map_err(|why| {
                                r.err(d, format!("joint '{name}': <{tag}>: {why}"))
                            })?;
                            drive.values[k] = v;
                            drive.stated[k] = true;
                        }
                    }
                }
            }
        }
        joints.push(SdfJoint {
            node: *n,
            name,
            kind,
            parent,
            child: child_link,
            axes,
            limit,
            drive,
        });
    }
    for j in options.cut.iter().chain(&options.lock) {
        if !joints.iter().any(|s| &s.name == j) {
            return Err(r.err(
                model,
                format!("joint '{j}' (to cut or lock) is not a joint of the model"),
            ));
        }
    }
    let actuated = options.actuated.clone();
    if let Some(a) = &actuated {
        for j in a {
            if !joints.iter().any(|s| &s.name == j) {
                return Err(ModelError::at(
                    source,
                    actuated_line,
                    format!("actuated joint '{j}' is not a joint of the model"),
                ));
            }
        }
    }

    // The base.
    let mut base_joint = None;
    if !joints.iter().any(|j| j.parent == 0 || j.child == 0) {
        if !options.fixed_base {
            return Err(r.err(model, "the model floats: no joint attaches it to the world (loopdyn models fixed-base robots; fix it at its canonical link with --fixed-base or <loop:fixed_base/>)".into()));
        }
        let canonical = model
            .attribute("canonical_link")
            .map(str::to_string)
            .or_else(|| links.get(1).map(|l| l.name.clone()));
        let Some(c) = canonical.and_then(|c| link_index.get(&c).copied()) else {
            return Err(r.err(model, "the model has no link to fix".into()));
        };
        base_joint = Some(c);
    }

    // The spanning tree: joints in order of preference, each cut if it would close a loop.
    let rank = |j: &SdfJoint| -> u8 {
        if options.cut.contains(&j.name) {
            return 9;
        }
        match j.kind {
            Kind::Fixed => 0,
            _ if actuated.as_ref().is_some_and(|a| a.contains(&j.name)) => 1,
            Kind::Revolute | Kind::Continuous | Kind::Prismatic => 2,
            Kind::Universal => 3,
            Kind::Ball => 4,
        }
    };
    let mut order: Vec<usize> = (0..joints.len()).collect();
    order.sort_by_key(|&k| rank(&joints[k]));
    let mut set: Vec<usize> = (0..links.len()).collect();
    fn find(set: &mut [usize], mut x: usize) -> usize {
        while set[x] != x {
            set[x] = set[set[x]];
            x = set[x];
        }
        x
    }
    if let Some(c) = base_joint {
        set[c] = 0;
    }
    let mut in_tree = vec![false; joints.len()];
    for &k in &order {
        let (a, b) = (
            find(&mut set, joints[k].parent),
            find(&mut set, joints[k].child),
        );
        if a != b && !options.cut.contains(&joints[k].name) {
            set[a] = b;
            in_tree[k] = true;
        }
    }
    if let Some(l) = (1..links.len()).find(|&l| find(&mut set, l) != find(&mut set, 0)) {
        return Err(ModelError::at(
            source,
            links[l].line,
            format!("link '{}' is not connected to the base", links[l].name),
        ));
    }

    // Orient the tree from the world: breadth first, each link's frame its joint's.
    let mut frame_of: Vec<Option<Pose>> = vec![None; links.len()];
    frame_of[0] = Some(Pose::identity());
    // (SDF joint, step) → joint: sorted at the end into the file's order (τ_c's order).
    let mut out_joints: Vec<((usize, usize), JointDesc)> = Vec::new();
    let mut queue = std::collections::VecDeque::from([0usize]);
    if let Some(c) = base_joint {
        frame_of[c] = Some(world_pose[c]);
        let (xyz, rpy) = xyz_rpy(&world_pose[c]);
        out_joints.push((
            (0, 0),
            JointDesc {
                name: format!("{}_fixed_base", links[c].name),
                kind: JointType::Fixed,
                parent: 0,
                child: c,
                xyz,
                rpy,
                axis: [1.0, 0.0, 0.0],
                mimic: None,
                drive: DriveDesc::default(),
                limit: LimitDesc::default(),
                line: lines.of(model),
            },
        ));
        queue.push_back(c);
    }
    let mut seen = vec![false; joints.len()];
    while let Some(l) = queue.pop_front() {
        for k in 0..joints.len() {
            let j = &joints[k];
            if !in_tree[k] || seen[k] || (j.parent != l && j.child != l) {
                continue;
            }
            seen[k] = true;
            let reversed = j.child == l;
            let (from, to) = if reversed {
                (j.child, j.parent)
            } else {
                (j.parent, j.child)
            };
            let jf = frames.resolve(&r, &j.name, j.node)?;
            let mut above = from;
            let mut origin = frame_of[from].expect("reached").inverse() * jf;
            let sign = if reversed { -1.0 } else { 1.0 };
            let mut steps: Vec<(JointType, Vector3<f64>, String)> = match j.kind {
                Kind::Fixed => vec![(JointType::Fixed, Vector3::x(), j.name.clone())],
                Kind::Revolute | Kind::Continuous => {
                    vec![(JointType::Revolute, j.axes[0] * sign, j.name.clone())]
                }
                Kind::Prismatic => vec![(JointType::Prismatic, j.axes[0] * sign, j.name.clone())],
                Kind::Universal => vec![
                    (
                        JointType::Revolute,
                        j.axes[0] * sign,
                        format!("{}__1", j.name),
                    ),
                    (
                        JointType::Revolute,
                        j.axes[1] * sign,
                        format!("{}__2", j.name),
                    ),
                ],
                Kind::Ball => ["x", "y", "z"]
                    .iter()
                    .enumerate()
                    .map(|(i, a)| {
                        (
                            JointType::Revolute,
                            Vector3::ith(i, sign),
                            format!("{}__{a}", j.name),
                        )
                    })
                    .collect(),
            };
            if reversed {
                steps.reverse();
            }
            let n = steps.len();
            for (s, (kind, axis, name)) in steps.into_iter().enumerate() {
                let target = if s + 1 == n {
                    to
                } else {
                    links.push(LinkDesc {
                        name: format!("{}__link{}", j.name, s + 1),
                        inertial: None,
                        line: lines.of(j.node),
                    });
                    frame_of.push(None);
                    inertial_pose.push(None);
                    links.len() - 1
                };
                let (xyz, rpy) = xyz_rpy(&origin);
                let (limit, drive) = if n == 1 {
                    (j.limit, j.drive)
                } else {
                    (LimitDesc::default(), DriveDesc::default())
                };
                out_joints.push((
                    (k + 1, s),
                    JointDesc {
                        name,
                        kind,
                        parent: above,
                        child: target,
                        xyz,
                        rpy,
                        axis: axis.into(),
                        mimic: None,
                        drive,
                        limit,
                        line: lines.of(j.node),
                    },
                ));
                frame_of[target] = Some(jf);
                above = target;
                origin = Pose::identity();
            }
            queue.push_back(to);
        }
    }
    out_joints.sort_by_key(|(k, _)| *k);
    let out_joints: Vec<JointDesc> = out_joints.into_iter().map(|(_, j)| j).collect();
    // Inertials into the link frames.
    for l in 1..links.len() {
        if let (Some(i), Some(at), Some(f)) =
            (&mut links[l].inertial, inertial_pose[l], frame_of[l])
        {
            let (xyz, rpy) = xyz_rpy(&(f.inverse() * at));
            i.xyz = xyz;
            i.rpy = rpy;
        }
    }
    // The cuts.
    let mut annotation = Annotation::default();
    for (k, j) in joints.iter().enumerate() {
        if in_tree[k] {
            continue;
        }
        let kind = match j.kind {
            Kind::Revolute | Kind::Continuous => LoopKind::Revolute,
            Kind::Prismatic => LoopKind::Prismatic,
            Kind::Ball => LoopKind::Spherical,
            Kind::Fixed => LoopKind::Fixed,
            Kind::Universal => {
                return Err(r.err(j.node, format!("joint '{}' is universal and would be cut: loopdyn cuts revolute, prismatic, ball and fixed joints (name another with --cut)", j.name)));
            }
        };
        let jf = frames.resolve(&r, &j.name, j.node)?;
        let side = |l: usize| {
            let (xyz, rpy) = xyz_rpy(&(frame_of[l].expect("every link is reached").inverse() * jf));
            LoopFrame {
                link: links[l].name.clone(),
                xyz,
                rpy,
            }
        };
        annotation.loops.push(LoopJointDesc {
            name: j.name.clone(),
            kind,
            parent: side(j.parent),
            child: side(j.child),
            axis: j.axes.first().copied().unwrap_or_else(Vector3::x).into(),
            line: lines.of(j.node),
        });
    }
    if let Some(a) = actuated {
        for name in &a {
            let cut = annotation.loops.iter().any(|l| &l.name == name);
            let compound = !out_joints.iter().any(|j| &j.name == name);
            if cut || compound {
                return Err(ModelError::at(
                    source,
                    actuated_line,
                    format!(
                        "actuated joint '{name}' is {}",
                        if cut {
                            "cut (a loop joint carries no drive: cut another with --cut)"
                        } else {
                            "a universal or ball joint, which loopdyn splits into revolute ones"
                        }
                    ),
                ));
            }
        }
        annotation.actuated = Some((a, actuated_line));
    } else if !annotation.loops.is_empty() {
        return Err(r.err(model, format!("the model's joints close {} loop(s) (cut at {}): say which joints are driven (--actuated, or <loop:actuated joints=\"...\"/> in the model)", annotation.loops.len(), annotation.loops.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", "))));
    }
    Ok(Description {
        name: model.attribute("name").unwrap_or("model").to_string(),
        source: source.to_string(),
        links,
        joints: out_joints,
        annotation,
        warnings,
        format: Format::Sdf,
    })
}

fn default_inertial() -> InertialDesc {
    InertialDesc {
        mass: 1.0,
        xyz: [0.0; 3],
        rpy: [0.0; 3],
        inertia: [1.0, 0.0, 0.0, 1.0, 0.0, 1.0],
    }
}
