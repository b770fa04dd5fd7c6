//! URDF's `<link>`, `<joint>` and `<material>` elements as urdf-rs's types, from the roxmltree
//! document that [`super::urdf`] parses for its lines and checks.
//!
//! urdf-rs's own `read_from_string` parses the text twice more, with two other XML parsers (to
//! reorder it for serde), taking longer on a large robot than all the rest of the load, and
//! names no line when it refuses one. What it reads, defaults and refuses is read, defaulted
//! and refused here as urdf-rs 0.10 does, with the line of the element at fault. Only
//! un-prefixed elements are URDF: urdf-rs also takes a `<x:joint>` for a joint, which would let
//! an extension's element change the robot. The unit tests read every URDF of the repository
//! both ways and compare the two robots whole.

use roxmltree::Node;
use urdf_rs::{
    Axis, Calibration, Collision, Color, Dynamics, Geometry, Inertia, Inertial, Joint, JointLimit,
    JointType, Link, LinkName, Mass, Material, Mimic, Pose, Robot, SafetyController, Texture, Vec3,
    Vec4, Visual,
};

use super::ModelError;
use super::urdf::Lines;

/// Whether `n` is URDF's element `tag` (un-prefixed).
pub(super) fn is(n: &Node, tag: &str) -> bool {
    n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace().is_none()
}

/// The first child `tag` of `n` (a second is refused before, by `check_values`).
fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| is(c, tag))
}

/// `<robot version>`, which changes what some elements mean. Absent or malformed is 1.0, as
/// urdfdom and urdf-rs take it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Version(u32, u32);

impl Version {
    /// `<origin quat_xyzw>`.
    const QUATERNION: Version = Version(1, 1);
    /// `<limit>`'s omitted bounds unbounded and its values checked; shapes' sizes checked.
    const CHECKED: Version = Version(1, 2);

    fn of(robot: Node) -> Version {
        robot
            .attribute("version")
            .and_then(|v| {
                let (major, minor) = v.trim().split_once('.')?;
                Some(Version(major.parse().ok()?, minor.parse().ok()?))
            })
            .unwrap_or(Version(1, 0))
    }
}

/// Reads the elements of one document.
pub(super) struct Elements<'a> {
    lines: &'a Lines,
    source: &'a str,
    version: Version,
}

impl<'a> Elements<'a> {
    pub(super) fn new(robot: Node, lines: &'a Lines, source: &'a str) -> Self {
        Elements {
            lines,
            source,
            version: Version::of(robot),
        }
    }

    /// The robot as urdf-rs would read it from the document whose root is `robot`, except that
    /// only un-prefixed elements count.
    pub(super) fn robot(&self, robot: Node) -> Result<Robot, ModelError> {
        let of = |tag| robot.children().filter(move |n| is(n, tag));
        Ok(Robot {
            name: robot.attribute("name").unwrap_or_default().to_string(),
            version: robot.attribute("version").map(str::to_string),
            links: of("link").map(|n| self.link(n)).collect::<Result<_, _>>()?,
            joints: of("joint")
                .map(|n| self.joint(n))
                .collect::<Result<_, _>>()?,
            materials: of("material")
                .map(|n| {
                    let what = format!("material '{}'", n.attribute("name").unwrap_or("?"));
                    self.material(n, &what)
                })
                .collect::<Result<_, _>>()?,
        })
    }

    fn refuse(&self, node: Node, why: String) -> ModelError {
        ModelError::at(self.source, self.lines.of(node), why)
    }

    fn text(&self, node: Node, what: &str, attr: &str) -> Result<String, ModelError> {
        node.attribute(attr).map(str::to_string).ok_or_else(|| {
            let tag = node.tag_name().name();
            self.refuse(node, format!("{what}: <{tag}> has no '{attr}' attribute"))
        })
    }

    fn element<'n, 'i>(
        &self,
        parent: Node<'n, 'i>,
        what: &str,
        tag: &str,
    ) -> Result<Node<'n, 'i>, ModelError> {
        child(parent, tag).ok_or_else(|| {
            let p = parent.tag_name().name();
            self.refuse(parent, format!("{what}: <{p}> has no <{tag}>"))
        })
    }

    /// One number, as urdf-rs parses it: spaces around it allowed, `NaN` and `inf` numbers.
    fn number(&self, node: Node, what: &str, attr: &str) -> Result<Option<f64>, ModelError> {
        let Some(text) = node.attribute(attr) else {
            return Ok(None);
        };
        text.trim().parse().map(Some).map_err(|_| {
            let tag = node.tag_name().name();
            self.refuse(
                node,
                format!("{what}: <{tag} {attr}=\"{text}\"> must be a number"),
            )
        })
    }

