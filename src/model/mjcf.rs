//! MJCF (MuJoCo's XML) → the same [`Description`] a URDF gives: bodies are links, joints are
//! joints, and the closed chains come from `<equality>`:
//!
//! ```xml
//! <mujoco model="four_bar">
//!   <worldbody>
//!     <body name="crank"> <joint name="j1" axis="0 1 0"/> <inertial .../> ... </body>
//!   </worldbody>
//!   <equality>
//!     <connect body1="coupler" body2="rocker" anchor="1 0 0"/>   <!-- a ball cut -->
//!     <weld body1="a" body2="b"/>                                  <!-- a fixed cut -->
//!     <joint joint1="j3" joint2="j2" polycoef="0 -1 0 0 0"/>       <!-- q3 = 0 − 1·q2 -->
//!   </equality>
//!   <actuator> <motor joint="j1"/> </actuator>                     <!-- the actuated joints -->
//! </mujoco>
//! ```
//!
//! The meaning is MuJoCo's (its XML reference and compiler):
//! - A body's joints act one after the other in the body's frame, each about (along) its
//!   `axis` through its `pos`. A body with k joints becomes k links: k − 1 massless ones
//!   (`BODY__JOINT`) and the body, whose link frame sits at its last joint's `pos` (URDF's link
//!   frame is its joint's frame); everything given in the body's frame is moved by that offset.
//!   A body without joints is welded to its parent (a fixed joint `BODY_fixed`).
//! - `connect`'s anchor is in body1's frame; its point on body2 is where the anchor is at
//!   qpos0 (all joints at 0), as MuJoCo's compiler computes it. `weld` without `relpose` keeps
//!   body2's pose relative to body1 at qpos0. So the loops close at qpos0, loopdyn's reference.
//!   Two `connect`s between the same two bodies are one revolute cut about the line through
//!   their anchors (the same constraint; MJCF has no hinge equality).
//! - `<equality><joint>`: q₁ = c₀ + c₁·q₂ (`polycoef`, first order), a coupling.
//! - Actuated joints: those an actuator (`motor`, `position`, `velocity`, `general`, …) drives
//!   through `joint` or `jointinparent`.
//! - Inertia: a body's `<inertial>`, else (`inertiafromgeom`) its primitive geoms' (sphere,
//!   capsule, cylinder, box, ellipsoid) at `density` (1000) or `mass`, as MuJoCo computes them.
//! - `<default>` classes (nested, `class`, `childclass`), `<compiler angle eulerseq autolimits
//!   inertiafromgeom inertiagrouprange>`, `<frame>`, and every orientation form (`quat`,
//!   `axisangle`, `euler`, `xyaxes`, `zaxis`).
//!
//! What MuJoCo models and loopdyn cannot, or would model otherwise, is an error naming the
//! line: ball and free joints in the tree, joint springs (`stiffness`), `ref`, nonlinear
//! `polycoef`, tendon/site actuators and equalities, `<include>`. Soft-constraint settings
//! (`solref`, `solimp`) are not read: loopdyn's constraints are exact.

use std::collections::{HashMap, HashSet};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::annotation::{Annotation, CouplingDesc, LoopFrame, LoopJointDesc, LoopKind};
use super::urdf::{
    DRIVE_KINDS, Description, DriveDesc, Format, InertialDesc, JointDesc, JointType, LimitDesc,
    Lines, LinkDesc, check_drive_value, check_inertial,
};
use super::{DEFAULT_GRAVITY, MAX_ANNOTATION_NUMBER, MAX_LENGTH, ModelError, ModelWarning};

type Pose = Isometry3<f64>;

/// A body still to read: its element, its parent body's name, the frame it is given in (its
/// parent's, composed with any `<frame>` between), its default class.
type Pending<'a, 'i> = (roxmltree::Node<'a, 'i>, String, Pose, String);

/// Deeper than any MJCF robot's: every body nests in its parent, so a chain of n links is n
/// deep.
pub(crate) const MAX_DEPTH: usize = 100_000;

/// Whether the document is MJCF: its root is `<mujoco>`.
pub(crate) fn is_mjcf(root: roxmltree::Node) -> bool {
    root.tag_name().name() == "mujoco" && root.tag_name().namespace().is_none()
}

/// Elements of `<mujoco>` that do not change a rigid body's dynamics (or are read elsewhere).
const IGNORED_TOP: [&str; 9] = [
    "size",
    "visual",
    "statistic",
    "custom",
    "asset",
    "contact",
    "sensor",
    "keyframe",
    "extension",
];

/// Elements of a body that do not change its dynamics.
const IGNORED_IN_BODY: [&str; 3] = ["camera", "light", "plugin"];

#[derive(Clone, Copy, PartialEq)]
enum InertiaFromGeom {
    Auto,
    Always,
    Never,
}

struct Compiler {
    degrees: bool,
    /// `eulerseq`: the axes (0, 1, 2) and whether each is a rotating (lowercase) one.
    euler: [(usize, bool); 3],
    autolimits: bool,
    from_geom: InertiaFromGeom,
    groups: (i64, i64),
}

/// What the reader knows of a body once it is read.
#[derive(Clone)]
struct Body {
    link: usize,
    /// Where the body's link frame sits in the body's frame (its last joint's `pos`).
    offset: Vector3<f64>,
    /// The body frame's pose in the world at qpos0.
    world: Pose,
}

struct Site {
    body: String,
    /// In the body's frame.
    pose: Pose,
}

/// One `<connect>` as two points that coincide: (body1, point in body1's frame, body2, point
/// in body2's frame), plus whether the body2 point was computed at qpos0.
struct Connect {
    name: String,
    body1: String,
    anchor1: Vector3<f64>,
    body2: String,
    anchor2: Vector3<f64>,
    from_anchor: bool,
    line: u32,
}

struct Reader<'s> {
    source: &'s str,
    lines: &'s Lines,
    compiler: Compiler,
    /// class → element tag → attribute → value, inheritance resolved.
    defaults: HashMap<String, HashMap<String, HashMap<String, String>>>,
    links: Vec<LinkDesc>,
    joints: Vec<JointDesc>,
    warnings: Vec<ModelWarning>,
    bodies: HashMap<String, Body>,
    sites: HashMap<String, Site>,
    joint_names: HashSet<String>,
    /// MuJoCo's body and joint ids, for the names of unnamed ones.
    next_body: usize,
    next_joint: usize,
    given_bodies: HashSet<String>,
    given_joints: HashSet<String>,
}

/// `base`, or `base` with underscores added until no name in `taken` is it.
fn unique(mut base: String, taken: &HashSet<String>) -> String {
    while taken.contains(&base) {
        base.push('_');
    }
    base
}

type Res<T> = Result<T, ModelError>;

