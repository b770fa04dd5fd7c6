//! The loop-closure annotation: elements in the namespace [`NAMESPACE`] that URDF tools ignore,
//! so the file stays valid URDF for urdfdom, robot_state_publisher and urdf-rs.
//!
//! ```xml
//! <robot name="five_link" xmlns:loop="https://github.com/loopdyn/urdf-loop">
//!   <loop:loop_joint name="cut35" type="revolute">      <!-- revolute | prismatic | spherical | fixed -->
//!     <loop:parent link="link3" xyz="1 0 0" rpy="0 0 0"/>
//!     <loop:child  link="link5" xyz="1 0 0" rpy="0 0 0"/>
//!     <loop:axis xyz="0 -1 0"/>                          <!-- in the parent frame -->
//!   </loop:loop_joint>
//!   <loop:actuated joints="joint1 joint2 joint4"/>
//!   <loop:coupling joint="joint3" offset="6.283185307179586">   <!-- q3 = offset + Σ c·q -->
//!     <loop:term joint="joint2" coefficient="-1"/> <loop:term joint="joint4" coefficient="1"/>
//!   </loop:coupling>
//!   <!-- optional: the assembled configuration Newton starts from (default: all zero) -->
//!   <loop:reference>
//!     <loop:position joint="joint2" value="1.5707963267948966"/>
//!   </loop:reference>
//!   <!-- optional: drive terms URDF has no element for (friction is <dynamics>) -->
//!   <loop:drive joint="joint1" armature="0.012" offset="0.3"/>
//! </robot>
//! ```
//! urdf-rs drops unknown elements, so they are read here with roxmltree from the same text.
//! Names are checked against the URDF later, when the model is built (`loops.rs`).

use super::urdf::Lines;
use super::{MAX_ANNOTATION_NUMBER, ModelError};

