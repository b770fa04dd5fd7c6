//! What the robot is: built once from a [`Description`], then constant (Pinocchio's `Model`).

pub mod annotation;
mod joint;
pub mod parameters;
pub mod topology;
pub mod urdf;

use std::fmt;

use crate::closure::ClosureModel;
use crate::scalar::Scalar;
use crate::spatial::{Inertia, M3, Transform, V3, lift3, rpy};
pub use joint::JointForm;
pub use parameters::ParamId;
pub use topology::Topology;
pub use urdf::{Description, JointType};

/// An error in a robot description: where (file and line) and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    pub source: String,
    pub line: u32,
    pub message: String,
}

impl ModelError {
    pub fn new(source: String, line: u32, message: String) -> Self {
        ModelError {
            source,
            line,
            message,
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: {}", self.source, self.line, self.message)
        } else {
            write!(f, "{}: {}", self.source, self.message)
        }
    }
}

impl std::error::Error for ModelError {}

pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// The virtual open tree (the paper's cut robot) and its closure, in numbering from the base.
/// Per-link vectors have `n + 1` entries; entry 0 is the base.
#[derive(Clone, Debug)]
pub struct Model<S: Scalar = f64> {
    pub topology: Topology,
    /// FATHER array (a copy of `topology.father`, kept here because every algorithm reads it).
    pub father: Vec<usize>,
    pub kind: Vec<JointType>,
    /// Joint axis, a unit vector in the joint's (= its link's) frame.
    pub axis: Vec<V3<S>>,
    /// Pose of joint `i`'s frame in link `father[i]`'s frame at q = 0.
    pub x_tree: Vec<Transform<S>>,
    /// The form of joint `i` (its axis and `x_tree[i]`'s rotation), for the shortcuts of
    /// `joint.rs`.
    pub form: Vec<JointForm>,
    /// Inertia of link `i` with everything fixed to it folded in, in its own frame.
    pub inertia: Vec<Inertia<S>>,
    /// For every URDF link: the numbered link it rides on and its pose in that link's frame.
    pub link_frame: Vec<(usize, Transform<S>)>,
    /// Gravity in base coordinates.
    pub gravity: V3<S>,
    /// Name of the URDF joint that moves link `i` (entry 0 is empty).
    pub joint_names: Vec<String>,
    pub closure: ClosureModel<S>,
}

impl<S: Scalar> Model<S> {
    /// Number of tree joints.
    pub fn n(&self) -> usize {
        self.father.len() - 1
    }

    /// Builds the model; with `seed`, every quantity carries the derivative with respect to that
    /// parameter (meaningful for `S = Dual`).
    pub fn build(
        d: &Description,
        gravity: [f64; 3],
        seed: Option<ParamId>,
    ) -> Result<Model<S>, ModelError> {
        let topology = Topology::new(d);
        let n = topology.n();
        let origin = |ji: usize| -> Transform<S> {
            let j = &d.joints[ji];
            let p = |kind: usize, v: f64| {
                if seed == Some(ParamId::Origin { joint: ji, kind }) {
                    S::seeded(v)
                } else {
                    S::from_f64(v)
                }
            };
            Transform {
                rot: rpy(p(3, j.rpy[0]), p(4, j.rpy[1]), p(5, j.rpy[2])),
                pos: V3::new(p(0, j.xyz[0]), p(1, j.xyz[1]), p(2, j.xyz[2])),
            }
        };
        let link_frame: Vec<(usize, Transform<S>)> = topology
            .link_body
            .iter()
            .map(|(body, chain)| {
                (
                    *body,
                    chain
                        .iter()
                        .fold(Transform::identity(), |x, &ji| x.compose(&origin(ji))),
                )
            })
            .collect();

        let mut kind = vec![JointType::Fixed];
        let mut axis = vec![V3::zeros()];
        let mut x_tree = vec![Transform::identity()];
        let mut form = vec![JointForm::BASE];
        let mut joint_names = vec![String::new()];
        for i in 1..=n {
            let ji = topology.joint[i];
            let j = &d.joints[ji];
            kind.push(j.kind);
            axis.push(lift3(&j.axis.into()));
            x_tree.push(link_frame[j.parent].1.compose(&origin(ji)));
            form.push(JointForm::of(j.kind, &j.axis.into(), &x_tree[i]));
            joint_names.push(j.name.clone());
        }

        let mut inertia = vec![Inertia::zero(); n + 1];
        for (l, link) in d.links.iter().enumerate() {
            let Some(i) = &link.inertial else { continue };
            let p = |kind: usize, v: f64| {
                if seed == Some(ParamId::Inertial { link: l, kind }) {
                    S::seeded(v)
                } else {
                    S::from_f64(v)
                }
            };
            let [xx, xy, xz, yy, yz, zz] = [4, 5, 6, 7, 8, 9].map(|k| p(k, i.inertia[k - 4]));
            let r = rpy(
                S::from_f64(i.rpy[0]),
                S::from_f64(i.rpy[1]),
                S::from_f64(i.rpy[2]),
            );
            let i_com = r * M3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz) * r.transpose();
            let c = V3::new(p(1, i.xyz[0]), p(2, i.xyz[1]), p(3, i.xyz[2]));
            let own = Inertia::from_com(p(0, i.mass), &c, &i_com);
            let (body, x) = &link_frame[l];
            inertia[*body] = inertia[*body].add(&own.to_parent(x));
        }

        let closure = ClosureModel::build(d, &topology, &link_frame)?;
        Ok(Model {
            father: topology.father.clone(),
            topology,
            kind,
            axis,
            form,
            x_tree,
            inertia,
            link_frame,
            gravity: lift3(&gravity.into()),
            joint_names,
            closure,
        })
    }

    /// Names of the actuated joints, in URDF order (the order of τ_c everywhere).
    pub fn actuated_names(&self) -> Vec<String> {
        self.closure
            .actuated
            .iter()
            .map(|&i| self.joint_names[i].clone())
            .collect()
    }

    /// Tree index of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names
            .iter()
            .skip(1)
            .position(|n| n == name)
            .map(|i| i + 1)
    }
}

impl Model<f64> {
    /// The model of `d` with default gravity, checked: its loops close at the zero configuration
    /// and fix exactly the passive joints.
    pub fn new(d: &Description) -> Result<Model<f64>, ModelError> {
        Self::with_gravity(d, DEFAULT_GRAVITY)
    }

    pub fn with_gravity(d: &Description, gravity: [f64; 3]) -> Result<Model<f64>, ModelError> {
        let mut m = Model::build(d, gravity, None)?;
        crate::closure::check_mobility(&mut m)
            .map_err(|msg| ModelError::new(d.source.clone(), 0, msg))?;
        Ok(m)
    }
}