pub(crate) fn parse(doc: &roxmltree::Document, lines: &Lines, source: &str) -> Res<Description> {
    let root = doc.root_element();
    let err = |n: roxmltree::Node, msg: String| ModelError::at(source, lines.of(n), msg);
    // Each node's depth from its parent's, in document order (parents come first).
    let mut depth = vec![0usize; doc.descendants().count()];
    if let Some(deep) = doc.descendants().find(|n| {
        let d = n.parent().map_or(0, |p| depth[p.id().get_usize()] + 1);
        depth[n.id().get_usize()] = d;
        n.is_element() && d > MAX_DEPTH
    }) {
        return Err(err(
            deep,
            format!(
                "<{}> is nested deeper than {MAX_DEPTH} elements",
                deep.tag_name().name()
            ),
        ));
    }
    for n in root.descendants().filter(|n| n.is_element()) {
        if n.tag_name().name() == "include" {
            return Err(err(
                n,
                "<include> is not followed: give loopdyn the whole model in one file (MuJoCo's mj_saveLastXML writes one)".into(),
            ));
        }
    }
    // Names the file gives: generated ones (unnamed bodies and joints, welds, folded links)
    // must not take them.
    let given = |tag: &str| -> HashSet<String> {
        root.descendants()
            .filter(|n| {
                n.is_element()
                    && n.tag_name().name() == tag
                    && n.ancestors().all(|a| a.tag_name().name() != "default")
            })
            .filter_map(|n| {
                n.attribute("name")
                    .filter(|v| !v.is_empty())
                    .map(str::to_string)
            })
            .collect()
    };
    let (given_bodies, given_joints) = (given("body"), given("joint"));
    let mut r = Reader {
        source,
        lines,
        compiler: Compiler {
            degrees: true,
            euler: [(0, true), (1, true), (2, true)],
            autolimits: true,
            from_geom: InertiaFromGeom::Auto,
            groups: (0, 5),
        },
        defaults: HashMap::new(),
        links: vec![LinkDesc {
            name: "world".into(),
            inertial: None,
            line: lines.of(root),
        }],
        joints: Vec::new(),
        warnings: Vec::new(),
        bodies: HashMap::new(),
        sites: HashMap::new(),
        joint_names: HashSet::new(),
        next_body: 1,
        next_joint: 0,
        given_bodies,
        given_joints,
    };
    r.bodies.insert(
        "world".into(),
        Body {
            link: 0,
            offset: Vector3::zeros(),
            world: Pose::identity(),
        },
    );
    let tops: Vec<_> = root.children().filter(|n| n.is_element()).collect();
    for n in &tops {
        match n.tag_name().name() {
            "compiler" => r.compiler(*n)?,
            "option" => r.option(*n)?,
            "default" => r.default(*n, None)?,
            "worldbody" | "equality" | "actuator" | "tendon" | "deformable" => {}
            t if IGNORED_TOP.contains(&t) => {}
            t => {
                return Err(err(
                    *n,
                    format!("<{t}> is not an element of MJCF's <mujoco>"),
                ));
            }
        }
    }
    if !r.defaults.contains_key("main") {
        r.defaults.insert("main".into(), HashMap::new());
    }
    for n in root
        .descendants()
        .filter(|n| n.is_element() && n.tag_name().name() != "default")
    {
        for a in ["class", "childclass"] {
            if let Some(c) = n.attribute(a)
                && !r.defaults.contains_key(c)
            {
                return Err(err(
                    n,
                    format!(
                        "<{} {a}=\"{c}\">: no default class is named so",
                        n.tag_name().name()
                    ),
                ));
            }
        }
    }
    // Depth first, in file order (MuJoCo's body and joint ids), without recursion: bodies nest.
    let mut pending = Vec::new();
    for n in tops.iter().filter(|n| n.tag_name().name() == "worldbody") {
        pending.extend(r.contents(*n, "world", Pose::identity(), "main")?);
    }
    pending.reverse();
    while let Some((n, parent, frame, class)) = pending.pop() {
        let mut children = r.body(n, &parent, frame, &class)?;
        children.reverse();
        pending.extend(children);
    }
    if r.links.len() == 1 {
        return Err(err(
            root,
            "the model has no bodies (a <worldbody> with at least one <body>)".into(),
        ));
    }
    for n in tops.iter().filter(|n| n.tag_name().name() == "deformable") {
        if n.children().any(|c| c.is_element()) {
            return Err(err(
                *n,
                "<deformable> bodies are not rigid: loopdyn models rigid bodies".into(),
            ));
        }
    }
    for n in tops.iter().filter(|n| n.tag_name().name() == "tendon") {
        if let Some(t) = n.children().find(|c| c.is_element()) {
            r.warn(
                t,
                "tendons are not modelled: their springs, dampers and limits add no force in loopdyn".into(),
            );
        }
    }
    let mut annotation = Annotation::default();
    let equalities: Vec<_> = tops
        .iter()
        .filter(|n| n.tag_name().name() == "equality")
        .flat_map(|n| n.children().filter(|c| c.is_element()))
        .collect();
    r.equalities(&equalities, &mut annotation)?;
    let mut actuated: Vec<String> = Vec::new();
    let mut actuator_line = None;
    for n in tops.iter().filter(|n| n.tag_name().name() == "actuator") {
        for a in n.children().filter(|c| c.is_element()) {
            let joint = r.actuator(a)?;
            actuator_line.get_or_insert(lines.of(a));
            if !actuated.contains(&joint) {
                actuated.push(joint);
            }
        }
    }
    if !annotation.loops.is_empty() && actuated.is_empty() {
        return Err(err(
            root,
            "the model closes loops (<equality> connect or weld) but no <actuator> drives a joint: loopdyn needs to know which joints are driven".into(),
        ));
    }
    annotation.actuated = actuator_line.map(|line| (actuated, line));
    for key in tops
        .iter()
        .filter(|n| n.tag_name().name() == "keyframe")
        .flat_map(|n| n.children())
        .filter(|k| {
            k.is_element()
                && k.tag_name().name() == "key"
                && k.attribute("name") == Some("reference")
        })
    {
        let moving: Vec<&JointDesc> = r
            .joints
            .iter()
            .filter(|j| j.kind != JointType::Fixed)
            .collect();
        // MuJoCo pads a short qpos with qpos0 (0 here).
        let mut qpos = vec![0.0; moving.len()];
        if let Some(text) = key.attribute("qpos") {
            let v: Vec<f64> = text
                .split_whitespace()
                .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .filter(|v: &Vec<f64>| v.len() <= moving.len())
                .ok_or_else(|| {
                    err(
                        key,
                        format!(
                            "<key name=\"reference\" qpos>: up to {} finite numbers",
                            moving.len()
                        ),
                    )
                })?;
            qpos[..v.len()].copy_from_slice(&v);
        }
        let line = lines.of(key);
        annotation.reference = moving
            .iter()
            .zip(qpos)
            .map(|(j, v)| (j.name.clone(), v, line))
            .collect();
    }
    Ok(Description {
        name: root
            .attribute("model")
            .unwrap_or("MuJoCo Model")
            .to_string(),
        source: source.to_string(),
        links: r.links,
        joints: r.joints,
        annotation,
        warnings: r.warnings,
        format: Format::Mjcf,
    })
}

