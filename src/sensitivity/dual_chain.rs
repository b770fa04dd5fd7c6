//! The closed chain evaluated in dual numbers: τ_c with the derivative along one direction —
//! a seeded model parameter, or seeded inputs q_a, q̇_a. Both sensitivities use it.

use crate::closure::{ClosureError, ClosureWorkspace, Guess, closed_chain_torques};
use crate::dynamics::Workspace;
use crate::model::{Description, Model, ModelError, ParamId};
use crate::scalar::Dual;

pub struct DualChain {
    pub model: Model<Dual>,
    ws: Workspace<Dual>,
    cws: ClosureWorkspace<Dual>,
    /// Inputs: set them (with tangents, to differentiate by them) before [`DualChain::torques`].
    pub qa: Vec<Dual>,
    pub qda: Vec<Dual>,
    pub qdda: Vec<Dual>,
    /// Outputs: the tree's torques and τ_c.
    pub tau: Vec<Dual>,
    pub tau_c: Vec<Dual>,
}

impl DualChain {
    /// `model`'s description in dual numbers, seeded on `seed` if any.
    pub fn new(d: &Description, model: &Model, seed: Option<ParamId>) -> Result<Self, ModelError> {
        let g = [model.gravity.x, model.gravity.y, model.gravity.z];
        let mut dual: Model<Dual> = Model::build(d, g, seed)?;
        dual.closure.reference_q = model.closure.reference_q.clone();
        // The affine solution holds for the model as loaded; a seeded parameter may move it.
        if seed.is_none() {
            dual.closure.affine = model.closure.affine.clone();
        }
        let (n, na) = (model.n(), model.closure.n_actuated());
        Ok(DualChain {
            ws: Workspace::new(&dual),
            cws: ClosureWorkspace::new(&dual),
            model: dual,
            qa: vec![Dual::default(); na],
            qda: vec![Dual::default(); na],
            qdda: vec![Dual::default(); na],
            tau: vec![Dual::default(); n],
            tau_c: vec![Dual::default(); na],
        })
    }

    /// Sets the inputs to plain values (no tangent).
    pub fn set_inputs(&mut self, qa: &[f64], qda: &[f64], qdda: &[f64]) {
        for (dst, src) in [
            (&mut self.qa, qa),
            (&mut self.qda, qda),
            (&mut self.qdda, qdda),
        ] {
            for (x, v) in dst.iter_mut().zip(src) {
                *x = Dual::new(*v, 0.0);
            }
        }
    }

    /// τ and τ_c at the inputs, the closure polished from `q`, the f64 solution there (Newton's
    /// steps then carry the tangents of the passive joints).
    pub fn torques(&mut self, q: &[f64]) -> Result<(), ClosureError> {
        self.torques_from(Guess::Exact(q))
    }

    /// [`DualChain::torques`] when only velocities or accelerations carry tangents: the
    /// positions are `q` exactly, no Newton step is needed.
    pub fn torques_at_positions(&mut self, q: &[f64]) -> Result<(), ClosureError> {
        self.torques_from(Guess::Solved(q))
    }

    fn torques_from(&mut self, guess: Guess) -> Result<(), ClosureError> {
        closed_chain_torques(
            &self.model,
            &mut self.cws,
            &mut self.ws,
            (&self.qa, &self.qda, &self.qdda),
            guess,
            &mut self.tau,
            &mut self.tau_c,
        )
    }
}
