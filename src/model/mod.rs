//! What the robot is: built once from a [`Description`], then constant (Pinocchio's `Model`).
//!
//! [`Model::new`] checks the description once: the tree, the FATHER array, every name the loop
//! annotation uses. [`Model::cast`] and [`Model::seeded`] make the same model in another scalar
//! (a seeded one carries the derivative by one parameter) without checking anything again.

mod annotation;
mod elements;
mod error;
mod joint;
mod loops;
mod mjcf;
mod mjcf_write;
mod parameters;
mod sdf;
mod topology;
mod urdf;
mod urdfplus;
mod write;

use std::sync::Arc;

use crate::scalar::{Dual, Scalar};
use crate::spatial::{Inertia, M3, Transform, V3, lift3, rpy};
pub(crate) use annotation::LoopKind;
pub use annotation::NAMESPACE;
pub use error::{ModelError, ModelWarning};
pub(crate) use joint::JointForm;
pub(crate) use loops::{Coupled, LoopJoint};
pub use parameters::{ParamId, ParameterError};
pub use sdf::ReadOptions;
pub(crate) use topology::Topology;
#[cfg(feature = "cli")]
pub(crate) use urdf::{DRIVE_KINDS, JointDesc};
pub use urdf::{Description, Format, JointType};
pub use write::convert;
#[cfg(feature = "cli")]
pub(crate) use write::{NewInertial, with_values};

pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// The largest gravity (m/s², its norm) a model takes: 100 g, beyond any robot's world.
pub const MAX_GRAVITY: f64 = 1e3;

/// The largest length (m) a model takes: joint origins, centres of mass, loop-joint frames.
/// Beyond it no robot exists, and products of such numbers leave the doubles.
pub const MAX_LENGTH: f64 = 1e6;
/// The largest angle (rad) of an `rpy`.
pub const MAX_RPY: f64 = 1e3;
/// The largest link mass (kg) and moment of inertia (kg m²).
pub const MAX_MASS: f64 = 1e9;
pub const MAX_INERTIA: f64 = 1e12;
/// The largest drive term (N·m·s/rad, N·m, kg·m²; N and m for a prismatic joint).
pub const MAX_DRIVE: f64 = 1e9;
/// The largest number of the loop annotation (coupling coefficients and offsets, reference
/// positions).
pub const MAX_ANNOTATION_NUMBER: f64 = 1e6;

/// Whether `g` is a gravity a model takes: finite, of norm at most [`MAX_GRAVITY`].
pub fn gravity_is_plausible(g: [f64; 3]) -> bool {
    g.iter().all(|x| x.is_finite())
        && (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt() <= MAX_GRAVITY
}

/// An explicit relation q_joint = offset + Σ coefficient · q_term, on tree numbers, with every
/// term an independent (actuated or passive) joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    pub joint: usize,
    pub offset: f64,
    /// `(term joint, coefficient)`.
    pub terms: Vec<(usize, f64)>,
}

/// What a tree joint is in the closed chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Driven: its position q_a is an input, τ_c its torque.
    Actuated,
    /// Fixed by the loop closure (q_p).
    Passive,
    /// Fixed by an explicit relation (`<loop:coupling>` or `<mimic>`).
    Coupled,
}