impl Reader<'_> {
    fn err(&self, n: roxmltree::Node, msg: String) -> ModelError {
        ModelError::at(self.source, self.lines.of(n), msg)
    }

    fn warn(&mut self, n: roxmltree::Node, message: String) {
        self.warnings.push(ModelWarning {
            source: self.source.to_string(),
            line: self.lines.of(n),
            message,
        });
    }

    /// Attribute `name` of `n`: its own, else its class's default (the class `n` names, else
    /// `class`, the one its ancestors' `childclass` gives).
    fn attr(&self, n: roxmltree::Node, class: &str, name: &str) -> Option<String> {
        if let Some(v) = n.attribute(name) {
            return Some(v.to_string());
        }
        let class = n.attribute("class").unwrap_or(class);
        self.defaults
            .get(class)?
            .get(n.tag_name().name())?
            .get(name)
            .cloned()
    }

    /// Attribute `name` as `count` finite numbers (`None`: not given).
    fn numbers(
        &self,
        n: roxmltree::Node,
        class: &str,
        name: &str,
        count: usize,
    ) -> Res<Option<Vec<f64>>> {
        let Some(text) = self.attr(n, class, name) else {
            return Ok(None);
        };
        let tag = n.tag_name().name();
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|s| {
                s.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        self.err(n, format!("<{tag} {name}>: '{s}' is not a finite number"))
                    })
            })
            .collect::<Res<_>>()?;
        if v.len() != count {
            return Err(self.err(
                n,
                format!(
                    "<{tag} {name}=\"{text}\"> must have {count} number{}",
                    if count == 1 { "" } else { "s" }
                ),
            ));
        }
        Ok(Some(v))
    }

    fn vec3(&self, n: roxmltree::Node, class: &str, name: &str) -> Res<Option<Vector3<f64>>> {
        let v = self.numbers(n, class, name, 3)?;
        if let Some(v) = &v
            && v.iter().any(|x| x.abs() > MAX_LENGTH)
        {
            return Err(self.err(
                n,
                format!("<{} {name}>: beyond ±{MAX_LENGTH:e}", n.tag_name().name()),
            ));
        }
        Ok(v.map(|v| Vector3::new(v[0], v[1], v[2])))
    }

    fn number(&self, n: roxmltree::Node, class: &str, name: &str) -> Res<Option<f64>> {
        Ok(self.numbers(n, class, name, 1)?.map(|v| v[0]))
    }

    fn angle(&self, a: f64) -> f64 {
        if self.compiler.degrees {
            a.to_radians()
        } else {
            a
        }
    }

    fn compiler(&mut self, n: roxmltree::Node) -> Res<()> {
        for a in n.attributes() {
            let v = a.value();
            let bad = |what: &str| self.err(n, format!("<compiler {}=\"{v}\">: {what}", a.name()));
            match a.name() {
                "angle" => {
                    self.compiler.degrees = match v {
                        "degree" => true,
                        "radian" => false,
                        _ => return Err(bad("use degree or radian")),
                    }
                }
                "eulerseq" => {
                    let axes: Vec<(usize, bool)> = v
                        .chars()
                        .filter_map(|c| {
                            let k = "xyz".find(c.to_ascii_lowercase())?;
                            Some((k, c.is_ascii_lowercase()))
                        })
                        .collect();
                    if axes.len() != 3 || v.chars().count() != 3 {
                        return Err(bad("three of x, y, z, X, Y, Z"));
                    }
                    self.compiler.euler = [axes[0], axes[1], axes[2]];
                }
                "autolimits" => {
                    self.compiler.autolimits = match v {
                        "true" => true,
                        "false" => false,
                        _ => return Err(bad("use true or false")),
                    }
                }
                "inertiafromgeom" => {
                    self.compiler.from_geom = match v {
                        "auto" => InertiaFromGeom::Auto,
                        "true" => InertiaFromGeom::Always,
                        "false" => InertiaFromGeom::Never,
                        _ => return Err(bad("use auto, true or false")),
                    }
                }
                "inertiagrouprange" => {
                    let g: Vec<i64> = v
                        .split_whitespace()
                        .filter_map(|s| s.parse().ok())
                        .collect();
                    if g.len() != 2 {
                        return Err(bad("two integers"));
                    }
                    self.compiler.groups = (g[0], g[1]);
                }
                "coordinate" if v != "local" => {
                    return Err(bad(
                        "global coordinates were removed from MJCF (MuJoCo 2.3.3); loopdyn reads local ones",
                    ));
                }
                "balanceinertia" | "exactmeshinertia" if v == "true" => {
                    return Err(bad(
                        "loopdyn takes inertias as written; write the balanced ones",
                    ));
                }
                "boundmass" | "boundinertia" | "settotalmass"
                    if v.trim().parse::<f64>().is_ok_and(|x| x > 0.0) =>
                {
                    return Err(bad(
                        "loopdyn takes masses as written; write the bounded or scaled ones",
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn option(&mut self, n: roxmltree::Node) -> Res<()> {
        if let Some(g) = self.numbers(n, "main", "gravity", 3)?
            && g.iter()
                .zip(DEFAULT_GRAVITY)
                .any(|(a, b)| (a - b).abs() > 1e-12)
        {
            self.warn(
                n,
                format!(
                    "<option gravity=\"{} {} {}\"> is not read: loopdyn's gravity is its own option (default 0 0 -9.81)",
                    g[0], g[1], g[2]
                ),
            );
        }
        Ok(())
    }

    fn default(&mut self, n: roxmltree::Node, parent: Option<&str>) -> Res<()> {
        let class = match (parent, n.attribute("class")) {
            (None, c) => c.unwrap_or("main").to_string(),
            (Some(_), Some(c)) => c.to_string(),
            (Some(_), None) => return Err(self.err(n, "a nested <default> needs a class".into())),
        };
        if self.defaults.contains_key(&class) {
            return Err(self.err(n, format!("default class '{class}' is defined twice")));
        }
        let mut own = parent
            .and_then(|p| self.defaults.get(p))
            .cloned()
            .unwrap_or_default();
        for c in n.children().filter(|c| c.is_element()) {
            if c.tag_name().name() != "default" {
                let e = own.entry(c.tag_name().name().to_string()).or_default();
                for a in c.attributes() {
                    e.insert(a.name().to_string(), a.value().to_string());
                }
            }
        }
        self.defaults.insert(class.clone(), own);
        for c in n
            .children()
            .filter(|c| c.is_element() && c.tag_name().name() == "default")
        {
            self.default(c, Some(&class))?;
        }
        Ok(())
    }

    /// The orientation `n` states (MuJoCo's five forms; identity if none).
    fn orientation(&self, n: roxmltree::Node, class: &str) -> Res<UnitQuaternion<f64>> {
        const ALTERNATIVES: [&str; 4] = ["axisangle", "euler", "xyaxes", "zaxis"];
        let own: Vec<&str> = std::iter::once("quat")
            .chain(ALTERNATIVES)
            .filter(|f| n.attribute(*f).is_some())
            .collect();
        if own.len() > 1 {
            return Err(self.err(
                n,
                format!(
                    "<{}> states its orientation twice ({})",
                    n.tag_name().name(),
                    own.join(", ")
                ),
            ));
        }
        // As MuJoCo's compiler: an alternative form (the element's, else its class's) wins
        // over a quaternion (the element's, else its class's).
        let form = ALTERNATIVES
            .into_iter()
            .find(|f| n.attribute(*f).is_some())
            .or_else(|| {
                ALTERNATIVES
                    .into_iter()
                    .find(|f| self.attr(n, class, f).is_some())
            })
            .unwrap_or("quat");
        let tag = n.tag_name().name();
        let zero = |what: &str| self.err(n, format!("<{tag} {what}> is a zero vector"));
        let get = |f: &str, k: usize| -> Res<Option<Vec<f64>>> {
            if f == form {
                self.numbers(n, class, f, k)
            } else {
                Ok(None)
            }
        };
        if let Some(q) = get("quat", 4)? {
            let q = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
            if q.norm() < 1e-12 {
                return Err(zero("quat"));
            }
            return Ok(UnitQuaternion::from_quaternion(q));
        }
        if let Some(a) = get("axisangle", 4)? {
            let axis = Vector3::new(a[0], a[1], a[2]);
            let axis = Unit::try_new(axis, 1e-12).ok_or_else(|| zero("axisangle"))?;
            return Ok(UnitQuaternion::from_axis_angle(&axis, self.angle(a[3])));
        }
        if let Some(e) = get("euler", 3)? {
            let mut q = UnitQuaternion::identity();
            for (k, &(axis, rotating)) in self.compiler.euler.iter().enumerate() {
                let r = UnitQuaternion::from_axis_angle(
                    &Unit::new_unchecked(Vector3::ith(axis, 1.0)),
                    self.angle(e[k]),
                );
                q = if rotating { q * r } else { r * q };
            }
            return Ok(q);
        }
        if let Some(v) = get("xyaxes", 6)? {
            let x = Vector3::new(v[0], v[1], v[2]);
            let x = x.try_normalize(1e-12).ok_or_else(|| zero("xyaxes"))?;
            let y = Vector3::new(v[3], v[4], v[5]);
            let y = (y - x * x.dot(&y))
                .try_normalize(1e-12)
                .ok_or_else(|| zero("xyaxes (y along x)"))?;
            let m = Matrix3::from_columns(&[x, y, x.cross(&y)]);
            return Ok(UnitQuaternion::from_matrix(&m));
        }
        if let Some(z) = get("zaxis", 3)? {
            let z = Vector3::new(z[0], z[1], z[2])
                .try_normalize(1e-12)
                .ok_or_else(|| zero("zaxis"))?;
            return Ok(
                UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                }),
            );
        }
        Ok(UnitQuaternion::identity())
    }

    fn pose(&self, n: roxmltree::Node, class: &str) -> Res<Pose> {
        let pos = self.vec3(n, class, "pos")?.unwrap_or_default();
        Ok(Pose::from_parts(
            Translation3::from(pos),
            self.orientation(n, class)?,
        ))
    }

    /// The elements of `n` (a body, the world body or a frame), frames opened: each with its
    /// pose's frame in `n`'s and its default class.
    fn items<'a, 'i>(
        &self,
        n: roxmltree::Node<'a, 'i>,
        frame: Pose,
        class: &str,
        out: &mut Vec<(roxmltree::Node<'a, 'i>, Pose, String)>,
    ) -> Res<()> {
        for c in n.children().filter(|c| c.is_element()) {
            if c.tag_name().name() == "frame" {
                let inner = self.attr(c, class, "childclass");
                let inner = inner.as_deref().unwrap_or(class);
                let f = frame * self.pose(c, class)?;
                self.items(c, f, inner, out)?;
            } else {
                out.push((c, frame, class.to_string()));
            }
        }
        Ok(())
    }

    /// What `n` (a body, or the world body as `world`) holds: sites, geoms, its child bodies.
    /// Returns the child bodies, to be read next (each with its parent, frame and class).
    fn contents<'a, 'i>(
        &mut self,
        n: roxmltree::Node<'a, 'i>,
        body: &str,
        frame: Pose,
        class: &str,
    ) -> Res<Vec<Pending<'a, 'i>>> {
        let mut items = Vec::new();
        self.items(n, frame, class, &mut items)?;
        let mut bodies = Vec::new();
        for (c, f, class) in &items {
            match c.tag_name().name() {
                "body" => bodies.push((*c, body.to_string(), *f, class.clone())),
                "site" => {
                    let own = match self.numbers(*c, class, "fromto", 6)? {
                        Some(ft) => fromto_pose(&ft).map(|p| p.0).ok_or_else(|| {
                            self.err(*c, "<site fromto> has coincident ends".into())
                        })?,
                        None => self.pose(*c, class)?,
                    };
                    if let Some(name) = c.attribute("name").filter(|n| !n.is_empty()) {
                        let site = Site {
                            body: body.to_string(),
                            pose: *f * own,
                        };
                        if self.sites.insert(name.to_string(), site).is_some() {
                            return Err(self.err(*c, format!("site '{name}' is defined twice")));
                        }
                    }
                }
                "joint" | "freejoint" | "inertial" | "geom" => {
                    if c.tag_name().name() != "geom" && c.parent_element() != Some(n) {
                        return Err(self.err(
                            *c,
                            format!(
                                "<{}> inside a <frame>: it belongs directly in its body",
                                c.tag_name().name()
                            ),
                        ));
                    }
                    if body == "world" && c.tag_name().name() != "geom" {
                        return Err(self.err(
                            *c,
                            format!(
                                "<{}> in <worldbody>: the world does not move",
                                c.tag_name().name()
                            ),
                        ));
                    }
                }
                t if IGNORED_IN_BODY.contains(&t) => {}
                t @ ("composite" | "flexcomp" | "replicate" | "attach" | "skin") => {
                    return Err(self.err(
                        *c,
                        format!("<{t}> is not read: expand it into plain bodies (MuJoCo's mj_saveLastXML writes them)"),
                    ));
                }
                t => {
                    return Err(self.err(*c, format!("<{t}> is not an element of an MJCF body")));
                }
            }
        }
        Ok(bodies)
    }

    /// Reads body `n`; returns its child bodies.
    fn body<'a, 'i>(
        &mut self,
        n: roxmltree::Node<'a, 'i>,
        parent: &str,
        frame: Pose,
        class: &str,
    ) -> Res<Vec<Pending<'a, 'i>>> {
        let id = self.next_body;
        self.next_body += 1;
        let name = match n.attribute("name").filter(|v| !v.is_empty()) {
            Some(v) => v.to_string(),
            None => unique(format!("body{id}"), &self.given_bodies),
        };
        if self.bodies.contains_key(&name) {
            return Err(self.err(n, format!("body '{name}' is defined twice")));
        }
        let inner = self.attr(n, class, "childclass");
        let inner = inner.as_deref().unwrap_or(class).to_string();
        if !self.defaults.contains_key(&inner) {
            return Err(self.err(
                n,
                format!("body '{name}': default class '{inner}' is not defined"),
            ));
        }
        if let Some(g) = self.number(n, class, "gravcomp")?
            && g != 0.0
        {
            return Err(self.err(n, format!("body '{name}': gravcomp: MuJoCo's gravity compensation forces are not modelled by loopdyn")));
        }
        let parent_body = self.bodies[parent].clone();
        let x = frame * self.pose(n, class)?;
        let line = self.lines.of(n);

        // The body's joints, one link each; the body's own link is the last joint's.
        let joints: Vec<_> = n
            .children()
            .filter(|c| c.is_element() && matches!(c.tag_name().name(), "joint" | "freejoint"))
            .collect();
        let mut from = parent_body.link;
        // The next joint's origin in the link `from`'s frame.
        let mut origin = Translation3::from(-parent_body.offset) * x;
        let mut at = Vector3::zeros();
        for (k, j) in joints.iter().enumerate() {
            let (kind, axis, pos, jname, drive, limit) = self.joint(*j, &inner, &name)?;
            let child_name = if k + 1 == joints.len() {
                name.clone()
            } else {
                unique(format!("{name}__{jname}"), &self.given_bodies)
            };
            let child = self.links.len();
            self.links.push(LinkDesc {
                name: child_name,
                inertial: None,
                line,
            });
            let o = origin * Translation3::from(pos - at);
            self.push_joint(
                jname,
                kind,
                from,
                child,
                o,
                axis,
                drive,
                limit,
                self.lines.of(*j),
            )?;
            from = child;
            at = pos;
            origin = Pose::identity();
        }
        if joints.is_empty() {
            let child = self.links.len();
            self.links.push(LinkDesc {
                name: name.clone(),
                inertial: None,
                line,
            });
            let mut jname = unique(format!("{name}_fixed"), &self.given_joints);
            while self.joint_names.contains(&jname) {
                jname.push('_');
            }
            self.push_joint(
                jname,
                JointType::Fixed,
                from,
                child,
                origin,
                [1.0, 0.0, 0.0],
                DriveDesc::default(),
                LimitDesc::default(),
                line,
            )?;
            from = child;
        }
        let body = Body {
            link: from,
            offset: at,
            world: parent_body.world * x,
        };
        self.bodies.insert(name.clone(), body);
        let inertial = self.inertial(n, &inner, &name)?;
        if let Some(i) = inertial {
            let l = self.lines.of(n);
            let i = InertialDesc {
                xyz: (Vector3::from(i.xyz) - at).into(),
                ..i
            };
            if let Some(why) =
                check_inertial(&i).map_err(|why| self.err(n, format!("body '{name}': {why}")))?
            {
                self.warnings.push(ModelWarning {
                    source: self.source.to_string(),
                    line: l,
                    message: format!("body '{name}': {why}"),
                });
            }
            self.links[from].inertial = Some(i);
        }
        self.contents(n, &name, Pose::identity(), &inner)
    }

    #[allow(clippy::too_many_arguments)]
    fn push_joint(
        &mut self,
        name: String,
        kind: JointType,
        parent: usize,
        child: usize,
        origin: Pose,
        axis: [f64; 3],
        drive: DriveDesc,
        limit: LimitDesc,
        line: u32,
    ) -> Res<()> {
        if !self.joint_names.insert(name.clone()) {
            return Err(ModelError::at(
                self.source,
                line,
                format!("joint '{name}' is defined twice"),
            ));
        }
        let (xyz, rpy) = xyz_rpy(&origin);
        self.joints.push(JointDesc {
            name,
            kind,
            parent,
            child,
            xyz,
            rpy,
            axis,
            mimic: None,
            drive,
            limit,
            line,
        });
        Ok(())
    }

    /// A body's joint: (type, unit axis, pos in the body's frame, name, drive terms, limits).
    #[allow(clippy::type_complexity)]
    fn joint(
        &mut self,
        j: roxmltree::Node,
        class: &str,
        body: &str,
    ) -> Res<(
        JointType,
        [f64; 3],
        Vector3<f64>,
        String,
        DriveDesc,
        LimitDesc,
    )> {
        let id = self.next_joint;
        self.next_joint += 1;
        let name = match j.attribute("name").filter(|v| !v.is_empty()) {
            Some(v) => v.to_string(),
            None => unique(format!("joint{id}"), &self.given_joints),
        };
        let kind = if j.tag_name().name() == "freejoint" {
            "free".to_string()
        } else {
            self.attr(j, class, "type")
                .unwrap_or_else(|| "hinge".into())
        };
        let kind = match kind.as_str() {
            "hinge" => JointType::Revolute,
            "slide" => JointType::Prismatic,
            "free" => {
                return Err(self.err(
                    j,
                    format!("joint '{name}' of body '{body}' is a free joint: a floating base, which loopdyn does not model (weld the body to the world by removing the joint)"),
                ));
            }
            "ball" => {
                return Err(self.err(
                    j,
                    format!("joint '{name}' of body '{body}' is a ball joint: loopdyn's tree joints are hinges and slides (cut a loop at a ball joint with <equality><connect> instead)"),
                ));
            }
            other => {
                return Err(self.err(
                    j,
                    format!("joint '{name}' has type '{other}': use hinge or slide"),
                ));
            }
        };
        let axis = self.vec3(j, class, "axis")?.unwrap_or_else(Vector3::z);
        let axis = axis
            .try_normalize(1e-12)
            .ok_or_else(|| self.err(j, format!("joint '{name}' has a zero axis")))?;
        let pos = self.vec3(j, class, "pos")?.unwrap_or_default();
        let angular = kind == JointType::Revolute;
        let unit = |v: f64| if angular { self.angle(v) } else { v };
        if let Some(sd) = self.numbers(j, class, "springdamper", 2)?
            && sd.iter().any(|v| *v != 0.0)
        {
            return Err(self.err(j, format!("joint '{name}': springdamper: joint springs are not modelled by loopdyn (lock the joint, or remove the spring)")));
        }
        for a in ["ref", "stiffness"] {
            if let Some(v) = self.number(j, class, a)?
                && v != 0.0
            {
                return Err(self.err(
                    j,
                    format!(
                        "joint '{name}': {a}=\"{v}\": {}",
                        if a == "ref" {
                            "a joint whose zero is not qpos 0 is not read (loopdyn's q is MuJoCo's qpos; move the body instead)"
                        } else {
                            "joint springs are not modelled by loopdyn (lock the joint, or set stiffness 0)"
                        }
                    ),
                ));
            }
        }
        let mut drive = DriveDesc::default();
        for (k, attr) in [(0, "damping"), (1, "frictionloss"), (2, "armature")] {
            if let Some(v) = self.number(j, class, attr)? {
                check_drive_value(DRIVE_KINDS[k], v)
                    .map_err(|why| self.err(j, format!("joint '{name}': {attr}: {why}")))?;
                drive.values[k] = v;
                drive.stated[k] = true;
            }
        }
        let range = self.numbers(j, class, "range", 2)?;
        let limited = match self.attr(j, class, "limited").as_deref() {
            Some("true") => true,
            Some("false") => false,
            _ => self.compiler.autolimits && range.is_some(),
        };
        let limit = LimitDesc {
            position: range.filter(|_| limited).map(|r| (unit(r[0]), unit(r[1]))),
            velocity: None,
        };
        Ok((kind, axis.into(), pos, name, drive, limit))
    }

    /// A body's inertial in its frame: `<inertial>`, else its geoms' (as `inertiafromgeom`
    /// says).
    fn inertial(&self, n: roxmltree::Node, class: &str, body: &str) -> Res<Option<InertialDesc>> {
        let explicit = n
            .children()
            .find(|c| c.is_element() && c.tag_name().name() == "inertial");
        let from_geom = match self.compiler.from_geom {
            InertiaFromGeom::Always => true,
            InertiaFromGeom::Never => false,
            InertiaFromGeom::Auto => explicit.is_none(),
        };
        if from_geom && let Some(i) = self.geom_inertial(n, class, body)? {
            return Ok(Some(i));
        }
        {
            let Some(i) = explicit else {
                return Ok(None);
            };
            let need = |a: &str| self.err(i, format!("body '{body}': <inertial> has no '{a}'"));
            let pos = self.vec3(i, class, "pos")?.ok_or_else(|| need("pos"))?;
            let mass = self.number(i, class, "mass")?.ok_or_else(|| need("mass"))?;
            let inertia = if let Some(f) = self.numbers(i, class, "fullinertia", 6)? {
                if ["quat", "axisangle", "euler", "xyaxes", "zaxis"]
                    .iter()
                    .any(|a| i.attribute(*a).is_some())
                {
                    return Err(self.err(
                        i,
                        format!("body '{body}': <inertial> with fullinertia takes no orientation"),
                    ));
                }
                Matrix3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2])
            } else {
                let d = self
                    .numbers(i, class, "diaginertia", 3)?
                    .ok_or_else(|| need("diaginertia or fullinertia"))?;
                let r = self.orientation(i, class)?.to_rotation_matrix();
                r.matrix()
                    * Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2]))
                    * r.matrix().transpose()
            };
            Ok(Some(inertial_desc(mass, pos, &inertia)))
        }
    }

    /// A body's inertial from its geoms (`None` if they have no mass).
    fn geom_inertial(
        &self,
        n: roxmltree::Node,
        class: &str,
        body: &str,
    ) -> Res<Option<InertialDesc>> {
        let mut items = Vec::new();
        self.items(n, Pose::identity(), class, &mut items)?;
        let (mut mass, mut first) = (0.0, Vector3::zeros());
        let mut parts = Vec::new();
        for (g, f, class) in items.iter().filter(|(c, ..)| c.tag_name().name() == "geom") {
            let group = match self.attr(*g, class, "group") {
                None => 0,
                Some(v) => v.trim().parse::<i64>().map_err(|_| {
                    self.err(
                        *g,
                        format!("body '{body}': <geom group=\"{v}\"> is not an integer"),
                    )
                })?,
            };
            if group < self.compiler.groups.0 || group > self.compiler.groups.1 {
                continue;
            }
            let Some((m, pose, i)) = self.geom(*g, class, body)? else {
                continue;
            };
            let pose = *f * pose;
            mass += m;
            first += m * pose.translation.vector;
            let r = pose.rotation.to_rotation_matrix();
            parts.push((
                m,
                pose.translation.vector,
                r.matrix() * i * r.matrix().transpose(),
            ));
        }
        if parts.is_empty() {
            return Ok(None);
        }
        let com = if mass > 0.0 {
            first / mass
        } else {
            Vector3::zeros()
        };
        let mut inertia = Matrix3::zeros();
        for (m, c, i) in parts {
            let d = c - com;
            inertia += i + m * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
        }
        Ok(Some(inertial_desc(mass, com, &inertia)))
    }

    /// A geom's mass, pose in its body (its frame) and inertia about its centre in its own
    /// frame, MuJoCo's formulas for primitive shapes; `None` if it has no mass.
    fn geom(
        &self,
        g: roxmltree::Node,
        class: &str,
        body: &str,
    ) -> Res<Option<(f64, Pose, Matrix3<f64>)>> {
        let kind = self
            .attr(g, class, "type")
            .unwrap_or_else(|| "sphere".into());
        if self.attr(g, class, "shellinertia").as_deref() == Some("true") {
            return Err(self.err(
                g,
                format!("body '{body}': a geom with shellinertia: give the body an <inertial>"),
            ));
        }
        let mut pose = self.pose(g, class)?;
        let sizes = |text: Option<String>| -> Res<Vec<f64>> {
            let v: Vec<f64> = text
                .unwrap_or_default()
                .split_whitespace()
                .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| {
                    self.err(g, format!("body '{body}': <geom size> must be numbers"))
                })?;
            if v.len() > 3 {
                return Err(self.err(
                    g,
                    format!(
                        "body '{body}': <geom size> has {} numbers (at most 3)",
                        v.len()
                    ),
                ));
            }
            Ok(v)
        };
        // The element's numbers over its class's (MuJoCo reads the default first).
        let class_size = {
            let c = g.attribute("class").unwrap_or(class);
            self.defaults
                .get(c)
                .and_then(|d| d.get("geom"))
                .and_then(|d| d.get("size"))
                .cloned()
        };
        let mut s = [0.0; 3];
        for (k, v) in sizes(class_size)?.into_iter().enumerate() {
            s[k] = v;
        }
        for (k, v) in sizes(g.attribute("size").map(str::to_string))?
            .into_iter()
            .enumerate()
        {
            s[k] = v;
        }
        if let Some(ft) = self.numbers(g, class, "fromto", 6)? {
            let (p, half) = fromto_pose(&ft).ok_or_else(|| {
                self.err(
                    g,
                    format!("body '{body}': <geom fromto> has coincident ends"),
                )
            })?;
            pose = p;
            match kind.as_str() {
                "capsule" | "cylinder" => s[1] = half,
                "box" | "ellipsoid" => {
                    s[1] = s[0];
                    s[2] = half;
                }
                other => {
                    return Err(
                        self.err(g, format!("body '{body}': a {other} geom takes no fromto"))
                    );
                }
            }
        }
        let need = |k: usize| {
            if s[..k].iter().all(|v| *v > 0.0) {
                Ok(())
            } else {
                Err(self.err(
                    g,
                    format!("body '{body}': a {kind} geom needs {k} positive size numbers"),
                ))
            }
        };
        use std::f64::consts::PI;
        // (volume, inertia per unit mass, diagonal).
        let (volume, unit) = match kind.as_str() {
            "sphere" => {
                need(1)?;
                let r = s[0];
                (4.0 / 3.0 * PI * r.powi(3), [0.4 * r * r; 3])
            }
            "capsule" => {
                need(2)?;
                let (r, h) = (s[0], 2.0 * s[1]);
                let (vc, vs) = (PI * r * r * h, 4.0 / 3.0 * PI * r.powi(3));
                let v = vc + vs;
                let t = (vc * (3.0 * r * r + h * h) / 12.0
                    + vs * (0.4 * r * r + 0.375 * r * h + 0.25 * h * h))
                    / v;
                let a = (vc * r * r / 2.0 + vs * 0.4 * r * r) / v;
                (v, [t, t, a])
            }
            "cylinder" => {
                need(2)?;
                let (r, h) = (s[0], 2.0 * s[1]);
                let t = (3.0 * r * r + h * h) / 12.0;
                (PI * r * r * h, [t, t, r * r / 2.0])
            }
            "box" => {
                need(3)?;
                let [a, b, c] = s;
                (
                    8.0 * a * b * c,
                    [
                        (b * b + c * c) / 3.0,
                        (a * a + c * c) / 3.0,
                        (a * a + b * b) / 3.0,
                    ],
                )
            }
            "ellipsoid" => {
                need(3)?;
                let [a, b, c] = s;
                (
                    4.0 / 3.0 * PI * a * b * c,
                    [
                        (b * b + c * c) / 5.0,
                        (a * a + c * c) / 5.0,
                        (a * a + b * b) / 5.0,
                    ],
                )
            }
            other => {
                if self.number(g, class, "mass")? == Some(0.0)
                    || self.number(g, class, "density")? == Some(0.0)
                {
                    return Ok(None);
                }
                return Err(self.err(
                    g,
                    format!("body '{body}': loopdyn does not compute the inertia of a {other} geom: give the body an <inertial> (or the geom mass=\"0\")"),
                ));
            }
        };
        let mass = match self.number(g, class, "mass")? {
            Some(m) => m,
            None => volume * self.number(g, class, "density")?.unwrap_or(1000.0),
        };
        if mass < 0.0 {
            return Err(self.err(g, format!("body '{body}': a geom of negative mass {mass}")));
        }
        if mass == 0.0 {
            return Ok(None);
        }
        Ok(Some((
            mass,
            pose,
            Matrix3::from_diagonal(&(mass * Vector3::from(unit))),
        )))
    }

    /// A body by name, for an equality.
    fn body_of(&self, n: roxmltree::Node, role: &str, name: &str) -> Res<&Body> {
        self.bodies.get(name).ok_or_else(|| {
            self.err(
                n,
                format!(
                    "<{}> {role}: '{name}' is not a body of the model",
                    n.tag_name().name()
                ),
            )
        })
    }

    fn frame(&self, body: &str, pose: &Pose) -> LoopFrame {
        let b = &self.bodies[body];
        let (xyz, rpy) = xyz_rpy(&(Translation3::from(-b.offset) * pose));
        LoopFrame {
            link: self.links[b.link].name.clone(),
            xyz,
            rpy,
        }
    }

    /// Every `<equality>` section's elements, numbered as MuJoCo numbers them (for the names
    /// of unnamed ones).
    fn equalities(&self, all: &[roxmltree::Node], out: &mut Annotation) -> Res<()> {
        let mut connects: Vec<Connect> = Vec::new();
        for (count, &e) in all.iter().enumerate() {
            let tag = e.tag_name().name();
            let name = e
                .attribute("name")
                .filter(|n| !n.is_empty())
                .map(str::to_string)
                .unwrap_or_else(|| format!("{tag}{count}"));
            // MJCF's defaults of every equality are under <default><equality>.
            let class = e.attribute("class").unwrap_or("main");
            let default = |a: &str| {
                e.attribute(a)
                    .map(str::to_string)
                    .or_else(|| self.defaults.get(class)?.get("equality")?.get(a).cloned())
            };
            if default("active").as_deref() == Some("false") {
                continue;
            }
            let line = self.lines.of(e);
            match tag {
                "connect" | "weld" => {
                    let (body1, pose1, body2, pose2, point) = self.ends(e, class, &name)?;
                    if tag == "connect" || point {
                        connects.push(Connect {
                            name,
                            body1,
                            anchor1: pose1.translation.vector,
                            body2,
                            anchor2: pose2.translation.vector,
                            from_anchor: e.attribute("site1").is_none(),
                            line,
                        });
                    } else {
                        out.loops.push(LoopJointDesc {
                            name,
                            kind: LoopKind::Fixed,
                            parent: self.frame(&body1, &pose1),
                            child: self.frame(&body2, &pose2),
                            axis: [1.0, 0.0, 0.0],
                            line,
                        });
                    }
                }
                "joint" => {
                    let joint = |a: &str| {
                        e.attribute(a).map(|j| {
                            if self.joint_names.contains(j) {
                                Ok(j.to_string())
                            } else {
                                Err(self.err(e, format!("<joint> equality '{name}': {a} '{j}' is not a joint of the model")))
                            }
                        })
                    };
                    let j1 = joint("joint1").ok_or_else(|| {
                        self.err(e, format!("<joint> equality '{name}' has no joint1"))
                    })??;
                    let j2 = joint("joint2").transpose()?;
                    // MuJoCo pads a short polycoef with its default's numbers.
                    let mut c = [0.0, 1.0, 0.0, 0.0, 0.0];
                    if let Some(text) = e.attribute("polycoef") {
                        let v: Vec<f64> = text
                            .split_whitespace()
                            .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
                            .collect::<Option<_>>()
                            .filter(|v: &Vec<f64>| v.len() <= 5)
                            .ok_or_else(|| self.err(e, format!("<joint> equality '{name}': polycoef=\"{text}\" must be up to five finite numbers")))?;
                        c[..v.len()].copy_from_slice(&v);
                    }
                    if c[2..].iter().any(|v| *v != 0.0) {
                        return Err(self.err(
                            e,
                            format!("<joint> equality '{name}': polycoef of order above 1 ({} {} {}): loopdyn's couplings are linear", c[2], c[3], c[4]),
                        ));
                    }
                    if c.iter().any(|v| v.abs() > MAX_ANNOTATION_NUMBER) {
                        return Err(self.err(e, format!("<joint> equality '{name}': polycoef beyond ±{MAX_ANNOTATION_NUMBER:e}")));
                    }
                    out.couplings.push(CouplingDesc {
                        joint: j1,
                        offset: c[0],
                        terms: j2.map(|j| vec![(j, c[1])]).unwrap_or_default(),
                        line,
                    });
                }
                other => {
                    return Err(self.err(
                        e,
                        format!("<{other}> equality '{name}': loopdyn reads connect, weld and joint equalities"),
                    ));
                }
            }
        }
        // Two connects between the same bodies (anchors computed at qpos0, so consistent):
        // a hinge about the line through them.
        let mut used = vec![false; connects.len()];
        for a in 0..connects.len() {
            if used[a] {
                continue;
            }
            let c = &connects[a];
            let pair = (a + 1..connects.len()).find(|&b| {
                let d = &connects[b];
                let (l1, l2) = (
                    (d.anchor1 - c.anchor1).norm(),
                    (d.anchor2 - c.anchor2).norm(),
                );
                !used[b]
                    && c.from_anchor == d.from_anchor
                    && d.body1 == c.body1
                    && d.body2 == c.body2
                    && l1 > 1e-9
                    && (l1 - l2).abs() <= 1e-9 * l1
            });
            used[a] = true;
            let (b1, b2) = (&self.bodies[&c.body1], &self.bodies[&c.body2]);
            // Body2's frame seen from body1 at qpos0: both loop frames take body1's orientation.
            let mut r21 = b2.world.rotation.inverse() * b1.world.rotation;
            if let Some(b) = pair.filter(|_| !c.from_anchor) {
                // Sites: the child frame turned so that the axis is the same vector in both.
                let d = &connects[b];
                let (from, to) = (d.anchor1 - c.anchor1, d.anchor2 - c.anchor2);
                r21 = UnitQuaternion::rotation_between(&from, &to).unwrap_or_else(|| {
                    // Opposite: a half turn about any axis across them.
                    let across = from.cross(&if from.x.abs() < 0.9 {
                        Vector3::x()
                    } else {
                        Vector3::y()
                    });
                    UnitQuaternion::from_axis_angle(
                        &Unit::new_normalize(across),
                        std::f64::consts::PI,
                    )
                });
            }
            let parent_pose =
                Pose::from_parts(Translation3::from(c.anchor1), UnitQuaternion::identity());
            let child_pose = Pose::from_parts(Translation3::from(c.anchor2), r21);
            let (kind, axis) = match pair {
                Some(b) => {
                    used[b] = true;
                    let axis = (connects[b].anchor1 - c.anchor1).normalize();
                    (LoopKind::Revolute, axis.into())
                }
                None => (LoopKind::Spherical, [1.0, 0.0, 0.0]),
            };
            out.loops.push(LoopJointDesc {
                name: c.name.clone(),
                kind,
                parent: self.frame(&c.body1, &parent_pose),
                child: self.frame(&c.body2, &child_pose),
                axis,
                line: c.line,
            });
        }
        Ok(())
    }

    /// A connect's or weld's two frames: (body1, frame in body1, body2, frame in body2), from
    /// sites, or from `anchor` / `relpose` and qpos0.
    fn ends(
        &self,
        e: roxmltree::Node,
        class: &str,
        name: &str,
    ) -> Res<(String, Pose, String, Pose, bool)> {
        let tag = e.tag_name().name();
        // A weld with torquescale 0 holds its point only (MuJoCo zeroes the rotation rows).
        let point = tag == "weld" && self.number(e, class, "torquescale")? == Some(0.0);
        if let (Some(s1), s2) = (e.attribute("site1"), e.attribute("site2")) {
            if let Some(a) = ["body1", "body2", "anchor", "relpose"]
                .iter()
                .find(|a| e.attribute(**a).is_some())
            {
                return Err(self.err(
                    e,
                    format!("<{tag}> '{name}' names sites and {a}: give one or the other"),
                ));
            }
            let s2 =
                s2.ok_or_else(|| self.err(e, format!("<{tag}> '{name}' has site1 but no site2")))?;
            let site = |s: &str| {
                self.sites.get(s).ok_or_else(|| {
                    self.err(
                        e,
                        format!("<{tag}> '{name}': '{s}' is not a named site of the model"),
                    )
                })
            };
            let (a, b) = (site(s1)?, site(s2)?);
            return Ok((a.body.clone(), a.pose, b.body.clone(), b.pose, point));
        }
        let body1 = e.attribute("body1").ok_or_else(|| {
            self.err(
                e,
                format!("<{tag}> '{name}' names no body1 (or site1 and site2)"),
            )
        })?;
        let body2 = e.attribute("body2").unwrap_or("world");
        let (b1, b2) = (
            self.body_of(e, "body1", body1)?,
            self.body_of(e, "body2", body2)?,
        );
        let rel = b1.world.inverse() * b2.world;
        if tag == "connect" {
            let anchor = self.vec3(e, class, "anchor")?.unwrap_or_default();
            let p2 = rel.inverse_transform_point(&anchor.into()).coords;
            let at = |v: Vector3<f64>| {
                Pose::from_parts(Translation3::from(v), UnitQuaternion::identity())
            };
            return Ok((body1.into(), at(anchor), body2.into(), at(p2), false));
        }
        // MuJoCo's weld: point relpose.pos of body1 is point `anchor` of body2, and body2 is
        // turned by relpose.quat from body1; without relpose, as they are at qpos0.
        let anchor = self.vec3(e, class, "anchor")?.unwrap_or_default();
        let relpose = self.numbers(e, class, "relpose", 7)?;
        let rel = match relpose {
            Some(r) if r[3..].iter().any(|v| *v != 0.0) => {
                let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    r[3], r[4], r[5], r[6],
                ));
                Pose::from_parts(
                    Translation3::from(Vector3::new(r[0], r[1], r[2]) - q * anchor),
                    q,
                )
            }
            _ => rel,
        };
        if point {
            let at = |v: Vector3<f64>| {
                Pose::from_parts(Translation3::from(v), UnitQuaternion::identity())
            };
            let p1 = rel.transform_point(&anchor.into()).coords;
            return Ok((body1.into(), at(p1), body2.into(), at(anchor), true));
        }
        Ok((body1.into(), rel, body2.into(), Pose::identity(), false))
    }

    /// The joint an actuator drives.
    fn actuator(&self, a: roxmltree::Node) -> Res<String> {
        let tag = a.tag_name().name();
        let name = a.attribute("name").unwrap_or("");
        for t in ["tendon", "site", "body", "cranksite", "slidersite"] {
            if a.attribute(t).is_some() {
                return Err(self.err(
                    a,
                    format!("<{tag}> actuator '{name}' drives a {t}: loopdyn reads actuators of joints (joint=, jointinparent=)"),
                ));
            }
        }
        let joint = a
            .attribute("joint")
            .or(a.attribute("jointinparent"))
            .ok_or_else(|| self.err(a, format!("<{tag}> actuator '{name}' names no joint")))?;
        if !self.joint_names.contains(joint) {
            return Err(self.err(
                a,
                format!("<{tag}> actuator '{name}': '{joint}' is not a joint of the model"),
            ));
        }
        Ok(joint.to_string())
    }
}

