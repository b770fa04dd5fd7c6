//! The loop description: what each tree joint is in the closed chain — actuated (q_a, given),
//! coupled by an explicit relation (the paper's eq. 8, or URDF `<mimic>`), or passive (q_p, fixed
//! by the cut loop joints) — the relations flattened onto the independent coordinates, the cut
//! loop joints' frames, and the reference configuration as written. Names are resolved against
//! the tree here, once; the numbers a parameter can move (frames) are filled by [`loop_joints`].

use std::collections::HashMap;

use super::ModelError;
use super::annotation::{LoopFrame, LoopKind};
use super::topology::Topology;
use super::urdf::{Description, JointType, OFFSET};
use crate::scalar::Scalar;
use crate::spatial::{Transform, V3, lift3, rpy};

/// An explicit relation flattened onto the independent coordinates (actuated, then passive):
/// q_joint = offset + Σ_k coef[k] · q_independent[k].
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Coupled {
    pub joint: usize,
    pub offset: f64,
    pub coef: Vec<f64>,
}

impl Coupled {
    /// Whether the joint follows a passive one (`na` actuated coordinates come first).
    pub(crate) fn follows_passive(&self, na: usize) -> bool {
        self.coef[na..].iter().any(|&c| c != 0.0)
    }
}

/// A cut loop joint: frame P on one numbered link and frame C on another must coincide up to
/// the free motion of `kind` (the residual is in `closure/constraint.rs`).
#[derive(Clone, Debug)]
pub(crate) struct LoopJoint<S: Scalar> {
    pub name: String,
    pub kind: LoopKind,
    /// Numbered link carrying frame P, and P's pose in that link's frame.
    pub parent: (usize, Transform<S>),
    pub child: (usize, Transform<S>),
    /// The free direction (revolute, prismatic), in frame P.
    pub axis: V3<S>,
    /// Line of the `<loop:loop_joint>`.
    pub line: u32,
    /// The plane the loop moves in, when it is planar (see [`Plane`]).
    pub plane: Option<Plane<S>>,
}

/// A planar loop: every joint between the loop's frames and their deepest common link `link`
/// turns about the normal `n` or slides across it, and the cut (revolute about `n`, or
/// spherical) lies in the plane. Then the gap's component along `n` stays zero and the axes
/// stay parallel, so the closure has two independent rows: the gap along `u[0]` and `u[1]`
/// (unit, orthogonal to `n` and to each other, in `link`'s frame). Solving for those alone
/// keeps the least-squares problem square.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plane<S: Scalar> {
    pub link: usize,
    pub u: [V3<S>; 2],
}

/// Parallel (or orthogonal) to within this, in rad, and in the plane to within this many m:
/// exact in a file written with round axes; a real file's 1e-7 rad keeps all six rows.
const PLANAR: f64 = 1e-12;