/// The virtual open tree (the paper's cut robot) and its loop description, numbered from the
/// base. Per-link vectors have `n + 1` entries, entry 0 being the base; joint vectors (q, τ)
/// have `n`, joint `i` at index `i - 1`.
#[derive(Clone, Debug)]
pub struct Model<S: Scalar = f64> {
    pub(crate) description: Arc<Description>,
    pub(crate) topology: Topology,
    /// The FATHER array: `father[i] < i` for link `i` in `1..=n`; `father[0] = 0` stands for the
    /// paper's −1.
    pub(crate) father: Vec<usize>,
    pub(crate) kind: Vec<JointType>,
    /// Joint axis, a unit vector in the joint's (= its link's) frame.
    pub(crate) axis: Vec<V3<S>>,
    /// Pose of joint `i`'s frame in link `father[i]`'s frame at q = 0.
    pub(crate) x_tree: Vec<Transform<S>>,
    /// The form of joint `i` (its axis and `x_tree[i]`), for the shortcuts of `joint.rs`.
    pub(crate) form: Vec<JointForm>,
    /// Inertia of link `i` with everything fixed to it folded in, in its own frame.
    pub(crate) inertia: Vec<Inertia<S>>,
    /// For every URDF link: the numbered link it rides on and its pose in that link's frame.
    pub(crate) link_frame: Vec<(usize, Transform<S>)>,
    /// Gravity in base coordinates.
    pub(crate) gravity: V3<S>,
    /// Joint `i`'s drive terms: viscous, Coulomb, armature, offset (`dynamics::drive`).
    pub(crate) drive: Vec<[S; 4]>,
    /// Whether any drive term is nonzero (or seeded): else their pass is skipped.
    pub(crate) has_drive: bool,
    /// Name of the URDF joint that moves link `i` (entry 0 is empty).
    pub(crate) joint_names: Vec<String>,
    /// Tree indices of the actuated joints, in URDF order (the order of τ_c everywhere).
    pub(crate) actuated: Vec<usize>,
    /// Tree indices of the passive joints, in tree order.
    pub(crate) passive: Vec<usize>,
    /// The independent coordinates, actuated then passive: what [`Coupled::coef`] indexes.
    pub(crate) independent: Vec<usize>,
    pub(crate) coupled: Vec<Coupled>,
    pub(crate) loop_joints: Vec<LoopJoint<S>>,
    /// The configuration `<loop:reference>` gives (other joints 0); where the loops are closed
    /// at load (`closure::Assembly`).
    pub(crate) reference_q: Vec<f64>,
    loop_links: Vec<(usize, usize)>,
    gravity_f64: [f64; 3],
}

impl Model<f64> {
    /// The model of `d` under the default gravity (−9.81 m/s² along z).
    pub fn new(d: &Description) -> Result<Model, ModelError> {
        Self::with_gravity(d, DEFAULT_GRAVITY)
    }

    /// The model of `d` with gravity `gravity` (base coordinates, m/s²).
    pub fn with_gravity(d: &Description, gravity: [f64; 3]) -> Result<Model, ModelError> {
        if !gravity_is_plausible(gravity) {
            return Err(ModelError::at(
                &d.source,
                1,
                format!(
                    "gravity {gravity:?} is not three finite numbers of norm at most {MAX_GRAVITY} m/s²"
                ),
            ));
        }
        let topology = Topology::new(d);
        let roles = loops::Roles::resolve(d, &topology)?;
        let joint_names = std::iter::once(String::new())
            .chain((1..=topology.n()).map(|i| d.joints[topology.joint[i]].name.clone()))
            .collect();
        let kind = std::iter::once(JointType::Fixed)
            .chain((1..=topology.n()).map(|i| d.joints[topology.joint[i]].kind))
            .collect();
        let skeleton = Model::<f64> {
            description: Arc::new(d.clone()),
            father: topology.father.clone(),
            topology,
            kind,
            axis: Vec::new(),
            x_tree: Vec::new(),
            form: Vec::new(),
            inertia: Vec::new(),
            link_frame: Vec::new(),
            gravity: V3::zeros(),
            drive: Vec::new(),
            has_drive: false,
            joint_names,
            actuated: roles.actuated,
            passive: roles.passive,
            independent: roles.independent,
            coupled: roles.coupled,
            loop_joints: Vec::new(),
            reference_q: roles.reference_q,
            loop_links: roles.loop_links,
            gravity_f64: gravity,
        };
        Ok(skeleton.cast())
    }

    /// Reads and models a URDF file (with its loop annotation) under the default gravity.
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Model, ModelError> {
        Self::new(&Description::from_file(path.as_ref())?)
    }

