//! URDF+ (Chignoli, Wensing et al., "URDF+: An Enhanced URDF for Robots with Kinematic Loops",
//! 2024) → the same [`Annotation`] the loop annotation gives. URDF+ is plain URDF plus:
//!
//! ```xml
//! <joint name="j2" type="revolute" independent="false"> ... </joint>  <!-- default: true -->
//! <loop name="loop1" type="revolute">          <!-- revolute | continuous | prismatic | fixed -->
//!   <predecessor link="link2"><origin xyz="1 0 0"/></predecessor>
//!   <successor link="link3"><origin xyz="0.5 0 0"/></successor>
//!   <axis xyz="0 0 1"/>
//! </loop>
//! <coupling name="knee_transmission" type="rolling">
//!   <predecessor link="knee_link"/> <successor link="knee_rotor"/> <ratio value="12"/>
//! </coupling>
//! ```
//!
//! The meaning is GRBDA's (ROAM-Lab-ND/generalized_rbda, which implements URDF+), as its
//! parser and `ClusterTreeParsing.cpp` define it:
//! - `independent` joints are the generalized coordinates: loopdyn's actuated joints, whose
//!   generalized forces τ_c are. `independent="true"` or `"True"` (or no attribute) is
//!   independent; any other value is not.
//! - a `<loop>` is a cut joint between a frame on the predecessor link and one on the successor
//!   link (`<origin>` in each link's frame, identity if absent), free about (along) `axis`,
//!   default `1 0 0`, in the predecessor's frame. GRBDA itself keeps only the coincidence of the
//!   two frames' origins (the rows of it that depend on q); for the planar loops of its models
//!   that is the same constraint. loopdyn closes the loop joint the type names.
//! - a `<coupling>` relates the joints from the links' nearest common ancestor down to the
//!   predecessor (Σ q_pred) and to the successor (Σ q_succ): ratio · Σ q_pred = Σ q_succ, a
//!   rotor geared to its link. The joints a coupling fixes are its `independent="false"`
//!   ones; together the couplings must fix exactly as many joints as there are couplings, and
//!   each such joint becomes a coupled joint (q = Σ coefficient · q_j).

use std::collections::HashMap;

use nalgebra::DMatrix;

use super::annotation::{Annotation, CouplingDesc, LoopFrame, LoopJointDesc, LoopKind};
use super::urdf::{JointDesc, JointType, Lines, LinkDesc, LinkTree};
use super::{MAX_ANNOTATION_NUMBER, MAX_LENGTH, MAX_RPY, ModelError, ModelWarning};

/// Whether the robot uses URDF+: a `<loop>` or `<coupling>` under `<robot>`, or a joint with an
/// `independent` attribute.
pub(crate) fn is_urdf_plus(root: roxmltree::Node) -> bool {
    root.children().any(|n| {
        n.is_element()
            && n.tag_name().namespace().is_none()
            && (matches!(n.tag_name().name(), "loop" | "coupling")
                || (n.tag_name().name() == "joint" && n.attribute("independent").is_some()))
    })
}

fn is(n: &roxmltree::Node, tag: &str) -> bool {
    n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace().is_none()
}

fn independent(n: &roxmltree::Node) -> bool {
    n.attribute("independent")
        .is_none_or(|v| v == "true" || v == "True")
}

fn number(s: &str, what: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.abs() <= MAX_ANNOTATION_NUMBER => Ok(v),
        _ => Err(format!(
            "{what} '{s}' is not a finite number within ±{MAX_ANNOTATION_NUMBER:e}"
        )),
    }
}

fn triple(
    n: &roxmltree::Node,
    name: &str,
    default: [f64; 3],
    bound: f64,
) -> Result<[f64; 3], String> {
    let Some(s) = n.attribute(name) else {
        return Ok(default);
    };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|x| number(x, name))
        .collect::<Result<_, _>>()?;
    let v =
        <[f64; 3]>::try_from(v).map_err(|_| format!("{name}=\"{s}\" must have three numbers"))?;
    if v.iter().any(|x| x.abs() > bound) {
        return Err(format!("{name}=\"{s}\" is beyond ±{bound:e}"));
    }
    Ok(v)
}