    fn required(&self, node: Node, what: &str, attr: &str) -> Result<f64, ModelError> {
        self.number(node, what, attr)?.ok_or_else(|| {
            let tag = node.tag_name().name();
            self.refuse(node, format!("{what}: <{tag}> has no '{attr}' attribute"))
        })
    }

    /// `N` numbers, separated by spaces. urdf-rs drops the words that are not numbers before it
    /// counts them; `check_values` has refused those already, so the strict reading here is
    /// the same.
    fn numbers<const N: usize>(
        &self,
        node: Node,
        what: &str,
        attr: &str,
    ) -> Result<Option<[f64; N]>, ModelError> {
        let Some(text) = node.attribute(attr) else {
            return Ok(None);
        };
        let mut out = [0.0; N];
        let mut words = text.split_whitespace();
        for v in out.iter_mut() {
            match words.next().map(str::parse) {
                Some(Ok(x)) => *v = x,
                _ => return Err(self.not_numbers::<N>(node, what, attr, text)),
            }
        }
        if words.next().is_some() {
            return Err(self.not_numbers::<N>(node, what, attr, text));
        }
        Ok(Some(out))
    }

    fn not_numbers<const N: usize>(
        &self,
        node: Node,
        what: &str,
        attr: &str,
        text: &str,
    ) -> ModelError {
        let tag = node.tag_name().name();
        self.refuse(
            node,
            format!("{what}: <{tag} {attr}=\"{text}\"> must be {N} numbers"),
        )
    }

    /// `parent`'s `<origin>`, zero where it states nothing.
    fn pose(&self, parent: Node, what: &str) -> Result<Pose, ModelError> {
        let Some(o) = child(parent, "origin") else {
            return Ok(Pose::default());
        };
        let xyz = self.numbers::<3>(o, what, "xyz")?.unwrap_or_default();
        let mut rpy = self.numbers::<3>(o, what, "rpy")?;
        // Before 1.1 a quaternion is not URDF, and urdfdom ignores it.
        if self.version >= Version::QUATERNION && o.attribute("quat_xyzw").is_some() {
            if rpy.is_some() {
                return Err(self.refuse(
                    o,
                    format!(
                        "{what}: <origin> has both rpy and quat_xyzw: give the orientation once"
                    ),
                ));
            }
            let q = self.numbers::<4>(o, what, "quat_xyzw")?.unwrap_or_default();
            rpy = Some(quaternion_rpy(q));
        }
        Ok(Pose {
            xyz: Vec3(xyz),
            rpy: Vec3(rpy.unwrap_or_default()),
        })
    }

    fn link(&self, node: Node) -> Result<Link, ModelError> {
        let name = self.text(node, "a <link>", "name")?;
        let what = &format!("link '{name}'");
        let inertial = match child(node, "inertial") {
            None => Inertial::default(),
            Some(i) => {
                let m = self.element(i, what, "mass")?;
                let t = self.element(i, what, "inertia")?;
                let moment = |attr| self.required(t, what, attr);
                Inertial {
                    origin: self.pose(i, what)?,
                    mass: Mass {
                        value: self.required(m, what, "value")?,
                    },
                    inertia: Inertia {
                        ixx: moment("ixx")?,
                        ixy: moment("ixy")?,
                        ixz: moment("ixz")?,
                        iyy: moment("iyy")?,
                        iyz: moment("iyz")?,
                        izz: moment("izz")?,
                    },
                }
            }
        };
        let of = |tag| node.children().filter(move |n| is(n, tag));
        let visual = of("visual")
            .map(|v| {
                Ok(Visual {
                    name: v.attribute("name").map(str::to_string),
                    origin: self.pose(v, what)?,
                    geometry: self.geometry(v, what)?,
                    material: child(v, "material")
                        .map(|m| self.material(m, what))
                        .transpose()?,
                })
            })
            .collect::<Result<_, ModelError>>()?;
        let collision = of("collision")
            .map(|c| {
                Ok(Collision {
                    name: c.attribute("name").map(str::to_string),
                    origin: self.pose(c, what)?,
                    geometry: self.geometry(c, what)?,
                })
            })
            .collect::<Result<_, ModelError>>()?;
        Ok(Link {
            name,
            inertial,
            visual,
            collision,
        })
    }

    fn material(&self, node: Node, what: &str) -> Result<Material, ModelError> {
        Ok(Material {
            name: self.text(node, what, "name")?,
            color: child(node, "color")
                .map(|c| {
                    let rgba = self.numbers::<4>(c, what, "rgba")?;
                    let rgba = rgba.ok_or_else(|| {
                        self.refuse(c, format!("{what}: <color> has no 'rgba' attribute"))
                    })?;
                    Ok(Color { rgba: Vec4(rgba) })
                })
                .transpose()?,
            texture: child(node, "texture")
                .map(|t| {
                    Ok(Texture {
                        filename: self.text(t, what, "filename")?,
                    })
                })
                .transpose()?,
        })
    }

