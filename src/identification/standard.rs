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
use crate::dynamics::{Workspace, coulomb_sign, regressor, regressor_from_motion};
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

/// What one column of Y_c is made of.
#[derive(Clone, Copy, Debug)]
enum Column {
    /// Column `col` of Wᵀ Y (a body's inertial parameter).
    Tree(usize),
    /// Row `row` of Wᵀ (joint `row + 1`'s drive term) times q̈, q̇ or the Coulomb sign there.
    Acceleration(usize),
    Velocity(usize),
    CoulombSign(usize),
    /// The unit column of actuator `a`.
    Offset(usize),
}

/// Y_c at a closed-chain state, sized once for a model.
pub struct ClosedRegressor {
    /// Per θ column, what it is.
    columns: Vec<Column>,
    ws: Workspace<f64>,
    /// The tree's Y (n × 10n), and Wᵀ Y (n_a × 10n).
    tree: DMatrix<f64>,
    projected: DMatrix<f64>,
    /// Y_c (n_a × θ).
    pub y: DMatrix<f64>,
}

impl ClosedRegressor {
    pub fn new(model: &Model, theta: &StandardParameters) -> ClosedRegressor {
        let n = model.n();
        let columns = theta
            .parameters
            .iter()
            .map(|p| match *p {
                StandardParameter::Inertial { body, kind } => {
                    Column::Tree(10 * (body - 1) + FROM_TREE[kind])
                }
                StandardParameter::Armature { joint } => Column::Acceleration(joint - 1),
                StandardParameter::Viscous { joint } => Column::Velocity(joint - 1),
                StandardParameter::Coulomb { joint } => Column::CoulombSign(joint - 1),
                StandardParameter::Offset { actuator } => Column::Offset(actuator),
            })
            .collect();
        let na = model.n_actuated();
        ClosedRegressor {
            columns,
            ws: Workspace::new(model),
            tree: DMatrix::zeros(n, 10 * n),
            projected: DMatrix::zeros(na, 10 * n),
            y: DMatrix::zeros(na, theta.len()),
        }
    }

    /// Y_c at the state `chain` solved last (its q, q̇, q̈ and W), from the poses and link
    /// motions its RNEA left.
    pub(crate) fn compute_at(&mut self, chain: &mut ClosedChain) {
        chain.place_every_link();
        regressor_from_motion(&chain.model, &mut chain.ws, &mut self.tree);
        let cws = &chain.cws;
        self.project(&cws.qd, &cws.qdd, &cws.w);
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
        self.project(qd, qdd, w);
    }

    /// Y_c = Wᵀ [Y | Y_drive] (+ the offsets' columns) from the tree's Y in `self.tree`: one
    /// dense product (Y is zero off its ancestor rows, so it equals the sum over them).
    fn project(&mut self, qd: &[f64], qdd: &[f64], w: &DMatrix<f64>) {
        w.tr_mul_to(&self.tree, &mut self.projected);
        for (c, column) in self.columns.iter().enumerate() {
            let (row, t) = match *column {
                Column::Tree(col) => {
                    self.y.set_column(c, &self.projected.column(col));
                    continue;
                }
                Column::Offset(a) => {
                    self.y.column_mut(c).fill(0.0);
                    self.y[(a, c)] = 1.0;
                    continue;
                }
                Column::Acceleration(row) => (row, qdd[row]),
                Column::Velocity(row) => (row, qd[row]),
                Column::CoulombSign(row) => (row, coulomb_sign(qd[row])),
            };
            for a in 0..self.y.nrows() {
                self.y[(a, c)] = w[(row, a)] * t;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closure::Guess;
    use crate::model::Description;

    /// `compute_at` (from the RNEA's motion) gives `compute`'s Y_c (its own forward pass), and
    /// Y_c θ is the τ_c of the closed chain's RNEA, on robots with loops, couplings and drive
    /// terms.
    #[test]
    fn compute_at_is_compute_and_gives_tau_c() {
        for file in [
            "five_link.urdf",
            "five_link_explicit.urdf",
            "palletizer.urdf",
            "four_bar.urdf",
        ] {
            let path = format!("{}/urdf/{file}", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).unwrap().replace(
                "</joint>",
                "<dynamics damping=\"0.3\" friction=\"0.2\"/></joint>",
            );
            let d = Description::from_str(&text, file).unwrap();
            let model = Model::new(&d).unwrap();
            let theta = StandardParameters::of(&model);
            let mut chain = ClosedChain::check(model.clone()).unwrap();
            let (mut at, mut full) = (
                ClosedRegressor::new(&model, &theta),
                ClosedRegressor::new(&model, &theta),
            );
            let na = model.n_actuated();
            let reference: Vec<f64> = model
                .actuated()
                .iter()
                .map(|&i| chain.assembly.reference_q[i - 1])
                .collect();
            for k in 0..5 {
                let s = k as f64;
                let q: Vec<f64> = (0..na)
                    .map(|a| reference[a] + 0.05 * (s + a as f64).sin())
                    .collect();
                let qd: Vec<f64> = (0..na).map(|a| 0.4 * (1.3 * s + a as f64).cos()).collect();
                let qdd: Vec<f64> = (0..na).map(|a| 0.7 * (0.7 * s - a as f64).sin()).collect();
                chain
                    .inverse_dynamics((&q, &qd, &qdd), Guess::Stream)
                    .unwrap();
                at.compute_at(&mut chain);
                let c = &chain.cws;
                full.compute(&model, &c.q, &c.qd, &c.qdd, &c.w);
                let scale = full.y.amax().max(1.0);
                assert!((&at.y - &full.y).amax() <= 1e-12 * scale, "{file}");
                let tau = &full.y * nalgebra::DVector::from_column_slice(&theta.values);
                for a in 0..na {
                    let want = chain.tau_c[a];
                    assert!(
                        (tau[a] - want).abs() <= 1e-9 * (1.0 + want.abs()),
                        "{file}: {} vs {want}",
                        tau[a]
                    );
                }
            }
        }
    }
}
