//! The loops checked once, when a closed chain is set up: they close at the reference
//! configuration, fix exactly the passive joints there and leave the actuated ones free; and
//! whether their solution is affine in the actuated joints (a parallelogram's is).

use std::fmt;

use nalgebra::DMatrix;

use super::solve::{CLOSED, residual, set_coupled, solve};
use super::{ClosureError, ClosureWorkspace, Guess};
use crate::kinematics::Poses;
use crate::model::Model;

/// What the check at load finds (constant afterwards).
#[derive(Clone, Debug)]
pub(crate) struct Assembly {
    /// The loops closed at the reference configuration: where every stream's first sample
    /// starts, so that every stream follows the assembly branch the URDF describes.
    pub(crate) reference_q: Vec<f64>,
    /// Set when the loops' solution is affine in the actuated joints: see [`Affine`].
    pub(crate) affine: Option<Affine>,
    /// How the reference configuration was found, when not as the file gives it.
    pub(crate) note: Option<String>,
}

/// Where the actuated joints go (rad or m) when the loops are singular at the reference a file
/// leaves implicit (all joints at 0), tried in turn.
const REFERENCE_SHIFTS: [f64; 4] = [0.1, -0.1, 0.3, -0.3];

/// A closure whose every joint is affine in the actuated ones, q = q_0 + W (q_a − q_a0) with a
/// constant W, so that J̇q̇ = 0. Found by testing that prediction at configurations spread
/// around the reference; every sample still evaluates the loop residual at the prediction and
/// falls back to Newton's method if the loops are not closed there.
#[derive(Clone, Debug)]
pub(crate) struct Affine {
    pub q0: Vec<f64>,
    pub qa0: Vec<f64>,
    /// n × n_a.
    pub w: DMatrix<f64>,
    /// J_p's condition number: constant, as J_p is where the closure is affine.
    pub condition: f64,
}

/// Why the loops of a model cannot be assembled as described: the file, the line of the
/// element concerned (the first `<loop:loop_joint>`, or `<loop:actuated>`) and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct AssemblyError {
    pub source: String,
    pub line: u32,
    pub kind: AssemblyErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum AssemblyErrorKind {
    /// The loops' constraint Jacobian in the passive joints has too low a rank at the
    /// reference: too many passive joints for these loops, or a singular reference.
    Singular {
        passive: Vec<String>,
        rank: usize,
        needed: usize,
    },
    /// Newton's method did not close the loops from the reference.
    DoesNotClose { loops: Vec<String>, residual: f64 },
    /// The loops also constrain the actuated joints: the actuated set is not independent.
    ActuatedConstrained {
        actuated: Vec<String>,
        passive: Vec<String>,
    },
}

impl fmt::Display for AssemblyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: ", self.source, self.line)?;
        match &self.kind {
            AssemblyErrorKind::Singular {
                passive,
                rank,
                needed,
            } => write!(
                f,
                "the loops cannot fix the passive joints ({}) at the reference configuration: their constraint Jacobian has rank {rank} < {needed} \
                 (too many passive joints for these loops, or the reference configuration is a singular one: give an assembled one in <loop:reference>)",
                passive.join(", ")
            ),
            AssemblyErrorKind::DoesNotClose { loops, residual } => write!(
                f,
                "the loops ({}) do not close near the reference configuration (residual {residual:.3e} m/rad): \
                 the loop frames must (nearly) meet there; give an assembled configuration in <loop:reference>",
                loops.join(", ")
            ),
            AssemblyErrorKind::ActuatedConstrained { actuated, passive } => write!(
                f,
                "the loops also constrain the actuated joints ({}): the passive joints ({}) cannot follow every actuated motion, so the actuated set is not independent",
                actuated.join(", "),
                passive.join(", ")
            ),
        }
    }
}

impl std::error::Error for AssemblyError {}

/// How far (relative) an actuated joint's constraint column may lie outside the passive
/// columns' span and the joint still count as free: a real file's over-constrained loop
/// (hinges parallel to 1e-7 rad) leaves it about 1e-7 out; a joint the loops really hold
/// (Cassie's knee, its rod's hinge 4.5° off the knee's, with both springs locked) lies far out.
const FREE: f64 = 1e-5;