    /// The same model with another gravity.
    pub fn with_gravity_of(&self, gravity: [f64; 3]) -> Result<Model, ModelError> {
        Self::with_gravity(&self.description, gravity)
    }

    /// The same model in dual numbers, every number derived from the description with `p`
    /// seeded: each quantity carries its derivative by `p` (Pinocchio's `model.cast<T>()`, with
    /// a direction).
    pub fn seeded(&self, p: ParamId) -> Model<Dual> {
        self.numbers(Some(p))
    }
}

/// The origin of URDF joint `ji` in `T`, `seed` (if one of its numbers) carrying tangent 1.
fn origin<T: Scalar>(d: &Description, ji: usize, seed: Option<ParamId>) -> Transform<T> {
    let j = &d.joints[ji];
    let p = |kind: usize, v: f64| {
        if seed == Some(ParamId::Origin { joint: ji, kind }) {
            T::seeded(v)
        } else {
            T::from_f64(v)
        }
    };
    Transform {
        rot: rpy(p(3, j.rpy[0]), p(4, j.rpy[1]), p(5, j.rpy[2])),
        pos: V3::new(p(0, j.xyz[0]), p(1, j.xyz[1]), p(2, j.xyz[2])),
    }
}

/// A link's frame in its body's: the origins of the fixed joints `chain` composed.
fn frame<T: Scalar>(d: &Description, chain: &[usize], seed: Option<ParamId>) -> Transform<T> {
    chain.iter().fold(Transform::identity(), |x, &ji| {
        x.compose(&origin(d, ji, seed))
    })
}

/// URDF link `l`'s spatial inertia in its body's frame (`x`: the link's frame there), `seed`
/// (if one of its numbers) carrying tangent 1; `None` for a link without `<inertial>`.
fn link_inertia<T: Scalar>(
    d: &Description,
    l: usize,
    seed: Option<ParamId>,
    x: &Transform<T>,
) -> Option<Inertia<T>> {
    let i = d.links[l].inertial.as_ref()?;
    let p = |kind: usize, v: f64| {
        if seed == Some(ParamId::Inertial { link: l, kind }) {
            T::seeded(v)
        } else {
            T::from_f64(v)
        }
    };
    let [xx, xy, xz, yy, yz, zz] = [4, 5, 6, 7, 8, 9].map(|k| p(k, i.inertia[k - 4]));
    let r = rpy(
        T::from_f64(i.rpy[0]),
        T::from_f64(i.rpy[1]),
        T::from_f64(i.rpy[2]),
    );
    let i_com = r * M3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz) * r.transpose();
    let c = V3::new(p(1, i.xyz[0]), p(2, i.xyz[1]), p(3, i.xyz[2]));
    Some(Inertia::from_com(p(0, i.mass), &c, &i_com).to_parent(x))
}

impl<S: Scalar> Model<S> {
    /// The same model in the scalar `T` (Pinocchio's `model.cast<T>()`).
    pub fn cast<T: Scalar>(&self) -> Model<T> {
        self.numbers(None)
    }

