//! Torque sensitivity η = ∂τ_c/∂p (eq. 14).
//!
//! * Inertial parameters: the tree's torques are linear in each link's ten inertial parameters π
//!   (τ = Y π, [`crate::dynamics::regressor`]), and π is a fixed function of the URDF numbers
//!   (mass, centre of mass, inertia about it), whose derivative is constant: ∂τ/∂p = Y ∂π/∂p,
//!   exact. That one combination of Y's columns is the torque of a single link force
//!   ([`inertia_change_torques`]), from the motion the closed chain's RNEA just computed.
//!   W does not depend on inertias, so η = Wᵀ ∂τ/∂p.
//! * Drive terms: a viscous, Coulomb or armature term adds to its own joint's torque alone
//!   (q̇_j, s(q̇_j), q̈_j), carried by W's row j; an actuator's offset adds to its τ_c one for one.
//! * Geometric parameters (joint origins) also move the loop solution and W. Those run the whole
//!   pipeline — closure, RNEA, projection — in [`Dual`] numbers seeded on the parameter: the
//!   tangent of τ_c is η, exact to rounding.

use std::fmt;

use nalgebra::DMatrix;

use super::dual_chain::DualChain;
use crate::closed_chain::ClosedChain;
use crate::closure::{Assembly, ClosureError};
use crate::dynamics::{
    COULOMB, OFFSET, VISCOUS, coulomb_sign, inertia_change_torques, inertia_change_torques_in_base,
};
use crate::linalg::zeros;
use crate::model::{Model, ParamId};
use crate::spatial::Inertia;

/// A parameter that has no torque sensitivity here, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct UnusableParameter {
    pub name: String,
    pub reason: Unusable,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Unusable {
    /// A geometric parameter that would open a loop.
    OpensLoop(ClosureError),
    /// An actuator offset of a joint no actuator drives.
    NotActuated,
}

impl fmt::Display for UnusableParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.reason {
            Unusable::OpensLoop(e) => write!(f, "parameter '{}': {e}", self.name),
            Unusable::NotActuated => write!(
                f,
                "parameter '{}': the joint is not actuated, and only an actuated joint has an offset",
                self.name
            ),
        }
    }
}

impl std::error::Error for UnusableParameter {}

enum Method {
    /// Link `body` and ∂π_body/∂p.
    Regressor {
        body: usize,
        dpi: Inertia<f64>,
    },
    Forward(Box<DualChain>),
    /// Tree joint `joint`'s viscous, Coulomb or armature term: one tree torque, q̇_j, s(q̇_j)
    /// or q̈_j.
    Drive {
        joint: usize,
        kind: usize,
    },
    /// Actuator `a`'s offset: τ_c[a] moves one for one.
    Offset(usize),
}

/// Everything needed to evaluate η for a fixed list of parameters, sized once.
pub(crate) struct TorqueSensitivity {
    pub params: Vec<ParamId>,
    methods: Vec<Method>,
    /// ∂τ_tree/∂p (n × parameters) of the last [`TorqueSensitivity::compute`].
    pub eta_tree: DMatrix<f64>,
    /// η = ∂τ_c/∂p (n_a × parameters).
    pub eta: DMatrix<f64>,
}

impl TorqueSensitivity {
    pub fn new(
        model: &Model,
        assembly: &Assembly,
        params: &[ParamId],
    ) -> Result<Self, UnusableParameter> {
        let (n, na) = (model.n(), model.n_actuated());
        let mut methods = Vec::new();
        for &p in params {
            methods.push(match p {
                ParamId::Inertial { .. } => {
                    // ∂π/∂p is constant: the tangent of the one link's inertia, once.
                    let (body, dpi) = model
                        .inertia_tangent(p)
                        .expect("an inertial parameter has one");
                    Method::Regressor { body, dpi }
                }
                ParamId::Origin { .. } => {
                    // The affine solution holds for the model as loaded; the parameter may move it.
                    let mut f = DualChain::new(model.seeded(p), assembly.without_affine());
                    let q_ref = &assembly.reference_q;
                    let qa: Vec<f64> = model.actuated.iter().map(|&j| q_ref[j - 1]).collect();
                    f.set_inputs(&qa, &vec![0.0; na], &vec![0.0; na]);
                    // A parameter that would open a loop has no torque sensitivity: say so now.
                    f.torques(q_ref).map_err(|e| UnusableParameter {
                        name: p.name(model.description()),
                        reason: Unusable::OpensLoop(e),
                    })?;
                    Method::Forward(Box::new(f))
                }
                ParamId::Drive { joint, kind } => {
                    let i = model
                        .tree_index_of_joint(joint)
                        .expect("a drive parameter's joint moves");
                    if kind == OFFSET {
                        let a = model.actuated.iter().position(|&j| j == i).ok_or_else(|| {
                            UnusableParameter {
                                name: p.name(model.description()),
                                reason: Unusable::NotActuated,
                            }
                        })?;
                        Method::Offset(a)
                    } else {
                        Method::Drive { joint: i, kind }
                    }
                }
            });
        }
        Ok(TorqueSensitivity {
            params: params.to_vec(),
            methods,
            eta_tree: zeros(n, params.len()),
            eta: zeros(na, params.len()),
        })
    }