impl Assembly {
    /// Closes the loops at the model's reference configuration and checks the joints' roles
    /// there; finds whether the closure is affine.
    pub(crate) fn check(model: &Model) -> Result<Assembly, AssemblyError> {
        let unchecked = Assembly {
            reference_q: model.reference_q.clone(),
            affine: None,
            note: None,
        };
        let Some(first) = model.loop_joints.first() else {
            // No loop to close: the coupled joints follow their relations.
            let mut q = model.reference_q.clone();
            set_coupled(&model.coupled, &model.independent, &mut q);
            return Ok(Assembly {
                reference_q: q,
                ..unchecked
            });
        };
        let names = |js: &[usize]| -> Vec<String> {
            js.iter().map(|&j| model.joint_names[j].clone()).collect()
        };
        let d = model.description();
        let error = |line: u32, kind| AssemblyError {
            source: d.source.clone(),
            line,
            kind,
        };
        let na = model.actuated.len();
        let zeros = vec![0.0; na];
        let attempt = |start: &[f64]| -> Result<ClosureWorkspace, ClosureError> {
            let mut poses = Poses::new(model);
            let mut cws = ClosureWorkspace::new(model);
            let qa: Vec<f64> = model.actuated.iter().map(|&j| start[j - 1]).collect();
            solve(
                model,
                &unchecked,
                &mut cws,
                &mut poses,
                (&qa, &zeros, &zeros),
                Guess::Exact(start),
            )?;
            Ok(cws)
        };
        let mut result = attempt(&model.reference_q);
        let mut note = None;
        if matches!(result, Err(ClosureError::Singular { .. })) && d.annotation.reference.is_empty()
        {
            // No configuration given (every URDF+ file), and the mechanism is drawn at a
            // singular one (a four-bar laid flat): the actuated joints are moved off it.
            for shift in REFERENCE_SHIFTS {
                let mut start = model.reference_q.clone();
                for &j in &model.actuated {
                    start[j - 1] += shift;
                }
                if let Ok(c) = attempt(&start) {
                    note = Some(format!(
                        "the loops are singular with every joint at 0, so they were closed with the actuated joints at {shift} (rad or m); give <loop:reference> to choose another assembly"
                    ));
                    result = Ok(c);
                    break;
                }
            }
        }
        let cws = result.map_err(|e| match e {
            ClosureError::Singular { rank, needed, .. } => error(
                first.line,
                AssemblyErrorKind::Singular {
                    passive: names(&model.passive),
                    rank,
                    needed,
                },
            ),
            // From an exact start no continuation runs: only Newton's own failures remain.
            ClosureError::NoConvergence { residual, .. }
            | ClosureError::OpensLoop { rate: residual }
            | ClosureError::TooFar { span: residual }
            | ClosureError::AngleTooLarge {
                value: residual, ..
            } => error(
                first.line,
                AssemblyErrorKind::DoesNotClose {
                    loops: model.loop_joints.iter().map(|l| l.name.clone()).collect(),
                    residual,
                },
            ),
        })?;
        // The actuated joints must be free: their constraint columns lie in the passive ones'
        // span.
        let lhs = &cws.jp * &cws.x_lc + &cws.ja;
        // Relative to the actuated columns, so that the test is one of angles whatever the
        // robot's size.
        if lhs.norm() > FREE * cws.ja.norm() {
            let line = d.annotation.actuated.as_ref().map_or(first.line, |a| a.1);
            return Err(error(
                line,
                AssemblyErrorKind::ActuatedConstrained {
                    actuated: names(&model.actuated),
                    passive: names(&model.passive),
                },
            ));
        }
        let affine = find_affine(model, &cws);
        Ok(Assembly {
            reference_q: cws.q,
            affine,
            note,
        })
    }

    /// Whether the loops' solution is affine in the actuated joints (W constant; samples skip
    /// Newton's method).
    pub(crate) fn is_affine(&self) -> bool {
        self.affine.is_some()
    }

    /// The same assembly without the affine shortcut: for a model whose seeded parameter may
    /// move the affine solution, and to compare with Newton's method.
    pub(crate) fn without_affine(&self) -> Assembly {
        Assembly {
            reference_q: self.reference_q.clone(),
            affine: None,
            note: self.note.clone(),
        }
    }
}

/// Whether the closure of `model` (just solved at its reference by `cws`) is affine in the
/// actuated joints: the prediction q_0 + W (q_a − q_a0) closes the loops to rounding at 16
/// configurations spread over ±0.8 rad (or m) around the reference.
fn find_affine(model: &Model, cws: &ClosureWorkspace) -> Option<Affine> {
    let na = model.actuated.len();
    let af = Affine {
        q0: cws.q.clone(),
        qa0: model.actuated.iter().map(|&j| cws.q[j - 1]).collect(),
        w: cws.w.clone(),
        condition: cws.condition,
    };
    let mut test = ClosureWorkspace::new(model);
    let mut poses = Poses::new(model);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..16 {
        test.q.copy_from_slice(&af.q0);
        for k in 0..na {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let d = 1.6 * ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.8;
            for i in 0..model.n() {
                test.q[i] += af.w[(i, k)] * d;
            }
        }
        let res = residual(model, &mut test, &mut poses);
        if res.is_nan() || res > CLOSED {
            return None;
        }
    }
    Some(af)
}
