//! ∂τ_c/∂q_a and ∂τ_c/∂q̇_a of the closed chain: total derivatives through the closure (the
//! passive joints and W move with q_a), exact by dual numbers, one seeded input at a time.

use nalgebra::DMatrix;

use super::dual_chain::DualChain;
use crate::closure::{Assembly, ClosureError};
use crate::model::Model;
use crate::scalar::Dual;

pub(crate) struct ClosedChainDerivatives {
    chain: DualChain,
    /// n_a × n_a; column k is ∂τ_c/∂q_a[k].
    pub dtau_dqa: DMatrix<f64>,
    pub dtau_dqda: DMatrix<f64>,
}

impl ClosedChainDerivatives {
    pub fn new(model: &Model, assembly: &Assembly) -> Self {
        let na = model.n_actuated();
        ClosedChainDerivatives {
            chain: DualChain::new(model.cast(), assembly.clone()),
            dtau_dqa: DMatrix::zeros(na, na),
            dtau_dqda: DMatrix::zeros(na, na),
        }
    }

    /// At the state `(qa, qda, qdda)` whose closure `q` (every tree joint) is already solved.
    pub fn compute(
        &mut self,
        q: &[f64],
        (qa, qda, qdda): (&[f64], &[f64], &[f64]),
    ) -> Result<(), ClosureError> {
        let na = qa.len();
        for k in 0..na {
            for by_velocity in [false, true] {
                let c = &mut self.chain;
                for i in 0..na {
                    let seed = |on: bool| if on && i == k { 1.0 } else { 0.0 };
                    c.qa[i] = Dual::new(qa[i], seed(!by_velocity));
                    c.qda[i] = Dual::new(qda[i], seed(by_velocity));
                    c.qdda[i] = Dual::new(qdda[i], 0.0);
                }
                if by_velocity {
                    c.torques_at_positions(q)?;
                } else {
                    c.torques(q)?;
                }
                let out = if by_velocity {
                    &mut self.dtau_dqda
                } else {
                    &mut self.dtau_dqa
                };
                for i in 0..na {
                    out[(i, k)] = self.chain.tau_c()[i].eps;
                }
            }
        }
        Ok(())
    }
}