/// Reads the URDF+ elements of the robot whose links and joints (file order) are given.
pub(crate) fn parse(
    doc: &roxmltree::Document,
    lines: &Lines,
    source: &str,
    links: &[LinkDesc],
    joints: &[JointDesc],
    warnings: &mut Vec<ModelWarning>,
) -> Result<Annotation, ModelError> {
    let root = doc.root_element();
    let link_index: HashMap<&str, usize> = links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let joint_nodes: HashMap<&str, roxmltree::Node> = root
        .children()
        .filter(|n| is(n, "joint"))
        .filter_map(|n| Some((n.attribute("name")?, n)))
        .collect();
    let is_independent = |j: &JointDesc| joint_nodes.get(j.name.as_str()).is_none_or(independent);
    let tree = LinkTree::new(links.len(), joints);

    let mut out = Annotation::default();
    let mut couplings: Vec<(String, f64, usize, usize, u32)> = Vec::new();
    let mut names = std::collections::HashSet::new();
    for node in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().namespace().is_none())
    {
        let line = lines.of(node);
        let err = |m: String| ModelError::at(source, line, m);
        let tag = node.tag_name().name();
        if tag != "loop" && tag != "coupling" {
            continue;
        }
        let name = node
            .attribute("name")
            .ok_or_else(|| err(format!("a <{tag}> has no name")))?
            .to_string();
        let end = |which: &str| -> Result<(roxmltree::Node, String), ModelError> {
            let e = node
                .children()
                .find(|n| is(n, which))
                .ok_or_else(|| err(format!("{tag} '{name}' has no <{which}>")))?;
            let link = e.attribute("link").ok_or_else(|| {
                ModelError::at(
                    source,
                    lines.of(e),
                    format!("{tag} '{name}': <{which}> has no link"),
                )
            })?;
            if !link_index.contains_key(link) {
                return Err(ModelError::at(
                    source,
                    lines.of(e),
                    format!("{tag} '{name}': <{which}> names link '{link}', which is not defined"),
                ));
            }
            Ok((e, link.to_string()))
        };
        if !names.insert(name.clone()) {
            return Err(err(format!(
                "{tag} '{name}': a loop or coupling of that name is defined already (URDF+ constraint names are unique)"
            )));
        }
        let (pred, pred_link) = end("predecessor")?;
        let (succ, succ_link) = end("successor")?;
        if tag == "loop" {
            let kind = match node.attribute("type") {
                Some("revolute" | "continuous") => LoopKind::Revolute,
                Some("prismatic") => LoopKind::Prismatic,
                Some("fixed") => LoopKind::Fixed,
                Some(other) => {
                    return Err(err(format!(
                        "loop '{name}' has type '{other}': loopdyn closes revolute, continuous, prismatic and fixed loops"
                    )));
                }
                None => return Err(err(format!("loop '{name}' has no type"))),
            };
            let frame = |e: roxmltree::Node, link: String| -> Result<LoopFrame, ModelError> {
                let Some(o) = e.children().find(|n| is(n, "origin")) else {
                    return Ok(LoopFrame {
                        link,
                        xyz: [0.0; 3],
                        rpy: [0.0; 3],
                    });
                };
                let at = |m: String| {
                    ModelError::at(source, lines.of(o), format!("loop '{name}', <origin>: {m}"))
                };
                Ok(LoopFrame {
                    link,
                    xyz: triple(&o, "xyz", [0.0; 3], MAX_LENGTH).map_err(at)?,
                    rpy: triple(&o, "rpy", [0.0; 3], MAX_RPY).map_err(at)?,
                })
            };
            let axis = match node.children().find(|n| is(n, "axis")) {
                // As urdfdom: a fixed loop has no axis.
                _ if kind == LoopKind::Fixed => [1.0, 0.0, 0.0],
                Some(a) => {
                    triple(&a, "xyz", [1.0, 0.0, 0.0], MAX_ANNOTATION_NUMBER).map_err(|m| {
                        ModelError::at(source, lines.of(a), format!("loop '{name}', <axis>: {m}"))
                    })?
                }
                None => [1.0, 0.0, 0.0],
            };
            let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            if n < 1e-12 {
                return Err(err(format!("loop '{name}' has a zero axis")));
            }
            let (parent, child) = (frame(pred, pred_link)?, frame(succ, succ_link)?);
            out.loops.push(LoopJointDesc {
                name,
                kind,
                parent,
                child,
                axis: [axis[0] / n, axis[1] / n, axis[2] / n],
                line,
            });
        } else {
            // Without <ratio>, urdfdom's is 1.
            let value = match node.children().find(|n| is(n, "ratio")) {
                None => 1.0,
                Some(r) => r
                    .attribute("value")
                    .ok_or_else(|| err(format!("coupling '{name}': <ratio> has no value")))
                    .and_then(|v| {
                        number(v, "ratio").map_err(|m| err(format!("coupling '{name}': {m}")))
                    })?,
            };
            couplings.push((
                name,
                value,
                link_index[pred_link.as_str()],
                link_index[succ_link.as_str()],
                line,
            ));
        }
    }

    // Coupling rows K q = 0 over the joints on the couplings' paths.
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
    // Joints a coupling fixes although the file marks none of its joints dependent.
    let mut implied: Vec<usize> = Vec::new();
    for (name, ratio, pred, succ, line) in &couplings {
        let nca = tree.common_ancestor(*pred, *succ);
        let mut row: Vec<(usize, f64)> = tree
            .path(*pred, nca)
            .into_iter()
            .map(|k| (k, *ratio))
            .collect();
        let on_pred = row.len();
        row.extend(tree.path(*succ, nca).into_iter().map(|k| (k, -1.0)));
        if row.is_empty() {
            return Err(ModelError::at(
                source,
                *line,
                format!(
                    "coupling '{name}' relates no moving joint (its links are the same or fixed to each other)"
                ),
            ));
        }
        if row.iter().all(|&(k, _)| is_independent(&joints[k])) {
            // As the other URDF+ robots do (a rotor geared to its link): the successor's joint
            // follows. GRBDA would keep every joint of such a coupling free.
            let Some(&(k, _)) = row.get(on_pred) else {
                return Err(ModelError::at(
                    source,
                    *line,
                    format!("coupling '{name}' has no joint on its successor's side"),
                ));
            };
            implied.push(k);
            warnings.push(ModelWarning {
                source: source.to_string(),
                line: *line,
                message: format!(
                    "coupling '{name}': none of its joints is independent=\"false\"; joint '{}' (the successor's) is taken as the one it fixes",
                    joints[k].name
                ),
            });
        }
        rows.push(row);
    }
    let mut dependent: Vec<usize> = rows
        .iter()
        .flatten()
        .map(|&(k, _)| k)
        .filter(|&k| !is_independent(&joints[k]) || implied.contains(&k))
        .collect();
    dependent.sort_unstable();
    dependent.dedup();
    if let Some((name, .., line)) = couplings.first()
        && dependent.len() != couplings.len()
    {
        let names: Vec<&str> = dependent.iter().map(|&k| joints[k].name.as_str()).collect();
        return Err(ModelError::at(
            source,
            *line,
            format!(
                "{} couplings (the first '{name}') fix {} joints with independent=\"false\" on their paths ({}): they must fix one each",
                couplings.len(),
                dependent.len(),
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ),
        ));
    }
    if !rows.is_empty() {
        // K_d q_d + K_i q_i = 0  ⇒  q_d = −K_d⁻¹ K_i q_i.
        let others: Vec<usize> = {
            let mut o: Vec<usize> = rows
                .iter()
                .flatten()
                .map(|&(k, _)| k)
                .filter(|k| !dependent.contains(k))
                .collect();
            o.sort_unstable();
            o.dedup();
            o
        };
        let (nd, ni) = (dependent.len(), others.len());
        let mut kd = DMatrix::zeros(nd, nd);
        let mut ki = DMatrix::zeros(nd, ni);
        for (r, row) in rows.iter().enumerate() {
            for &(k, c) in row {
                match dependent.iter().position(|&d| d == k) {
                    Some(p) => kd[(r, p)] += c,
                    None => ki[(r, others.iter().position(|&o| o == k).expect("on a path"))] += c,
                }
            }
        }
        let g = kd
            .clone()
            .try_inverse()
            .filter(|inv| inv.iter().all(|x: &f64| x.is_finite()))
            .map(|inv| -inv * ki)
            .ok_or_else(|| {
                ModelError::at(
                    source,
                    couplings[0].4,
                    "the couplings do not determine the joints they fix (their ratios make a singular system)",
                )
            })?;
        for (p, &d) in dependent.iter().enumerate() {
            let line = couplings[rows
                .iter()
                .position(|r| r.iter().any(|&(k, _)| k == d))
                .expect("on a row")]
            .4;
            out.couplings.push(CouplingDesc {
                joint: joints[d].name.clone(),
                offset: 0.0,
                terms: (0..ni)
                    .filter(|&c| g[(p, c)] != 0.0)
                    .map(|c| (joints[others[c]].name.clone(), g[(p, c)]))
                    .collect(),
                line,
            });
        }
    }
    // A dependent joint no loop or coupling fixes (GRBDA would leave it free).
    let mut on_loops: Vec<usize> = Vec::new();
    for l in &out.loops {
        let (a, b) = (
            link_index[l.parent.link.as_str()],
            link_index[l.child.link.as_str()],
        );
        let nca = tree.common_ancestor(a, b);
        on_loops.extend(tree.path(a, nca));
        on_loops.extend(tree.path(b, nca));
    }
    if let Some(j) = joints.iter().enumerate().find(|(k, j)| {
        j.kind != JointType::Fixed
            && j.mimic.is_none()
            && !is_independent(j)
            && !on_loops.contains(k)
            && !dependent.contains(k)
    }) {
        return Err(ModelError::at(
            source,
            j.1.line,
            format!(
                "joint '{}' is independent=\"false\", but no <loop> or <coupling> fixes it",
                j.1.name
            ),
        ));
    }
    let actuated: Vec<String> = joints
        .iter()
        .enumerate()
        .filter(|(k, j)| {
            j.kind != JointType::Fixed
                && j.mimic.is_none()
                && is_independent(j)
                && !implied.contains(k)
        })
        .map(|(_, j)| j.name.clone())
        .collect();
    out.actuated = Some((actuated, lines.of(root)));
    Ok(out)
}