    /// `parent`'s `<geometry>`: exactly one shape, as serde reads an enum.
    fn geometry(&self, parent: Node, what: &str) -> Result<Geometry, ModelError> {
        let g = self.element(parent, what, "geometry")?;
        let one_shape = || {
            self.refuse(
                g,
                format!("{what}: <geometry> must hold one shape (box, cylinder, capsule, sphere or mesh)"),
            )
        };
        let mut shapes = g
            .children()
            .filter(|n| n.is_element() && n.tag_name().namespace().is_none());
        let (Some(shape), None) = (shapes.next(), shapes.next()) else {
            return Err(one_shape());
        };
        if g.children()
            .any(|n| n.is_text() && !n.text().unwrap_or("").trim().is_empty())
        {
            return Err(one_shape());
        }
        let tag = shape.tag_name().name();
        let dimension = |attr| self.required(shape, what, attr);
        let geometry = match tag {
            "box" => Geometry::Box {
                size: Vec3(self.numbers::<3>(shape, what, "size")?.ok_or_else(|| {
                    self.refuse(shape, format!("{what}: <box> has no 'size' attribute"))
                })?),
            },
            "cylinder" => Geometry::Cylinder {
                radius: dimension("radius")?,
                length: dimension("length")?,
            },
            "capsule" => Geometry::Capsule {
                radius: dimension("radius")?,
                length: dimension("length")?,
            },
            "sphere" => Geometry::Sphere {
                radius: dimension("radius")?,
            },
            "mesh" => Geometry::Mesh {
                filename: self.text(shape, what, "filename")?,
                scale: self.numbers::<3>(shape, what, "scale")?.map(Vec3),
            },
            _ => {
                return Err(self.refuse(
                    shape,
                    format!("{what}: <{tag}> is not a shape URDF has (box, cylinder, capsule, sphere or mesh)"),
                ));
            }
        };
        if self.version >= Version::CHECKED {
            let sizes: &[f64] = match &geometry {
                Geometry::Box { size } => &size.0,
                Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
                    &[*radius, *length]
                }
                Geometry::Sphere { radius } => &[*radius],
                Geometry::Mesh { .. } => &[],
            };
            if sizes.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(self.refuse(
                    shape,
                    format!("{what}: <{tag}>'s sizes must be positive and finite (URDF 1.2)"),
                ));
            }
        }
        Ok(geometry)
    }

    fn joint(&self, node: Node) -> Result<Joint, ModelError> {
        let name = self.text(node, "a <joint>", "name")?;
        let what = &format!("joint '{name}'");
        let joint_type = match self.text(node, what, "type")?.as_str() {
            "revolute" => JointType::Revolute,
            "continuous" => JointType::Continuous,
            "prismatic" => JointType::Prismatic,
            "fixed" => JointType::Fixed,
            "floating" => JointType::Floating,
            "planar" => JointType::Planar,
            "spherical" => JointType::Spherical,
            other => {
                return Err(self.refuse(
                    node,
                    format!("{what} has type '{other}', which is not a URDF joint type (revolute, continuous, prismatic, fixed, floating, planar)"),
                ));
            }
        };
        let link = |tag| {
            Ok(LinkName {
                link: self.text(self.element(node, what, tag)?, what, "link")?,
            })
        };
        Ok(Joint {
            joint_type,
            origin: self.pose(node, what)?,
            parent: link("parent")?,
            child: link("child")?,
            axis: match child(node, "axis") {
                None => Axis::default(),
                Some(a) => Axis {
                    xyz: Vec3(self.numbers::<3>(a, what, "xyz")?.ok_or_else(|| {
                        self.refuse(a, format!("{what}: <axis> has no 'xyz' attribute"))
                    })?),
                },
            },
            limit: match child(node, "limit") {
                None => JointLimit::default(),
                Some(l) => self.limit(l, what)?,
            },
            calibration: child(node, "calibration")
                .map(|c| {
                    Ok(Calibration {
                        rising: self.number(c, what, "rising")?,
                        falling: self.number(c, what, "falling")?,
                    })
                })
                .transpose()?,
            dynamics: child(node, "dynamics")
                .map(|d| {
                    Ok(Dynamics {
                        damping: self.number(d, what, "damping")?.unwrap_or(0.0),
                        friction: self.number(d, what, "friction")?.unwrap_or(0.0),
                    })
                })
                .transpose()?,
            mimic: child(node, "mimic")
                .map(|m| {
                    Ok(Mimic {
                        joint: self.text(m, what, "joint")?,
                        multiplier: self.number(m, what, "multiplier")?,
                        offset: self.number(m, what, "offset")?,
                    })
                })
                .transpose()?,
            safety_controller: child(node, "safety_controller")
                .map(|s| {
                    Ok(SafetyController {
                        soft_lower_limit: self.number(s, what, "soft_lower_limit")?.unwrap_or(0.0),
                        soft_upper_limit: self.number(s, what, "soft_upper_limit")?.unwrap_or(0.0),
                        k_position: self.number(s, what, "k_position")?.unwrap_or(0.0),
                        k_velocity: self.required(s, what, "k_velocity")?,
                    })
                })
                .transpose()?,
            name,
        })
    }

    /// `<limit>`: before URDF 1.2 a bound not stated is 0, `velocity` is required and the 1.2
    /// attributes mean nothing; from 1.2 on, a bound not stated is no bound and every value is
    /// checked.
    fn limit(&self, l: Node, what: &str) -> Result<JointLimit, ModelError> {
        if self.version < Version::CHECKED {
            return Ok(JointLimit {
                lower: self.number(l, what, "lower")?.unwrap_or(0.0),
                upper: self.number(l, what, "upper")?.unwrap_or(0.0),
                effort: self.number(l, what, "effort")?.unwrap_or(0.0),
                velocity: self.required(l, what, "velocity")?,
                ..JointLimit::default()
            });
        }
        let value = |attr| match self.number(l, what, attr)? {
            Some(v) if v.is_nan() => Err(self.refuse(
                l,
                format!("{what}: <limit {attr}> is NaN, which URDF 1.2 does not allow"),
            )),
            v => Ok(v),
        };
        let (lower, upper) = (value("lower")?, value("upper")?);
        if let (Some(lo), Some(hi)) = (lower, upper)
            && hi < lo
        {
            return Err(self.refuse(l, format!("{what}: <limit> upper {hi} is below lower {lo}")));
        }
        let bound = |attr| match value(attr)? {
            Some(v) if v < 0.0 => Err(self.refuse(
                l,
                format!(
                    "{what}: <limit {attr}=\"{v}\"> is negative, which URDF 1.2 does not allow"
                ),
            )),
            v => Ok(v),
        };
        let (effort, velocity) = (bound("effort")?, bound("velocity")?);
        let (acceleration, deceleration, jerk) = (
            bound("acceleration")?,
            bound("deceleration")?,
            bound("jerk")?,
        );
        let inf = f64::INFINITY;
        Ok(JointLimit {
            lower: lower.unwrap_or(-inf),
            upper: upper.unwrap_or(inf),
            effort: effort.unwrap_or(inf),
            velocity: velocity.unwrap_or(inf),
            acceleration: acceleration.unwrap_or(inf),
            // Stopping as hard as starting, unless stated.
            deceleration: deceleration.or(acceleration).unwrap_or(inf),
            jerk: jerk.unwrap_or(inf),
        })
    }
}

