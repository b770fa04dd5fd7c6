//! Putting the virtual cut back (the paper's §2.3).
//!
//! The tree's joints split into **actuated** ones (q_a, given), **coupled** ones (explicit
//! relations q_k = offset + Σ c·q, the paper's eq. 8, and URDF `<mimic>`), and **passive** ones
//! (q_p, fixed by the geometric loop-closure constraints, solved numerically). From q_a, q̇_a,
//! q̈_a, [`solve`] returns every tree joint's q, q̇, q̈ and W = ∂q/∂q_a (eq. 6); the closed
//! chain's torques are then τ_c = Wᵀ τ_tree (eq. 7, [`project`]).

mod geometric;
mod solve;

pub use geometric::LoopModel;
pub use solve::{ClosureWorkspace, Guess, check_mobility, closed_chain_torques, solve};

use std::collections::HashMap;
use std::fmt;

use nalgebra::DMatrix;

use crate::model::{Description, JointType, ModelError, Topology};
use crate::scalar::Scalar;
use crate::spatial::{Transform, V3, lift3, rpy};

/// q_joint = offset + Σ coef[i]·(independent coordinate i), independent = actuated ++ passive.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupled {
    pub joint: usize,
    pub offset: f64,
    pub coef: Vec<f64>,
}

/// An explicit relation as written: q_joint = offset + Σ c·q_term.
struct Relation {
    joint: usize,
    offset: f64,
    terms: Vec<(usize, f64)>,
    line: u32,
}

/// How the tree is closed (constant).
#[derive(Clone, Debug)]
pub struct ClosureModel<S: Scalar> {
    /// Tree indices of the actuated joints, in URDF order.
    pub actuated: Vec<usize>,
    /// Tree indices of the passive joints that geometric loops fix, in tree order.
    pub passive: Vec<usize>,
    /// The independent coordinates, actuated then passive: what [`Coupled::coef`] indexes.
    pub independent: Vec<usize>,
    pub coupled: Vec<Coupled>,
    pub loops: Vec<LoopModel<S>>,
    /// Configuration where the loops were found closed at load (from `<loop:reference>`, else
    /// q = 0): the start of the first solve of every stream, so that every stream follows the
    /// assembly branch the URDF describes.
    pub reference_q: Vec<f64>,
    /// Set at load when the loops' solution is affine in the actuated joints (a parallelogram's
    /// is): see [`Affine`].
    pub affine: Option<Affine>,
}

/// A closure whose every joint is affine in the actuated ones, q = q_0 + W (q_a − q_a0) with a
/// constant W, so that J̇q̇ = 0. Found at load by testing that prediction at configurations
/// spread around the reference ([`solve::find_affine`]); every sample still evaluates the loop
/// residual at the prediction and falls back to Newton's method if the loops are not closed.
#[derive(Clone, Debug)]
pub struct Affine {
    pub q0: Vec<f64>,
    pub qa0: Vec<f64>,
    /// n × n_a.
    pub w: DMatrix<f64>,
}

/// Why a closed-chain state could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ClosureError {
    /// The passive joints' constraint Jacobian lost rank: the loop is at a singular configuration.
    Singular {
        rank: usize,
        needed: usize,
        ratio: f64,
    },
    /// Newton's method did not close the loops.
    NoConvergence { residual: f64, iterations: usize },
    /// The seeded parameter cannot change without opening a loop (say, an out-of-plane offset
    /// of a planar loop): ∂r/∂p is not in the span of the passive joints' constraint Jacobian.
    OpensLoop { rate: f64 },
}

impl fmt::Display for ClosureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClosureError::Singular {
                rank,
                needed,
                ratio,
            } => write!(
                f,
                "the loop is singular here: the passive joints' constraint Jacobian has rank {rank} < {needed} (pivot ratio {ratio:.2e})"
            ),
            ClosureError::NoConvergence {
                residual,
                iterations,
            } => {
                write!(
                    f,
                    "the loops do not close: residual {residual:.3e} after {iterations} Newton iterations"
                )
            }
            ClosureError::OpensLoop { rate } => write!(
                f,
                "changing this parameter opens a loop (the closure residual changes at {rate:.3e} per unit, and no passive joint can take it up)"
            ),
        }
    }
}

impl std::error::Error for ClosureError {}

impl<S: Scalar> ClosureModel<S> {
    pub fn n_actuated(&self) -> usize {
        self.actuated.len()
    }