    /// Every number of the model, from the description, in `T`, with `seed` (if any) carrying
    /// tangent 1; the structure (numbering, roles, names) is this model's, checked once.
    fn numbers<T: Scalar>(&self, seed: Option<ParamId>) -> Model<T> {
        let d = &*self.description;
        let topology = &self.topology;
        let n = topology.n();
        let joint_origin = |ji: usize| origin::<T>(d, ji, seed);
        let link_frame: Vec<(usize, Transform<T>)> = topology
            .link_body
            .iter()
            .map(|(body, chain)| (*body, frame(d, chain, seed)))
            .collect();
        let mut axis = vec![V3::zeros()];
        let mut x_tree = vec![Transform::identity()];
        let mut form = vec![JointForm::BASE];
        for i in 1..=n {
            let j = &d.joints[topology.joint[i]];
            axis.push(lift3(&j.axis.into()));
            x_tree.push(
                link_frame[j.parent]
                    .1
                    .compose(&joint_origin(topology.joint[i])),
            );
            form.push(JointForm::of(j.kind, &j.axis.into(), &x_tree[i]));
        }
        let mut drive = vec![[T::zero(); 4]; n + 1];
        for (i, terms) in drive.iter_mut().enumerate().skip(1) {
            let ji = topology.joint[i];
            for (kind, t) in terms.iter_mut().enumerate() {
                let v = d.joints[ji].drive.values[kind];
                *t = if seed == Some(ParamId::Drive { joint: ji, kind }) {
                    T::seeded(v)
                } else {
                    T::from_f64(v)
                };
            }
        }
        let has_drive = matches!(seed, Some(ParamId::Drive { .. }))
            || (1..=n).any(|i| {
                d.joints[topology.joint[i]]
                    .drive
                    .values
                    .iter()
                    .any(|&v| v != 0.0)
            });
        let mut inertia = vec![Inertia::zero(); n + 1];
        for l in 0..d.links.len() {
            let (body, x) = &link_frame[l];
            if let Some(own) = link_inertia(d, l, seed, x) {
                inertia[*body] = inertia[*body].add(&own);
            }
        }
        let mut loop_joints = loops::loop_joints(d, &self.loop_links, &link_frame);
        // A seeded origin may tilt a joint out of a loop's plane: such a model keeps all rows,
        // so that the tangent of every row is checked.
        if !matches!(seed, Some(ParamId::Origin { .. })) {
            for l in &mut loop_joints {
                l.plane = loops::plane_of(l, &self.father, &self.kind, &axis, &x_tree);
            }
        }
        Model {
            description: Arc::clone(&self.description),
            topology: self.topology.clone(),
            father: self.father.clone(),
            kind: self.kind.clone(),
            axis,
            x_tree,
            form,
            inertia,
            loop_joints,
            link_frame,
            gravity: lift3(&self.gravity_f64.into()),
            drive,
            has_drive,
            joint_names: self.joint_names.clone(),
            actuated: self.actuated.clone(),
            passive: self.passive.clone(),
            independent: self.independent.clone(),
            coupled: self.coupled.clone(),
            reference_q: self.reference_q.clone(),
            loop_links: self.loop_links.clone(),
            gravity_f64: self.gravity_f64,
        }
    }

    /// Number of tree joints.
    pub fn n(&self) -> usize {
        self.father.len() - 1
    }

    /// Number of actuated joints (the length of q_a and τ_c).
    pub fn n_actuated(&self) -> usize {
        self.actuated.len()
    }

    /// The robot as written.
    pub fn description(&self) -> &Description {
        &self.description
    }

    /// The FATHER array (`father()[i]` for link `i` in `1..=n`; entry 0, the base, is 0).
    pub fn father(&self) -> &[usize] {
        &self.father
    }

