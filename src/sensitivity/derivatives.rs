//! ∂τ_c/∂q_a and ∂τ_c/∂q̇_a of the closed chain: total derivatives through the closure (the
//! passive joints and W move with q_a).
//!
//! * An affine closure (W constant, J̇q̇ = 0) projects the tree's closed-form RNEA derivatives:
//!   ∂τ_c/∂q_a = Wᵀ (∂τ/∂q) W, ∂τ_c/∂q̇_a = Wᵀ (∂τ/∂q̇) W, one pass, which also gives the
//!   tree's D.
//! * Any other runs the closure and the RNEA in dual numbers, one seeded input at a time
//!   (2·n_a passes), exact to rounding.

use nalgebra::DMatrix;

use super::dual_chain::DualChain;
use crate::closed_chain::ClosedChain;
use crate::closure::{Assembly, ClosureError};
use crate::dynamics::{COULOMB, RneaDerivatives, VISCOUS, coulomb_sign_slope, rnea_derivatives};
use crate::model::Model;
use crate::scalar::Dual;

enum Method {
    /// The tree's derivatives, and ∂τ/∂q W (n × n_a).
    Affine(RneaDerivatives, DMatrix<f64>),
    Dual(Box<DualChain>),
}

pub(crate) struct ClosedChainDerivatives {
    method: Method,
    /// n_a × n_a; column k is ∂τ_c/∂q_a[k].
    pub dtau_dqa: DMatrix<f64>,
    pub dtau_dqda: DMatrix<f64>,
}

impl ClosedChainDerivatives {
    pub fn new(model: &Model, assembly: &Assembly) -> Self {
        let (n, na) = (model.n(), model.n_actuated());
        let method = if assembly.is_affine() {
            Method::Affine(RneaDerivatives::new(n), DMatrix::zeros(n, na))
        } else {
            Method::Dual(Box::new(DualChain::new(model.cast(), assembly.clone())))
        };
        ClosedChainDerivatives {
            method,
            dtau_dqa: DMatrix::zeros(na, na),
            dtau_dqda: DMatrix::zeros(na, na),
        }
    }

    /// At the state `(qa, qda, qdda)` that `chain` has just solved (its closure and RNEA);
    /// overwrites `chain`'s RNEA workspace.
    pub fn compute(
        &mut self,
        chain: &mut ClosedChain,
        (qa, qda, qdda): (&[f64], &[f64], &[f64]),
    ) -> Result<(), ClosureError> {
        let (model, cws) = (&chain.model, &chain.cws);
        let c = match &mut self.method {
            Method::Affine(tree, scratch) => {
                rnea_derivatives(
                    model,
                    &mut chain.ws,
                    &cws.q,
                    &cws.qd,
                    &cws.qdd,
                    &model.gravity,
                    tree,
                );
                // The drive terms depend on q̇ alone, each on its own joint's.
                if model.has_drive {
                    for i in 1..=model.n() {
                        let d = model.drive[i];
                        tree.dtau_dqd[(i - 1, i - 1)] +=
                            d[VISCOUS] + d[COULOMB] * coulomb_sign_slope(cws.qd[i - 1]);
                    }
                }
                cws.project_matrix(&tree.dtau_dq, scratch, &mut self.dtau_dqa);
                cws.project_matrix(&tree.dtau_dqd, scratch, &mut self.dtau_dqda);
                return Ok(());
            }
            Method::Dual(c) => c,
        };
        let na = qa.len();
        for k in 0..na {
            for by_velocity in [false, true] {
                for i in 0..na {
                    let seed = |on: bool| if on && i == k { 1.0 } else { 0.0 };
                    c.qa[i] = Dual::new(qa[i], seed(!by_velocity));
                    c.qda[i] = Dual::new(qda[i], seed(by_velocity));
                    c.qdda[i] = Dual::new(qdda[i], 0.0);
                }
                if by_velocity {
                    c.torques_at_positions(&cws.q)?;
                } else {
                    c.torques(&cws.q)?;
                }
                let out = if by_velocity {
                    &mut self.dtau_dqda
                } else {
                    &mut self.dtau_dqa
                };
                for i in 0..na {
                    out[(i, k)] = c.tau_c()[i].eps;
                }
            }
        }
        Ok(())
    }

    /// Whether [`ClosedChainDerivatives::compute`] takes the tree's closed-form derivatives
    /// (leaving their motion in the workspace) rather than dual passes.
    pub fn is_affine(&self) -> bool {
        matches!(self.method, Method::Affine(..))
    }

    /// The tree's D at the last state, when [`ClosedChainDerivatives::compute`] had it as a
    /// by-product (an affine closure).
    pub fn tree_mass_matrix(&self) -> Option<&DMatrix<f64>> {
        match &self.method {
            Method::Affine(tree, _) => Some(&tree.d),
            Method::Dual(_) => None,
        }
    }
}