pub const NAMESPACE: &str = "https://github.com/loopdyn/urdf-loop";

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum LoopKind {
    /// Rotation about `axis` free, everything else fixed (5 constraints).
    Revolute,
    /// Translation along `axis` free (5 constraints).
    Prismatic,
    /// All rotations free (3 constraints).
    Spherical,
    /// Nothing free (6 constraints).
    Fixed,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LoopFrame {
    pub(crate) link: String,
    pub(crate) xyz: [f64; 3],
    pub(crate) rpy: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LoopJointDesc {
    pub(crate) name: String,
    pub(crate) kind: LoopKind,
    pub(crate) parent: LoopFrame,
    pub(crate) child: LoopFrame,
    /// Unit vector in the parent frame.
    pub(crate) axis: [f64; 3],
    pub(crate) line: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CouplingDesc {
    pub(crate) joint: String,
    pub(crate) offset: f64,
    pub(crate) terms: Vec<(String, f64)>,
    pub(crate) line: u32,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct Annotation {
    pub(crate) loops: Vec<LoopJointDesc>,
    /// `None`: no `<loop:actuated>`; every joint that is not coupled or mimic is actuated.
    pub(crate) actuated: Option<(Vec<String>, u32)>,
    pub(crate) couplings: Vec<CouplingDesc>,
    /// Joint positions of an assembled configuration: `(joint, value, line)`.
    pub(crate) reference: Vec<(String, f64, u32)>,
    pub(crate) drives: Vec<DriveAnnotation>,
}

/// `<loop:drive joint armature offset>`: the drive terms URDF has no element for.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DriveAnnotation {
    pub(crate) joint: String,
    pub(crate) armature: Option<f64>,
    pub(crate) offset: Option<f64>,
    pub(crate) line: u32,
}

pub(crate) fn parse(
    doc: &roxmltree::Document,
    lines: &Lines,
    source: &str,
) -> Result<Annotation, ModelError> {
    let mut out = Annotation::default();
    for node in doc
        .root_element()
        .children()
        .filter(|n| n.is_element() && n.tag_name().namespace() == Some(NAMESPACE))
    {
        let line = lines.of(node);
        let err = |msg: String| ModelError::at(source, line, msg);
        match node.tag_name().name() {
            "loop_joint" => {
                let name = attr(&node, "name").map_err(&err)?.to_string();
                let kind = match attr(&node, "type").map_err(&err)? {
                    "revolute" => LoopKind::Revolute,
                    "prismatic" => LoopKind::Prismatic,
                    "spherical" => LoopKind::Spherical,
                    "fixed" => LoopKind::Fixed,
                    other => {
                        return Err(err(format!(
                            "loop joint '{name}' has type '{other}': use revolute, prismatic, spherical or fixed"
                        )));
                    }
                };
                let frame = |tag: &str| -> Result<LoopFrame, ModelError> {
                    let f = child(&node, tag)
                        .ok_or_else(|| err(format!("loop joint '{name}' has no <loop:{tag}>")))?;
                    let e = |m: String| {
                        ModelError::at(
                            source,
                            lines.of(f),
                            format!("loop joint '{name}', <loop:{tag}>: {m}"),
                        )
                    };
                    Ok(LoopFrame {
                        link: attr(&f, "link").map_err(e)?.to_string(),
                        xyz: triple(&f, "xyz", [0.0; 3]).map_err(e)?,
                        rpy: triple(&f, "rpy", [0.0; 3]).map_err(e)?,
                    })
                };
                let parent = frame("parent")?;
                let child_frame = frame("child")?;
                let axis = match child(&node, "axis") {
                    Some(a) => triple(&a, "xyz", [1.0, 0.0, 0.0])
                        .map_err(|m| err(format!("loop joint '{name}', <loop:axis>: {m}")))?,
                    None if matches!(kind, LoopKind::Revolute | LoopKind::Prismatic) => {
                        return Err(err(format!(
                            "loop joint '{name}' is {kind:?} and needs a <loop:axis>"
                        )
                        .to_lowercase()));
                    }
                    None => [1.0, 0.0, 0.0],
                };
                let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                if n < 1e-12 {
                    return Err(err(format!("loop joint '{name}' has a zero axis")));
                }
                if out.loops.iter().any(|l| l.name == name) {
                    return Err(err(format!("loop joint '{name}' is defined twice")));
                }
                out.loops.push(LoopJointDesc {
                    name,
                    kind,
                    parent,
                    child: child_frame,
                    axis: [axis[0] / n, axis[1] / n, axis[2] / n],
                    line,
                });
            }
            "actuated" => {
                if out.actuated.is_some() {
                    return Err(err("<loop:actuated> appears twice".into()));
                }
                let names: Vec<String> = attr(&node, "joints")
                    .map_err(&err)?
                    .split_whitespace()
                    .map(str::to_string)
                    .collect();
                out.actuated = Some((names, line));
            }
            "coupling" => {
                let joint = attr(&node, "joint").map_err(&err)?.to_string();
                let offset = match node.attribute("offset") {
                    None => 0.0,
                    Some(s) => {
                        number(s).map_err(|m| err(format!("coupling of '{joint}': offset {m}")))?
                    }
                };
                let mut terms = Vec::new();
                for t in node
                    .children()
                    .filter(|n| n.is_element() && n.tag_name().namespace() == Some(NAMESPACE))
                {
                    let e = |m: String| {
                        ModelError::at(source, lines.of(t), format!("coupling of '{joint}': {m}"))
                    };
                    if t.tag_name().name() != "term" {
                        return Err(e(format!(
                            "unexpected <loop:{}> (only <loop:term> belongs here)",
                            t.tag_name().name()
                        )));
                    }
                    let j = attr(&t, "joint").map_err(e)?.to_string();
                    let c = number(attr(&t, "coefficient").map_err(e)?)
                        .map_err(|m| e(format!("coefficient {m}")))?;
                    terms.push((j, c));
                }
                out.couplings.push(CouplingDesc {
                    joint,
                    offset,
                    terms,
                    line,
                });
            }
            "reference" => {
                for t in node.children().filter(|n| n.is_element()) {
                    let l = lines.of(t);
                    let e = |m: String| ModelError::at(source, l, format!("<loop:reference>: {m}"));
                    if t.tag_name().name() != "position"
                        || t.tag_name().namespace() != Some(NAMESPACE)
                    {
                        return Err(e(format!(
                            "unexpected <{}> (only <loop:position> belongs here)",
                            t.tag_name().name()
                        )));
                    }
                    let j = attr(&t, "joint").map_err(e)?.to_string();
                    let v = number(attr(&t, "value").map_err(e)?)
                        .map_err(|m| e(format!("value {m}")))?;
                    out.reference.push((j, v, l));
                }
            }
            "drive" => {
                let joint = attr(&node, "joint").map_err(&err)?.to_string();
                let value = |name: &str| -> Result<Option<f64>, ModelError> {
                    node.attribute(name)
                        .map(|s| {
                            s.trim().parse::<f64>().map_err(|_| {
                                err(format!(
                                    "<loop:drive> of '{joint}': {name} '{s}' is not a number"
                                ))
                            })
                        })
                        .transpose()
                };
                let (armature, offset) = (value("armature")?, value("offset")?);
                if let Some(a) = node
                    .attributes()
                    .find(|a| !["joint", "armature", "offset"].contains(&a.name()))
                {
                    return Err(err(format!(
                        "<loop:drive> of '{joint}' has an attribute '{}' (it takes armature and offset; viscous and Coulomb friction are <dynamics damping friction> of the joint)",
                        a.name()
                    )));
                }
                if armature.is_none() && offset.is_none() {
                    return Err(err(format!(
                        "<loop:drive> of '{joint}' states neither armature nor offset"
                    )));
                }
                out.drives.push(DriveAnnotation {
                    joint,
                    armature,
                    offset,
                    line,
                });
            }
            other => {
                return Err(err(format!(
                    "unknown annotation element <loop:{other}> (known: loop_joint, actuated, coupling, reference, drive)"
                )));
            }
        }
    }
    Ok(out)
}

fn child<'a, 'i>(node: &roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|n| {
        n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace() == Some(NAMESPACE)
    })
}

fn attr<'a>(node: &roxmltree::Node<'a, '_>, name: &str) -> Result<&'a str, String> {
    node.attribute(name).ok_or_else(|| {
        format!(
            "<loop:{}> has no '{name}' attribute",
            node.tag_name().name()
        )
    })
}

fn number(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.abs() <= MAX_ANNOTATION_NUMBER => Ok(v),
        Ok(v) if v.is_finite() => Err(format!(
            "'{s}' is beyond ±{MAX_ANNOTATION_NUMBER:e} (m, rad or a ratio)"
        )),
        _ => Err(format!("'{s}' is not a finite number")),
    }
}

fn triple(node: &roxmltree::Node, name: &str, default: [f64; 3]) -> Result<[f64; 3], String> {
    let Some(s) = node.attribute(name) else {
        return Ok(default);
    };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(number)
        .collect::<Result<_, _>>()
        .map_err(|m| format!("{name}: {m}"))?;
    <[f64; 3]>::try_from(v).map_err(|_| format!("{name}=\"{s}\" must have three numbers"))
}