    /// Every tree joint's name, in tree order (joint `i` at index `i - 1`).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names[1..]
    }

    /// Tree number (1-based) of URDF joint `joint` (an index into the description's joints);
    /// `None` for a fixed joint.
    pub(crate) fn tree_index_of_joint(&self, joint: usize) -> Option<usize> {
        (1..=self.n()).find(|&i| self.topology.joint[i] == joint)
    }

    /// Tree number (1-based) of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names
            .iter()
            .skip(1)
            .position(|n| n == name)
            .map(|i| i + 1)
    }

    /// Tree numbers of the actuated joints, in URDF order (the order of q_a and τ_c).
    pub fn actuated(&self) -> &[usize] {
        &self.actuated
    }

    /// Tree numbers of the passive joints (fixed by the loops), in tree order.
    pub fn passive(&self) -> &[usize] {
        &self.passive
    }

    /// Names of the actuated joints, in URDF order.
    pub fn actuated_names(&self) -> Vec<String> {
        self.actuated
            .iter()
            .map(|&i| self.joint_names[i].clone())
            .collect()
    }

    /// What tree joint `i` (1-based) is in the closed chain.
    pub fn role(&self, i: usize) -> Role {
        if self.actuated.contains(&i) {
            Role::Actuated
        } else if self.passive.contains(&i) {
            Role::Passive
        } else {
            Role::Coupled
        }
    }

    /// The type of tree joint `i` (1-based).
    pub fn joint_type(&self, i: usize) -> JointType {
        self.kind[i]
    }

    /// The explicit relations, flattened onto the independent joints: q_joint = offset + Σ
    /// coefficient · q_term.
    pub fn couplings(&self) -> Vec<Coupling> {
        self.coupled
            .iter()
            .map(|c| Coupling {
                joint: c.joint,
                offset: c.offset,
                terms: c
                    .coef
                    .iter()
                    .zip(&self.independent)
                    .filter(|(k, _)| **k != 0.0)
                    .map(|(k, &j)| (j, *k))
                    .collect(),
            })
            .collect()
    }

    /// Whether the tree is closed by loop joints (else every passive joint is coupled).
    pub fn has_loops(&self) -> bool {
        !self.loop_joints.is_empty()
    }

    /// Tree joint `i`'s (1-based) drive terms: viscous, Coulomb, armature, offset
    /// ([`crate::dynamics::coulomb_sign`] shapes the Coulomb term).
    pub fn drive(&self, i: usize) -> [S; 4] {
        self.drive[i]
    }

    /// Whether any joint has a nonzero drive term.
    pub fn has_drive(&self) -> bool {
        self.has_drive
    }

    /// Gravity in base coordinates (m/s²), as the tree algorithms take it.
    pub fn gravity(&self) -> &V3<S> {
        &self.gravity
    }

    /// The numbered link (0 = base) that URDF link `link` (an index into the description's
    /// links) rides on.
    pub fn body_of_link(&self, link: usize) -> usize {
        self.link_frame[link].0
    }

    /// For an inertial parameter: the body it belongs to and the (constant) derivative of that
    /// body's spatial inertia by it — `seeded(p)`'s tangent, from the one link alone.
    pub(crate) fn inertia_tangent(&self, p: ParamId) -> Option<(usize, Inertia<f64>)> {
        let ParamId::Inertial { link, .. } = p else {
            return None;
        };
        let d = &*self.description;
        let (body, chain) = &self.topology.link_body[link];
        let x = frame::<Dual>(d, chain, Some(p));
        // A link without <inertial> adds nothing, whatever its numbers.
        let tangent = link_inertia(d, link, Some(p), &x).map_or(Inertia::zero(), |own| {
            Inertia::from_params(&own.to_params().map(|v| v.eps))
        });
        Some((*body, tangent))
    }

    /// The index (into the description's joints) of tree joint `i`.
    pub(crate) fn description_joint(&self, i: usize) -> usize {
        self.topology.joint[i]
    }

    /// The index (into the description's links) of the link tree joint `i` moves.
    pub(crate) fn moving_link_index(&self, i: usize) -> usize {
        self.description.joints[self.topology.joint[i]].child
    }

    /// URDF link `link`'s own ten inertial parameters in its body's frame ([`Model::inertial_parameters`]'s
    /// order; zero without `<inertial>`).
    pub(crate) fn link_parameters(&self, link: usize) -> [f64; 10] {
        let d = &*self.description;
        let x = frame::<f64>(d, &self.topology.link_body[link].1, None);
        link_inertia(d, link, None, &x).map_or([0.0; 10], |i| i.to_params())
    }

    /// Link `i`'s ten inertial parameters (mass, first moment, rotational inertia about the
    /// link origin; [`crate::dynamics::regressor`]'s order), everything fixed to it folded in.
    pub fn inertial_parameters(&self, i: usize) -> [S; 10] {
        self.inertia[i].to_params()
    }
}