    pub fn build(
        d: &Description,
        topo: &Topology,
        link_frame: &[(usize, Transform<S>)],
    ) -> Result<ClosureModel<S>, ModelError> {
        let n = topo.n();
        let tree: HashMap<&str, usize> = (1..=n)
            .map(|i| (d.joints[topo.joint[i]].name.as_str(), i))
            .collect();
        let ann = &d.annotation;
        let err = |line: u32, msg: String| ModelError::new(d.source.clone(), line, msg);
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

        // Explicit relations: <loop:coupling> and <mimic>, as (joint, offset, [(joint, c)]).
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
        for jd in &d.joints {
            if let Some(m) = &jd.mimic {
                if jd.kind == JointType::Fixed {
                    continue;
                }
                let j = tree[jd.name.as_str()];
                let t = moving(&m.joint, jd.line, "mimicked joint")?;
                relations.push(Relation {
                    joint: j,
                    offset: m.offset,
                    terms: vec![(t, m.multiplier)],
                    line: jd.line,
                });
            }
        }
        let mut relation_of: HashMap<usize, usize> = HashMap::new();
        for (r, rel) in relations.iter().enumerate() {
            let (j, line) = (&rel.joint, &rel.line);
            if relation_of.insert(*j, r).is_some() {
                return Err(err(
                    *line,
                    format!(
                        "joint '{}' has two explicit relations (coupling or mimic)",
                        d.joints[topo.joint[*j]].name
                    ),
                ));
            }
        }

        let actuated: Vec<usize> = match &ann.actuated {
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
                return Err(err(ann.loops[0].line, "a robot with <loop:loop_joint> needs <loop:actuated joints=\"...\"> to say which joints are driven".into()));
            }
            None => (1..=n).filter(|i| !relation_of.contains_key(i)).collect(),
        };
        // URDF order, the order of τ_c everywhere.
        let mut actuated = actuated;
        actuated.sort_by_key(|&i| topo.joint[i]);
        let passive: Vec<usize> = (1..=n)
            .filter(|i| !actuated.contains(i) && !relation_of.contains_key(i))
            .collect();
        if !passive.is_empty() && ann.loops.is_empty() {
            let names: Vec<&str> = passive
                .iter()
                .map(|&i| d.joints[topo.joint[i]].name.as_str())
                .collect();
            return Err(err(
                ann.actuated.as_ref().map_or(0, |a| a.1),
                format!(
                    "joints {} are neither actuated nor coupled, and no <loop:loop_joint> fixes them",
                    names.join(", ")
                ),
            ));
        }

        // Flatten every relation onto the independent coordinates, catching cycles.
        let indep: Vec<usize> = actuated.iter().chain(passive.iter()).copied().collect();
        let n_ind = indep.len();
        let mut flat: HashMap<usize, (f64, Vec<f64>)> = HashMap::new();
        fn flatten(
            j: usize,
            relations: &[Relation],
            relation_of: &HashMap<usize, usize>,
            indep: &[usize],
            flat: &mut HashMap<usize, (f64, Vec<f64>)>,
            stack: &mut Vec<usize>,
        ) -> Result<(f64, Vec<f64>), Vec<usize>> {
            if let Some(p) = indep.iter().position(|&x| x == j) {
                let mut c = vec![0.0; indep.len()];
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
            let mut out = (*offset, vec![0.0; indep.len()]);
            for (t, k) in terms {
                let (o, c) = flatten(*t, relations, relation_of, indep, flat, stack)?;
                out.0 += k * o;
                for (acc, ci) in out.1.iter_mut().zip(c) {
                    *acc += k * ci;
                }
            }
            stack.pop();
            flat.insert(j, out.clone());
            Ok(out)
        }
        let mut coupled = Vec::new();
        for Relation { joint: j, line, .. } in &relations {
            let (offset, coef) = flatten(
                *j,
                &relations,
                &relation_of,
                &indep,
                &mut flat,
                &mut Vec::new(),
            )
            .map_err(|cycle| {
                let names: Vec<&str> = cycle
                    .iter()
                    .map(|&i| d.joints[topo.joint[i]].name.as_str())
                    .collect();
                err(
                    *line,
                    format!("the explicit relations form a cycle: {}", names.join(" → ")),
                )
            })?;
            debug_assert_eq!(coef.len(), n_ind);
            coupled.push(Coupled {
                joint: *j,
                offset,
                coef,
            });
        }
        // Evaluate relations in tree order (any order is right once flattened).
        coupled.sort_by_key(|c| c.joint);

        let mut loops = Vec::new();
        for l in &ann.loops {
            let frame = |f: &crate::model::annotation::LoopFrame,
                         role: &str|
             -> Result<(usize, Transform<S>), ModelError> {
                let li = d.link(&f.link).ok_or_else(|| {
                    err(
                        l.line,
                        format!(
                            "loop joint '{}': {role} link '{}' is not a link of the URDF",
                            l.name, f.link
                        ),
                    )
                })?;
                let (body, x) = &link_frame[li];
                let off = Transform {
                    rot: rpy(
                        S::from_f64(f.rpy[0]),
                        S::from_f64(f.rpy[1]),
                        S::from_f64(f.rpy[2]),
                    ),
                    pos: lift3(&f.xyz.into()),
                };
                Ok((*body, x.compose(&off)))
            };
            let parent = frame(&l.parent, "parent")?;
            let child = frame(&l.child, "child")?;
            if parent.0 == child.0 {
                return Err(err(
                    l.line,
                    format!(
                        "loop joint '{}' joins links '{}' and '{}', which are rigidly attached to each other: no loop is closed",
                        l.name, l.parent.link, l.child.link
                    ),
                ));
            }
            let axis: V3<S> = lift3(&l.axis.into());
            loops.push(LoopModel {
                name: l.name.clone(),
                kind: l.kind,
                parent,
                child,
                axis,
            });
        }
        let mut reference_q = vec![0.0; n];
        for (name, v, line) in &ann.reference {
            reference_q[moving(name, *line, "reference joint")? - 1] = *v;
        }
        Ok(ClosureModel {
            independent: indep,
            actuated,
            passive,
            coupled,
            loops,
            reference_q,
            affine: None,
        })
    }
}