/// The plane of loop `l` of a tree with fathers `father`, joint kinds `kind`, axes `axis` (in
/// the joint frames) and joint frames `x_tree` (in the fathers' at q = 0), if it is planar.
pub(crate) fn plane_of<S: Scalar>(
    l: &LoopJoint<S>,
    father: &[usize],
    kind: &[JointType],
    axis: &[V3<S>],
    x_tree: &[Transform<S>],
) -> Option<Plane<S>> {
    if !matches!(l.kind, LoopKind::Revolute | LoopKind::Spherical) {
        return None;
    }
    let re = |v: &V3<S>| nalgebra::Vector3::new(v[0].re(), v[1].re(), v[2].re());
    let re_x = |t: &Transform<S>| Transform {
        rot: t.rot.map(|v| v.re()),
        pos: re(&t.pos),
    };
    let (mut p, mut c) = (l.parent.0, l.child.0);
    let (mut path_p, mut path_c) = (Vec::new(), Vec::new());
    while p != c {
        if p > c {
            path_p.push(p);
            p = father[p];
        } else {
            path_c.push(c);
            c = father[c];
        }
    }
    let a = p;
    // Each path link's frame in `a`'s at q = 0 (joint motions preserve what is checked).
    let in_a = |path: &[usize]| -> Vec<(usize, Transform<f64>)> {
        let mut x = Transform::<f64>::identity();
        let mut out = Vec::with_capacity(path.len());
        for &i in path.iter().rev() {
            x = x.compose(&re_x(&x_tree[i]));
            out.push((i, x));
        }
        out
    };
    let (frames_p, frames_c) = (in_a(&path_p), in_a(&path_c));
    let end = |frames: &[(usize, Transform<f64>)], f: &Transform<S>| {
        let base = frames.last().map_or(Transform::identity(), |x| x.1);
        base.compose(&re_x(f))
    };
    let (fp, fc) = (end(&frames_p, &l.parent.1), end(&frames_c, &l.child.1));
    let joint_axis = |&(i, x): &(usize, Transform<f64>)| (kind[i], x.rot * re(&axis[i]));
    let joints: Vec<(JointType, nalgebra::Vector3<f64>)> =
        frames_p.iter().chain(&frames_c).map(joint_axis).collect();
    let n = match l.kind {
        LoopKind::Revolute => fp.rot * re(&l.axis),
        _ => joints.iter().find(|(k, _)| *k == JointType::Revolute)?.1,
    };
    let n = n.try_normalize(0.0)?;
    let in_plane = joints.iter().all(|(k, v)| match k {
        JointType::Revolute => v.cross(&n).norm() <= PLANAR * v.norm(),
        _ => v.dot(&n).abs() <= PLANAR * v.norm(),
    });
    let axes_agree =
        l.kind != LoopKind::Revolute || (fc.rot * re(&l.axis)).cross(&n).norm() <= PLANAR;
    let scale = fp.pos.norm().max(fc.pos.norm()).max(1.0);
    if !in_plane || !axes_agree || (fc.pos - fp.pos).dot(&n).abs() > PLANAR * scale {
        return None;
    }
    // The coordinate axis least along n, crossed with n.
    let e = (0..3)
        .min_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()))
        .map(nalgebra::Vector3::ith_axis)?;
    let u0 = n.cross(&e).normalize();
    let u1 = n.cross(&u0);
    Some(Plane {
        link: a,
        u: [lift3(&u0), lift3(&u1)],
    })
}

/// The joints' roles and the loops, resolved against the tree (no number a parameter moves).
#[derive(Clone, Debug)]
pub(crate) struct Roles {
    /// Tree indices of the actuated joints, in URDF order (the order of τ_c everywhere).
    pub actuated: Vec<usize>,
    /// Tree indices of the passive joints, in tree order.
    pub passive: Vec<usize>,
    /// The independent coordinates, actuated then passive: what [`Coupled::coef`] indexes.
    pub independent: Vec<usize>,
    /// In tree order.
    pub coupled: Vec<Coupled>,
    /// For every `<loop:loop_joint>`: the URDF links carrying its frames P and C.
    pub loop_links: Vec<(usize, usize)>,
    /// `<loop:reference>` (other joints 0): where the loops are closed at load.
    pub reference_q: Vec<f64>,
}

/// An explicit relation as written: q_joint = offset + Σ c·q_term.
struct Relation {
    joint: usize,
    offset: f64,
    terms: Vec<(usize, f64)>,
    line: u32,
}