    /// η at the closed-chain state `chain` solved last for `qa`, `qda`, `qdda`, its workspace
    /// still holding that state's RNEA ([`ClosedChain::inverse_dynamics`] leaves it so).
    pub fn compute(
        &mut self,
        chain: &mut ClosedChain,
        x: (&[f64], &[f64], &[f64]),
    ) -> Result<(), ClosureError> {
        // A link's inertia reaches the torques through its world pose.
        if self
            .methods
            .iter()
            .any(|m| matches!(m, Method::Regressor { body, .. } if *body != 0))
        {
            chain.place_every_link();
        }
        self.compute_from(chain, x, false)
    }

    /// [`TorqueSensitivity::compute`] when the workspace holds what
    /// [`crate::dynamics::rnea_derivatives`] left there at that state instead of an RNEA (no
    /// RNEA is then needed at all).
    pub fn compute_after_derivatives(
        &mut self,
        chain: &ClosedChain,
        x: (&[f64], &[f64], &[f64]),
    ) -> Result<(), ClosureError> {
        self.compute_from(chain, x, true)
    }

    fn compute_from(
        &mut self,
        chain: &ClosedChain,
        (qa, qda, qdda): (&[f64], &[f64], &[f64]),
        in_base: bool,
    ) -> Result<(), ClosureError> {
        let (model, ws, cws) = (&chain.model, &chain.ws, &chain.cws);
        let n = model.n();
        for (k, method) in self.methods.iter_mut().enumerate() {
            match method {
                Method::Regressor { body: 0, .. } => {
                    // Mass rigidly fixed to the base never moves: no torque depends on it.
                    self.eta_tree.column_mut(k).fill(0.0);
                    self.eta.column_mut(k).fill(0.0);
                }
                Method::Regressor { body, dpi } => {
                    let column = &mut self.eta_tree.as_mut_slice()[k * n..(k + 1) * n];
                    if in_base {
                        inertia_change_torques_in_base(model, ws, *body, dpi, column);
                    } else {
                        inertia_change_torques(model, ws, *body, dpi, column);
                    }
                    // Only the body's ancestors carry torque: project those rows alone.
                    let na = self.eta.nrows();
                    let eta = &mut self.eta.as_mut_slice()[k * na..(k + 1) * na];
                    eta.fill(0.0);
                    let mut j = *body;
                    while j > 0 {
                        let t = column[j - 1];
                        // W's nonzeros only (ClosureWorkspace::w_row).
                        for &(a, wja) in cws.w_row(j - 1) {
                            eta[a] += wja * t;
                        }
                        j = model.father[j];
                    }
                }
                &mut Method::Drive { joint, kind } => {
                    let (v, a) = (cws.qd[joint - 1], cws.qdd[joint - 1]);
                    let t = match kind {
                        VISCOUS => v,
                        COULOMB => coulomb_sign(v),
                        _ => a,
                    };
                    self.eta_tree.column_mut(k).fill(0.0);
                    self.eta_tree[(joint - 1, k)] = t;
                    self.eta.column_mut(k).fill(0.0);
                    for &(a, wja) in cws.w_row(joint - 1) {
                        self.eta[(a, k)] += wja * t;
                    }
                }
                &mut Method::Offset(a) => {
                    self.eta_tree.column_mut(k).fill(0.0);
                    self.eta.column_mut(k).fill(0.0);
                    self.eta[(a, k)] = 1.0;
                }
                Method::Forward(f) => {
                    f.set_inputs(qa, qda, qdda);
                    f.torques(&cws.q)?;
                    for i in 0..n {
                        self.eta_tree[(i, k)] = f.tau_tree()[i].eps;
                    }
                    for a in 0..self.eta.nrows() {
                        self.eta[(a, k)] = f.tau_c()[a].eps;
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closure::Guess;
    use crate::model::Description;
    use crate::sensitivity::derivatives::ClosedChainDerivatives;

    #[test]
    fn inertial_eta_from_the_derivatives_motion_is_the_rneas() {
        for file in ["five_link.urdf", "palletizer.urdf"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("urdf")
                .join(file);
            let d = Description::from_file(&path).unwrap();
            let params: Vec<ParamId> = ParamId::all(&d)
                .into_iter()
                .filter(|p| p.is_inertial())
                .collect();
            let mut chain = ClosedChain::check(Model::new(&d).unwrap()).unwrap();
            let (model, assembly) = (chain.model.clone(), chain.assembly.clone());
            let mut eta = TorqueSensitivity::new(&model, &assembly, &params).unwrap();
            let mut derivatives = ClosedChainDerivatives::new(&model, &assembly);
            assert!(derivatives.is_affine(), "{file}");
            let na = model.n_actuated();
            let qa: Vec<f64> = (0..na).map(|j| 0.3 + 0.1 * j as f64).collect();
            let qda: Vec<f64> = (0..na).map(|j| 0.5 - 0.3 * j as f64).collect();
            let qdda: Vec<f64> = (0..na).map(|j| -1.0 + 0.7 * j as f64).collect();
            let x = (&qa[..], &qda[..], &qdda[..]);
            chain.inverse_dynamics(x, Guess::Stream).unwrap();
            eta.compute(&mut chain, x).unwrap();
            let by_rnea = eta.eta.clone();
            derivatives.compute(&mut chain, x).unwrap();
            eta.compute_after_derivatives(&chain, x).unwrap();
            let scale = by_rnea.amax();
            assert!(
                (&eta.eta - &by_rnea).amax() <= 1e-13 * scale,
                "{file}: {} vs {by_rnea}",
                eta.eta
            );
        }
    }
}
