//! ∂τ/∂q and ∂τ/∂q̇ of the tree (RNEA derivatives), exact, by forward-mode dual numbers: one
//! RNEA per seeded joint coordinate.

use nalgebra::DMatrix;

use super::{Workspace, rnea};
use crate::model::Model;
use crate::scalar::{Dual, Scalar};

/// Scratch for [`rnea_derivatives`].
pub struct DerivativeWorkspace {
    ws: Workspace<Dual>,
    q: Vec<Dual>,
    qd: Vec<Dual>,
    qdd: Vec<Dual>,
    tau: Vec<Dual>,
}

impl DerivativeWorkspace {
    pub fn new(model: &Model<Dual>) -> Self {
        let n = model.n();
        DerivativeWorkspace {
            ws: Workspace::new(model),
            q: vec![Dual::default(); n],
            qd: vec![Dual::default(); n],
            qdd: vec![Dual::default(); n],
            tau: vec![Dual::default(); n],
        }
    }
}

/// Fills `dq` and `dqd` (n × n: column j is the derivative by q_j, resp. q̇_j).
pub fn rnea_derivatives(
    model: &Model<Dual>,
    dws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    dq: &mut DMatrix<f64>,
    dqd: &mut DMatrix<f64>,
) {
    let n = model.n();
    for j in 0..n {
        for (out, seed_vec) in [(&mut *dq, 0), (&mut *dqd, 1)] {
            for i in 0..n {
                dws.q[i] = Dual::new(q[i], if seed_vec == 0 && i == j { 1.0 } else { 0.0 });
                dws.qd[i] = Dual::new(qd[i], if seed_vec == 1 && i == j { 1.0 } else { 0.0 });
                dws.qdd[i] = Dual::from_f64(qdd[i]);
            }
            rnea(
                model,
                &mut dws.ws,
                &dws.q,
                &dws.qd,
                &dws.qdd,
                &model.gravity,
                &mut dws.tau,
            );
            for i in 0..n {
                out[(i, j)] = dws.tau[i].eps;
            }
        }
    }
}