impl Roles {
    pub fn resolve(d: &Description, topo: &Topology) -> Result<Roles, ModelError> {
        let n = topo.n();
        let tree: HashMap<&str, usize> = (1..=n)
            .map(|i| (d.joints[topo.joint[i]].name.as_str(), i))
            .collect();
        let ann = &d.annotation;
        let err = |line: u32, msg: String| ModelError::at(&d.source, line, msg);
        let moving = |name: &str, line: u32, role: &str| -> Result<usize, ModelError> {
            match (tree.get(name), d.joint(name)) {
                (Some(&i), _) => Ok(i),
                (None, Some(_)) => Err(err(
                    line,
                    format!("{role} '{name}' is a fixed joint; only moving joints can be {role}s"),
                )),
                (None, None) => Err(err(
                    line,
                    format!("{role} '{name}' is not a joint of the URDF"),
                )),
            }
        };

        let mut relations: Vec<Relation> = Vec::new();
        for c in &ann.couplings {
            let j = moving(&c.joint, c.line, "coupled joint")?;
            let terms = c
                .terms
                .iter()
                .map(|(t, k)| Ok((moving(t, c.line, "coupling term")?, *k)))
                .collect::<Result<Vec<_>, ModelError>>()?;
            relations.push(Relation {
                joint: j,
                offset: c.offset,
                terms,
                line: c.line,
            });
        }
        for jd in d.joints.iter().filter(|j| j.kind != JointType::Fixed) {
            if let Some(m) = &jd.mimic {
                let t = moving(&m.joint, jd.line, "mimicked joint")?;
                relations.push(Relation {
                    joint: tree[jd.name.as_str()],
                    offset: m.offset,
                    terms: vec![(t, m.multiplier)],
                    line: jd.line,
                });
            }
        }
        let mut relation_of: HashMap<usize, usize> = HashMap::new();
        for (r, rel) in relations.iter().enumerate() {
            if relation_of.insert(rel.joint, r).is_some() {
                return Err(err(
                    rel.line,
                    format!(
                        "joint '{}' has two explicit relations (coupling or mimic)",
                        d.joints[topo.joint[rel.joint]].name
                    ),
                ));
            }
        }

        let mut actuated: Vec<usize> = match &ann.actuated {
            Some((names, line)) => {
                let mut a = Vec::new();
                for name in names {
                    let i = moving(name, *line, "actuated joint")?;
                    if relation_of.contains_key(&i) {
                        return Err(err(
                            *line,
                            format!("joint '{name}' is both actuated and coupled"),
                        ));
                    }
                    if a.contains(&i) {
                        return Err(err(
                            *line,
                            format!("joint '{name}' is listed twice in <loop:actuated>"),
                        ));
                    }
                    a.push(i);
                }
                a
            }
            None if !ann.loops.is_empty() => {
                return Err(err(
                    ann.loops[0].line,
                    "a robot with <loop:loop_joint> needs <loop:actuated joints=\"...\"> to say which joints are driven".into(),
                ));
            }
            None => (1..=n).filter(|i| !relation_of.contains_key(i)).collect(),
        };
        // τ_c's order: the file's joint order; MJCF's actuator order (MuJoCo's ctrl order).
        if d.format != super::Format::Mjcf {
            actuated.sort_by_key(|&i| topo.joint[i]);
        }
        if let Some(i) =
            (1..=n).find(|i| !actuated.contains(i) && d.joints[topo.joint[*i]].drive.stated[OFFSET])
        {
            let j = &d.joints[topo.joint[i]];
            let what = if j.drive.line == 0 {
                format!("the offset of '{}' (set from outside the file)", j.name)
            } else {
                format!("<loop:drive> of '{}'", j.name)
            };
            return Err(err(
                j.drive.line.max(j.line),
                format!(
                    "{what}: the joint is not actuated, and only an actuated joint has an offset (its motor's)"
                ),
            ));
        }
        let passive: Vec<usize> = (1..=n)
            .filter(|i| !actuated.contains(i) && !relation_of.contains_key(i))
            .collect();
        if !passive.is_empty() && ann.loops.is_empty() {
            let names: Vec<&str> = passive
                .iter()
                .map(|&i| d.joints[topo.joint[i]].name.as_str())
                .collect();
            let line = match &ann.actuated {
                Some((_, line)) => *line,
                None => d.joints[topo.joint[passive[0]]].line,
            };
            return Err(err(
                line,
                format!(
                    "joints {} are neither actuated nor coupled, and no <loop:loop_joint> fixes them",
                    names.join(", ")
                ),
            ));
        }

        let independent: Vec<usize> = actuated.iter().chain(passive.iter()).copied().collect();
        let mut flat: HashMap<usize, (f64, Vec<f64>)> = HashMap::new();
        let mut coupled = Vec::new();
        for rel in &relations {
            let (offset, coef) = flatten(
                rel.joint,
                &relations,
                &relation_of,
                &independent,
                &mut flat,
                &mut Vec::new(),
            )
            .map_err(|cycle| {
                let names: Vec<&str> = cycle
                    .iter()
                    .map(|&i| d.joints[topo.joint[i]].name.as_str())
                    .collect();
                err(
                    rel.line,
                    format!("the explicit relations form a cycle: {}", names.join(" → ")),
                )
            })?;
            coupled.push(Coupled {
                joint: rel.joint,
                offset,
                coef,
            });
        }
        // Any order is right once flattened; tree order is the order of evaluation.
        coupled.sort_by_key(|c| c.joint);

        let mut loop_links = Vec::new();
        for l in &ann.loops {
            let link = |f: &LoopFrame, role: &str| {
                d.link(&f.link).ok_or_else(|| {
                    err(
                        l.line,
                        format!(
                            "loop joint '{}': {role} link '{}' is not a link of the URDF",
                            l.name, f.link
                        ),
                    )
                })
            };
            let (p, c) = (link(&l.parent, "parent")?, link(&l.child, "child")?);
            if topo.link_body[p].0 == topo.link_body[c].0 {
                return Err(err(
                    l.line,
                    format!(
                        "loop joint '{}' joins links '{}' and '{}', which are rigidly attached to each other: no loop is closed",
                        l.name, l.parent.link, l.child.link
                    ),
                ));
            }
            loop_links.push((p, c));
        }
        let mut reference_q = vec![0.0; n];
        for (name, v, line) in &ann.reference {
            reference_q[moving(name, *line, "reference joint")? - 1] = *v;
        }
        Ok(Roles {
            actuated,
            passive,
            independent,
            coupled,
            loop_links,
            reference_q,
        })
    }
}

