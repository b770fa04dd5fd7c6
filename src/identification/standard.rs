//! The standard parameters θ of a closed chain and its regressor Y_c (τ_c = Y_c θ).
//!
//! Per numbered body i (its link and everything fixed to it, in tree order), the ten inertial
//! parameters in its own frame, about its origin (the joint axis' point):
//! `<link>/Ixx Ixy Ixz Iyy Iyz Izz mx my mz m`, then the drive terms of joint i:
//! `<joint>/armature viscous coulomb`, and `<joint>/offset` if it is actuated. The link named
//! is the one the joint moves. The rotational inertia here is about the body's origin, not the
//! centre of mass as in `<inertial>` (`ixx` … in [`crate::model::ParamId`]): the regressor is
//! linear in these, not in those. Likewise `m` is the body's mass, the links fixed to it
//! included, where `<link>/mass` is the link's own.

use nalgebra::DMatrix;

use crate::closed_chain::ClosedChain;
use crate::dynamics::{Workspace, coulomb_sign, regressor};
use crate::model::Model;

/// The kinds of a body's inertial standard parameters, in θ's order.
pub const INERTIAL: [&str; 10] = [
    "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz", "mx", "my", "mz", "m",
];
/// Where each of [`INERTIAL`] sits in the tree regressor's ten columns of a body
/// ([`crate::dynamics::regressor`]: m, mx, my, mz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz).
const FROM_TREE: [usize; 10] = [4, 5, 6, 7, 8, 9, 1, 2, 3, 0];

/// What one standard parameter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StandardParameter {
    /// Body `body`'s inertial parameter [`INERTIAL`]`[kind]`.
    Inertial {
        body: usize,
        kind: usize,
    },
    /// Tree joint `joint`'s armature.
    Armature {
        joint: usize,
    },
    Viscous {
        joint: usize,
    },
    Coulomb {
        joint: usize,
    },
    /// Actuator `actuator`'s offset (an index into τ_c).
    Offset {
        actuator: usize,
    },
}

/// θ: every standard parameter of a model, its name and nominal value.
#[derive(Clone, Debug)]
pub struct StandardParameters {
    pub parameters: Vec<StandardParameter>,
    pub names: Vec<String>,
    pub values: Vec<f64>,
}

impl StandardParameters {
    pub fn of(model: &Model) -> StandardParameters {
        let d = model.description();
        let mut parameters = Vec::new();
        for i in 1..=model.n() {
            parameters.extend(
                (0..INERTIAL.len()).map(|kind| StandardParameter::Inertial { body: i, kind }),
            );
            parameters.push(StandardParameter::Armature { joint: i });
            parameters.push(StandardParameter::Viscous { joint: i });
            parameters.push(StandardParameter::Coulomb { joint: i });
            if let Some(actuator) = model.actuated.iter().position(|&j| j == i) {
                parameters.push(StandardParameter::Offset { actuator });
            }
        }
        let link = |i: usize| &d.links[model.moving_link_index(i)].name;
        let joint = |i: usize| &model.joint_names[i];
        let names = parameters
            .iter()
            .map(|p| match *p {
                StandardParameter::Inertial { body, kind } => {
                    format!("{}/{}", link(body), INERTIAL[kind])
                }
                StandardParameter::Armature { joint: j } => format!("{}/armature", joint(j)),
                StandardParameter::Viscous { joint: j } => format!("{}/viscous", joint(j)),
                StandardParameter::Coulomb { joint: j } => format!("{}/coulomb", joint(j)),
                StandardParameter::Offset { actuator } => {
                    format!("{}/offset", joint(model.actuated[actuator]))
                }
            })
            .collect();
        let values = parameters
            .iter()
            .map(|p| match *p {
                StandardParameter::Inertial { body, kind } => {
                    model.inertial_parameters(body)[FROM_TREE[kind]]
                }
                StandardParameter::Armature { joint } => model.drive(joint)[2],
                StandardParameter::Viscous { joint } => model.drive(joint)[0],
                StandardParameter::Coulomb { joint } => model.drive(joint)[1],
                StandardParameter::Offset { actuator } => model.drive(model.actuated[actuator])[3],
            })
            .collect();
        StandardParameters {
            parameters,
            names,
            values,
        }
    }

    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }
}

/// Y_c at a closed-chain state, sized once for a model.
pub struct ClosedRegressor {
    parameters: Vec<StandardParameter>,
    ws: Workspace<f64>,
    /// The tree's Y (n × 10n).
    tree: DMatrix<f64>,
    /// Y_c (n_a × θ).
    pub y: DMatrix<f64>,
}

impl ClosedRegressor {
    pub fn new(model: &Model, theta: &StandardParameters) -> ClosedRegressor {
        let n = model.n();
        ClosedRegressor {
            parameters: theta.parameters.clone(),
            ws: Workspace::new(model),
            tree: DMatrix::zeros(n, 10 * n),
            y: DMatrix::zeros(model.n_actuated(), theta.len()),
        }
    }

    /// Y_c at the state `chain` solved last (its q, q̇, q̈ and W).
    pub(crate) fn compute_at(&mut self, chain: &ClosedChain) {
        let cws = &chain.cws;
        self.compute(&chain.model, &cws.q, &cws.qd, &cws.qdd, &cws.w);
    }

    /// Y_c at the closed-chain state (q, q̇, q̈) of every tree joint with its W (n × n_a), as
    /// [`crate::pipeline::Pipeline`] gives them after a step.
    pub fn compute(&mut self, model: &Model, q: &[f64], qd: &[f64], qdd: &[f64], w: &DMatrix<f64>) {
        regressor(
            model,
            &mut self.ws,
            q,
            qd,
            qdd,
            &model.gravity,
            &mut self.tree,
        );
        self.y.fill(0.0);
        let na = self.y.nrows();
        for (c, p) in self.parameters.iter().enumerate() {
            // Y_c's column: Wᵀ times the tree column.
            let project = |y: &mut DMatrix<f64>, row: usize, t: f64| {
                for a in 0..na {
                    y[(a, c)] += w[(row, a)] * t;
                }
            };
            match *p {
                StandardParameter::Inertial { body, kind } => {
                    let col = 10 * (body - 1) + FROM_TREE[kind];
                    // Only the body's ancestors carry its torques.
                    let mut j = body;
                    while j > 0 {
                        project(&mut self.y, j - 1, self.tree[(j - 1, col)]);
                        j = model.father[j];
                    }
                }
                StandardParameter::Armature { joint } => {
                    project(&mut self.y, joint - 1, qdd[joint - 1])
                }
                StandardParameter::Viscous { joint } => {
                    project(&mut self.y, joint - 1, qd[joint - 1])
                }
                StandardParameter::Coulomb { joint } => {
                    project(&mut self.y, joint - 1, coulomb_sign(qd[joint - 1]))
                }
                StandardParameter::Offset { actuator } => self.y[(actuator, c)] = 1.0,
            }
        }
    }
}

/// The URDF link joint `i` moves (the body's own link; the others of the body are fixed to it).
pub(crate) fn moving_link(model: &Model, i: usize) -> &str {
    let d = model.description();
    &d.links[model.moving_link_index(i)].name
}

/// What the links fixed to body `i` add to its ten parameters (θ's order), from the
/// description: the body's inertia less its own link's.
pub(crate) fn fixed_to_body(model: &Model, i: usize) -> [f64; 10] {
    let total = model.inertial_parameters(i);
    let own = model.link_parameters(model.moving_link_index(i));
    std::array::from_fn(|k| total[FROM_TREE[k]] - own[FROM_TREE[k]])
}