/// The pose `fromto` gives (its middle, z along it) and its half length; `None` if its ends
/// coincide.
fn fromto_pose(ft: &[f64]) -> Option<(Pose, f64)> {
    let (a, b) = (
        Vector3::new(ft[0], ft[1], ft[2]),
        Vector3::new(ft[3], ft[4], ft[5]),
    );
    let d = b - a;
    if d.norm() < 1e-12 {
        return None;
    }
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    Some((
        Pose::from_parts(Translation3::from((a + b) / 2.0), rot),
        d.norm() / 2.0,
    ))
}

/// An inertial about `com` (in the link frame) with `inertia` about the centre of mass, axes
/// the link's.
fn inertial_desc(mass: f64, com: Vector3<f64>, i: &Matrix3<f64>) -> InertialDesc {
    InertialDesc {
        mass,
        xyz: com.into(),
        rpy: [0.0; 3],
        inertia: [
            i[(0, 0)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 1)],
            i[(1, 2)],
            i[(2, 2)],
        ],
    }
}

/// A pose as URDF's `xyz` and `rpy` (R = Rz(yaw) Ry(pitch) Rx(roll)).
pub(crate) fn xyz_rpy(p: &Pose) -> ([f64; 3], [f64; 3]) {
    let (r, pi, y) = p.rotation.euler_angles();
    (p.translation.vector.into(), [r, pi, y])
}