/// Joint `j` as offset + coefficients on the independent coordinates; a cycle of relations is
/// returned as the joints on it.
fn flatten(
    j: usize,
    relations: &[Relation],
    relation_of: &HashMap<usize, usize>,
    independent: &[usize],
    flat: &mut HashMap<usize, (f64, Vec<f64>)>,
    stack: &mut Vec<usize>,
) -> Result<(f64, Vec<f64>), Vec<usize>> {
    if let Some(p) = independent.iter().position(|&x| x == j) {
        let mut c = vec![0.0; independent.len()];
        c[p] = 1.0;
        return Ok((0.0, c));
    }
    if let Some(done) = flat.get(&j) {
        return Ok(done.clone());
    }
    if stack.contains(&j) {
        stack.push(j);
        return Err(stack.clone());
    }
    stack.push(j);
    let Relation { offset, terms, .. } = &relations[relation_of[&j]];
    let mut out = (*offset, vec![0.0; independent.len()]);
    for (t, k) in terms {
        let (o, c) = flatten(*t, relations, relation_of, independent, flat, stack)?;
        out.0 += k * o;
        for (acc, ci) in out.1.iter_mut().zip(c) {
            *acc += k * ci;
        }
    }
    stack.pop();
    flat.insert(j, out.clone());
    Ok(out)
}

/// The cut loop joints with their frames placed on the numbered links (`link_frame`: every URDF
/// link's numbered link and pose there).
pub(crate) fn loop_joints<S: Scalar>(
    d: &Description,
    loop_links: &[(usize, usize)],
    link_frame: &[(usize, Transform<S>)],
) -> Vec<LoopJoint<S>> {
    let place = |f: &LoopFrame, link: usize| {
        let (body, x) = &link_frame[link];
        let offset = Transform {
            rot: rpy(
                S::from_f64(f.rpy[0]),
                S::from_f64(f.rpy[1]),
                S::from_f64(f.rpy[2]),
            ),
            pos: lift3(&f.xyz.into()),
        };
        (*body, x.compose(&offset))
    };
    d.annotation
        .loops
        .iter()
        .zip(loop_links)
        .map(|(l, &(p, c))| LoopJoint {
            name: l.name.clone(),
            kind: l.kind,
            parent: place(&l.parent, p),
            child: place(&l.child, c),
            axis: lift3(&l.axis.into()),
            line: l.line,
            plane: None,
        })
        .collect()
}