/// Roll, pitch and yaw of the quaternion (x, y, z, w), as urdfdom's `Rotation::getRPY` gives
/// them (urdf-rs follows it): a pitch within 1e-5 of ±π/2 is taken as ±π/2, the roll then 0.
fn quaternion_rpy([x, y, z, w]: [f64; 4]) -> [f64; 3] {
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    // A zero (or not finite) quaternion is no turn.
    let [x, y, z, w] = if norm > 0.0 {
        [x / norm, y / norm, z / norm, w / norm]
    } else {
        [0.0, 0.0, 0.0, 1.0]
    };
    let sin_pitch = -2.0 * (x * z - w * y);
    let half_pi = std::f64::consts::FRAC_PI_2;
    if sin_pitch <= -0.99999 {
        [0.0, -half_pi, 2.0 * x.atan2(-y)]
    } else if sin_pitch >= 0.99999 {
        [0.0, half_pi, 2.0 * (-x).atan2(y)]
    } else {
        let (xx, yy, zz, ww) = (x * x, y * y, z * z, w * w);
        [
            (2.0 * (y * z + w * x)).atan2(ww - xx - yy + zz),
            sin_pitch.asin(),
            (2.0 * (x * y + w * z)).atan2(ww + xx - yy - zz),
        ]
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::super::urdf::{Lines, read_robot};
    use super::*;

    /// loopdyn's reading of `text` into urdf-rs's types.
    fn ours(text: &str) -> Result<Robot, ModelError> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| ModelError::at("t.urdf", e.pos().row, e.to_string()))?;
        read_robot(&doc, &Lines::new(text), "t.urdf")
    }

    /// urdf-rs's, on a thread with room for its recursive parsers (a corpus file nests 14 000
    /// elements).
    fn theirs(text: &str) -> Result<Robot, String> {
        let text = text.to_string();
        std::thread::Builder::new()
            .stack_size(256 << 20)
            .spawn(move || urdf_rs::read_from_string(&text).map_err(|e| e.to_string()))
            .unwrap()
            .join()
            .unwrap()
    }

    /// Where the two robots' values differ, if they do, by their debug text: it has every field
    /// of every type, and a float's shortest text that reads back as it (so equal text is an
    /// equal value, -0 told from 0).
    fn differ(a: &Robot, b: &Robot) -> Option<String> {
        if format!("{a:?}") == format!("{b:?}") {
            return None;
        }
        let (a, b) = (format!("{a:#?}"), format!("{b:#?}"));
        let (mut x, mut y) = (a.lines(), b.lines());
        let mut path = Vec::new();
        loop {
            match (x.next(), y.next()) {
                (None, None) => return None,
                (l, r) if l == r => {
                    let l = l.unwrap();
                    let depth = l.len() - l.trim_start().len();
                    path.truncate(depth / 4);
                    path.push(l.trim().to_string());
                }
                (l, r) => {
                    return Some(format!(
                        "after {}: loopdyn {l:?}, urdf-rs {r:?}",
                        path.join(" ")
                    ));
                }
            }
        }
    }

    fn urdfs(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                urdfs(&p, out);
            } else if p.extension().is_some_and(|x| x == "urdf") {
                out.push(p);
            }
        }
    }

    #[test]
    fn every_urdf_of_the_repository_reads_as_urdf_rs_reads_it() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        urdfs(&root.join("urdf"), &mut files);
        urdfs(&root.join("tests"), &mut files);
        files.sort();
        let mut read = 0;
        for f in &files {
            let name = f.strip_prefix(root).unwrap().display().to_string();
            let text = String::from_utf8_lossy(&std::fs::read(f).unwrap()).into_owned();
            match (ours(&text), theirs(&text)) {
                (Ok(a), Ok(b)) => {
                    if let Some(d) = differ(&a, &b) {
                        panic!("{name}: {d}");
                    }
                    read += 1;
                }
                (Err(_), Err(_)) => {}
                (Ok(_), Err(e)) => panic!("{name}: urdf-rs refuses it ({e}), loopdyn reads it"),
                // The one check before the values that urdf-rs has not.
                (Err(e), Ok(_)) => assert!(
                    e.message.contains("nested deeper"),
                    "{name}: loopdyn refuses it ({e}), urdf-rs reads it"
                ),
            }
        }
        // The robots under urdf/ and tests/urdfplus, tests/mixed_joints.urdf, and the corpus's
        // values beyond loopdyn's ranges (which the reader refuses after this).
        assert!(read >= 15, "{read} of {} files read", files.len());
    }

    /// The robot `r` with link `a`, the element(s) of `line3` all on line 3, and `version`
    /// (empty, or an attribute).
    fn case(version: &str, line3: &str) -> String {
        format!("<robot name=\"r\" {version}>\n<link name=\"a\"/>\n{line3}\n</robot>\n")
    }

    /// A link `b` holding `inside`, and a joint `j` from `a` to it holding `joint` (its type
    /// `kind`).
    fn link_joint(inside: &str, kind: &str, joint: &str) -> String {
        format!(
            r#"<link name="b">{inside}</link><joint name="j" type="{kind}"><parent link="a"/><child link="b"/>{joint}</joint>"#
        )
    }

    const INERTIAL: &str = r#"<inertial><origin xyz="0.1 0 0" rpy="0 0.5 0"/><mass value="2"/><inertia ixx="1" ixy="0.1" ixz="0" iyy="2" iyz="0" izz="3"/></inertial>"#;

    const VERSIONS: [&str; 8] = [
        "",
        r#"version="1.0""#,
        r#"version="1.1""#,
        r#"version=" 1.2 ""#,
        r#"version="1.10""#,
        r#"version="2.0""#,
        r#"version="1""#,
        r#"version="a.b""#,
    ];

    #[test]
    fn what_urdf_rs_reads_loopdyn_reads_the_same() {
        let joints = [
            "",
            r#"<origin xyz="1 2 3" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>"#,
            r#"<origin xyz=" 1	2
3 "/><axis xyz="0 1 -1"/>"#,
            r#"<origin/><limit velocity="2"/>"#,
            r#"<limit lower="-1" upper="2" effort="3" velocity="4"/>"#,
            r#"<limit lower="-1" upper="2" effort="3" velocity="4" acceleration="5" deceleration="6" jerk="7"/>"#,
            r#"<limit velocity="1" acceleration="5"/>"#,
            r#"<limit velocity="1" deceleration="6"/>"#,
            r#"<limit lower="-inf" upper="inf" velocity="1e3"/>"#,
            r#"<dynamics/><mimic joint="k"/><calibration/>"#,
            r#"<dynamics damping=" 0.5 "/><mimic joint="k" multiplier="-2"/><calibration rising="0.5"/>"#,
            r#"<dynamics damping="1" friction="2"/><mimic joint="k" multiplier="2" offset="0.25"/><calibration rising="1" falling="2"/>"#,
            r#"<safety_controller k_velocity="1"/>"#,
            r#"<safety_controller soft_lower_limit="-1" soft_upper_limit="1" k_position="10" k_velocity="1"/>"#,
            r#"<origin quat_xyzw="0.5 0.5 0.5 0.5"/>"#,
            r#"<origin xyz="1 0 0" quat_xyzw="0.1 -0.2 0.3 0.9"/>"#,
            r#"<origin quat_xyzw="0 0.7071067811865476 0 0.7071067811865476"/>"#,
            r#"<origin quat_xyzw="0 -0.70710 0 0.70711"/>"#,
            r#"<origin quat_xyzw="0 0 0 0"/>"#,
            r#"<origin quat_xyzw="-2 0 0 -2"/>"#,
            r#"<origin xyz="+1 .5 5." rpy="-0 1e-3 -1E2"/><axis xyz="NaN inf -inf"/>"#,
            "<!-- a comment --><foo bar=\"baz\"/>text<loop:x xmlns:loop=\"l\"/>",
        ];
        let links = [
            "",
            INERTIAL,
            r#"<inertial><mass value=" NaN "/><inertia ixx="-1" ixy="0" ixz="0" iyy="1e308" iyz="0" izz="inf"/></inertial>"#,
            r#"<inertial><origin quat_xyzw="0 0 1 1"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
            r#"<visual><geometry><box size="1 2 3"/></geometry></visual>"#,
            r#"<visual name="v"><origin xyz="1 0 0" quat_xyzw="0 0 0 1"/><geometry><cylinder radius="1" length="2"/></geometry><material name="m"/></visual>"#,
            r#"<visual><geometry> <sphere radius="1"/> </geometry><material name="m"><color rgba="1 0 0 1"/><texture filename="t.png"/></material></visual><visual><geometry><capsule radius="1" length="2"/></geometry></visual>"#,
            r#"<collision name="c"><geometry><mesh filename="a.stl"/></geometry></collision><collision><origin rpy="0 0 1"/><geometry><mesh filename="b.dae" scale="1 2 3"/></geometry></collision>"#,
            r#"<visual><geometry><sphere radius="0"/></geometry></visual><collision><geometry><box size="1 -1 1"/></geometry></collision>"#,
            r#"<collision><geometry><!-- c --><cylinder radius="inf" length="NaN"/></geometry></collision>"#,
            "<sensor name=\"s\"><origin xyz=\"1 1 1\"/></sensor>text",
        ];
        let materials = [
            "",
            r#"<material name="blue"><color rgba="0 0 0.8 1"/></material>"#,
            r#"<material name="t"><texture filename="x.png"/></material><material name="e"/>"#,
        ];
        let kinds = [
            "revolute",
            "continuous",
            "prismatic",
            "fixed",
            "floating",
            "planar",
            "spherical",
        ];
        let mut cases = Vec::new();
        for v in VERSIONS {
            for (k, j) in joints.iter().enumerate() {
                let l = links[k % links.len()];
                let m = materials[k % materials.len()];
                cases.push(case(v, &format!("{}{m}", link_joint(l, kinds[k % 7], j))));
            }
            for l in links {
                cases.push(case(v, &link_joint(l, "fixed", "")));
            }
        }
        cases.push(
            r#"<robot><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#.into(),
        );
        let mut read = 0;
        for text in &cases {
            match (ours(text), theirs(text)) {
                (Ok(a), Ok(b)) => {
                    if let Some(d) = differ(&a, &b) {
                        panic!("{text}\n{d}");
                    }
                    read += 1;
                }
                // 1.2's checks of shapes; the next test says how each refusal reads.
                (Err(_), Err(_)) => {}
                (a, b) => panic!("{text}\nloopdyn: {a:?}\nurdf-rs: {b:?}"),
            }
        }
        assert!(read > cases.len() * 9 / 10, "{read} of {}", cases.len());
    }

    #[test]
    fn what_urdf_rs_refuses_loopdyn_refuses_with_the_line_and_element() {
        let v12 = r#"version="1.2""#;
        let v11 = r#"version="1.1""#;
        let joint = |j: &str| link_joint("", "revolute", j);
        let link = |l: &str| link_joint(l, "fixed", "");
        let refused = [
            (
                "",
                link_joint("", "hinge", ""),
                "joint 'j' has type 'hinge'",
            ),
            ("", link_joint("", " revolute", ""), "type ' revolute'"),
            ("", link_joint("", "Revolute", ""), "type 'Revolute'"),
            (
                "",
                r#"<link name="b"/><joint name="j"><parent link="a"/><child link="b"/></joint>"#
                    .into(),
                "joint 'j': <joint> has no 'type'",
            ),
            (
                "",
                r#"<link name="b"/><joint name="j" type="fixed"><child link="b"/></joint>"#.into(),
                "joint 'j': <joint> has no <parent>",
            ),
            (
                "",
                r#"<link name="b"/><joint name="j" type="fixed"><parent link="a"/></joint>"#.into(),
                "joint 'j': <joint> has no <child>",
            ),
            (
                "",
                joint(r#"<limit lower="0" upper="1"/>"#),
                "joint 'j': <limit> has no 'velocity'",
            ),
            (
                "",
                joint(r#"<limit velocity="x"/>"#),
                r#"<limit velocity="x"> must be a number"#,
            ),
            ("", joint("<axis/>"), "joint 'j': <axis> has no 'xyz'"),
            ("", joint(r#"<axis xyz="0 0 1 0"/>"#), "3 numbers"),
            ("", joint("<mimic/>"), "<mimic> has no 'joint'"),
            (
                "",
                joint(r#"<calibration rising="up"/>"#),
                r#"<calibration rising="up">"#,
            ),
            (
                "",
                joint("<safety_controller/>"),
                "<safety_controller> has no 'k_velocity'",
            ),
            (
                "",
                joint(r#"<safety_controller k_velocity="1" k_position="x"/>"#),
                "k_position",
            ),
            ("", joint(r#"<dynamics friction="1 2"/>"#), "a number"),
            (
                "",
                joint(r#"<origin xyz="0 0 0"/><origin xyz="0 0 1"/>"#),
                "second <origin>",
            ),
            (
                "",
                link(
                    r#"<inertial><mass/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
                ),
                "link 'b': <mass> has no 'value'",
            ),
            (
                "",
                link(
                    r#"<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"/></inertial>"#,
                ),
                "<inertia> has no 'izz'",
            ),
            (
                "",
                link(
                    r#"<inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
                ),
                "<inertial> has no <mass>",
            ),
            (
                "",
                link("<visual/>"),
                "link 'b': <visual> has no <geometry>",
            ),
            (
                "",
                link("<collision><geometry/></collision>"),
                "<geometry> must hold one shape",
            ),
            (
                "",
                link(
                    r#"<visual><geometry><box size="1 1 1"/><sphere radius="1"/></geometry></visual>"#,
                ),
                "one shape",
            ),
            (
                "",
                link(r#"<visual><geometry>box<box size="1 1 1"/></geometry></visual>"#),
                "one shape",
            ),
            (
                "",
                link("<visual><geometry><cone/></geometry></visual>"),
                "<cone> is not a shape",
            ),
            (
                "",
                link("<visual><geometry><box/></geometry></visual>"),
                "<box> has no 'size'",
            ),
            (
                "",
                link(r#"<visual><geometry><cylinder radius="1"/></geometry></visual>"#),
                "<cylinder> has no 'length'",
            ),
            (
                "",
                link(r#"<visual><geometry><capsule length="1"/></geometry></visual>"#),
                "<capsule> has no 'radius'",
            ),
            (
                "",
                link("<visual><geometry><mesh/></geometry></visual>"),
                "<mesh> has no 'filename'",
            ),
            (
                "",
                link(r#"<visual><geometry><mesh filename="m" scale="1"/></geometry></visual>"#),
                "3 numbers",
            ),
            (
                "",
                link(r#"<visual><geometry><sphere radius="1"/></geometry><material/></visual>"#),
                "<material> has no 'name'",
            ),
            (
                "",
                link(
                    r#"<visual><geometry><sphere radius="1"/></geometry><material name="m"><color/></material></visual>"#,
                ),
                "<color> has no 'rgba'",
            ),
            (
                "",
                link(
                    r#"<visual><geometry><sphere radius="1"/></geometry><material name="m"><texture/></material></visual>"#,
                ),
                "<texture> has no 'filename'",
            ),
            (
                "",
                format!(
                    r#"{}<material><color rgba="1 1 1 1"/></material>"#,
                    link("")
                ),
                "<material> has no 'name'",
            ),
            (
                "",
                format!(
                    r#"{}<material name="m"><color rgba="1 1 1"/></material>"#,
                    link("")
                ),
                "material 'm': <color rgba=\"1 1 1\"> must be 4 numbers",
            ),
            (
                "",
                format!(
                    r#"{}<material name="m"><color rgba="1 1 1 1"/><color rgba="1 1 1 1"/></material>"#,
                    link("")
                ),
                "second <color>",
            ),
            (
                v11,
                joint(r#"<origin rpy="0 0 0" quat_xyzw="0 0 0 1"/>"#),
                "both rpy and quat_xyzw",
            ),
            (
                v11,
                joint(r#"<origin quat_xyzw="0 0 1"/>"#),
                "must be 4 numbers",
            ),
            (
                v11,
                link(
                    r#"<visual><origin quat_xyzw="a b c d"/><geometry><sphere radius="1"/></geometry></visual>"#,
                ),
                "quat_xyzw",
            ),
            (
                v12,
                joint(r#"<limit effort="-1"/>"#),
                "<limit effort=\"-1\"> is negative",
            ),
            (v12, joint(r#"<limit velocity="-1"/>"#), "negative"),
            (v12, joint(r#"<limit acceleration="-1"/>"#), "negative"),
            (v12, joint(r#"<limit deceleration="-1"/>"#), "negative"),
            (v12, joint(r#"<limit jerk="-1"/>"#), "negative"),
            (
                v12,
                joint(r#"<limit lower="1" upper="0"/>"#),
                "upper 0 is below lower 1",
            ),
            (
                v12,
                joint(r#"<limit lower="NaN"/>"#),
                "<limit lower> is NaN",
            ),
            (v12, joint(r#"<limit jerk="NaN"/>"#), "NaN"),
            (
                v12,
                joint(r#"<limit acceleration="fast"/>"#),
                "must be a number",
            ),
            (
                v12,
                link(r#"<visual><geometry><sphere radius="0"/></geometry></visual>"#),
                "<sphere>'s sizes must be positive",
            ),
            (
                v12,
                link(r#"<visual><geometry><box size="1 0 1"/></geometry></visual>"#),
                "<box>'s sizes",
            ),
            (
                v12,
                link(
                    r#"<collision><geometry><cylinder radius="1" length="-2"/></geometry></collision>"#,
                ),
                "<cylinder>'s sizes",
            ),
            (
                v12,
                link(
                    r#"<collision><geometry><capsule radius="inf" length="1"/></geometry></collision>"#,
                ),
                "<capsule>'s sizes",
            ),
        ];
        for (v, line3, why) in &refused {
            let text = case(v, line3);
            assert!(theirs(&text).is_err(), "urdf-rs reads {text}");
            match ours(&text) {
                Ok(_) => panic!("loopdyn reads {text}"),
                Err(e) => assert!(
                    e.line == Some(3) && e.message.contains(why),
                    "{text}\n{e} (wanted line 3 and {why:?})"
                ),
            }
        }
    }

    /// The robots of the repository (`five_link`, the URDF+ files, ...), each changed in one
    /// place at a time: every attribute dropped, every attribute's value replaced (by a value
    /// from a list of bad and edge ones, in turn), every element dropped, every `rpy` given as a
    /// quaternion; each under URDF 1.0, 1.1 or 1.2 in turn. Both read it the same, or both
    /// refuse it.
    #[test]
    fn one_change_at_a_time_reads_as_urdf_rs_reads_it() {
        const VALUES: [&str; 16] = [
            "", " ", "abc", "NaN", "inf", "-inf", "-1", "0", "1 2", "1 2 3", "1 2 3 4", "1e400",
            " 2 ", "0x10", "1,5", "floating",
        ];
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        urdfs(&root.join("urdf"), &mut files);
        urdfs(&root.join("tests/urdfplus"), &mut files);
        files.push(root.join("tests/mixed_joints.urdf"));
        files.sort();
        let (mut same, mut refused) = (0, 0);
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            let doc = roxmltree::Document::parse(&text).unwrap();
            let mut changes: Vec<(std::ops::Range<usize>, String)> = Vec::new();
            for (k, a) in doc
                .descendants()
                .flat_map(|n| n.attributes())
                .filter(|a| a.namespace().is_none())
                .enumerate()
            {
                changes.push((a.range(), String::new()));
                changes.push((a.range_value(), VALUES[k % VALUES.len()].to_string()));
                if a.name() == "rpy" {
                    let q = format!("quat_xyzw=\"{} 1\"", a.value());
                    changes.push((a.range(), q));
                }
            }
            for n in doc.root_element().descendants().skip(1) {
                if n.is_element() {
                    changes.push((n.range(), String::new()));
                }
            }
            let robot = text.find("<robot ").unwrap() + "<robot ".len();
            for (k, (range, by)) in changes.iter().enumerate() {
                let mut t = text.clone();
                t.replace_range(range.clone(), by);
                // Before the robot's attributes, so that the ranges hold.
                let version = ["", "version=\"1.1\" ", "version=\"1.2\" "][k % 3];
                t.insert_str(robot, version);
                let case = || format!("{}, {range:?} by {by:?} {version}", f.display());
                let theirs = urdf_rs::read_from_string(&t).map_err(|e| e.to_string());
                match (ours(&t), theirs) {
                    (Ok(a), Ok(b)) => {
                        if let Some(d) = differ(&a, &b) {
                            panic!("{}: {d}", case());
                        }
                        same += 1;
                    }
                    (Err(_), Err(_)) => refused += 1,
                    (Ok(_), Err(e)) => panic!("{}: urdf-rs refuses it ({e})", case()),
                    (Err(e), Ok(_)) => panic!("{}: only loopdyn refuses it ({e})", case()),
                }
            }
        }
        assert!(
            same > 2000 && refused > 2000,
            "{same} read, {refused} refused"
        );
    }
}
