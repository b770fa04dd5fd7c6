//! The closed chain evaluated in dual numbers: τ_c with its derivative along one direction — a
//! seeded model parameter, or seeded inputs q_a, q̇_a. Both sensitivities use it.

use crate::closed_chain::ClosedChain;
use crate::closure::{Assembly, ClosureError, Guess};
use crate::model::Model;
use crate::scalar::Dual;

pub(crate) struct DualChain {
    chain: ClosedChain<Dual>,
    /// Inputs: set them (with tangents, to differentiate by them) before [`DualChain::torques`].
    pub qa: Vec<Dual>,
    pub qda: Vec<Dual>,
    pub qdda: Vec<Dual>,
}

impl DualChain {
    pub fn new(model: Model<Dual>, assembly: Assembly) -> Self {
        let na = model.n_actuated();
        DualChain {
            chain: ClosedChain::new(model, assembly),
            qa: vec![Dual::default(); na],
            qda: vec![Dual::default(); na],
            qdda: vec![Dual::default(); na],
        }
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
        self.chain
            .inverse_dynamics((&self.qa, &self.qda, &self.qdda), guess)
    }

    /// The tree's torques at the last evaluation.
    pub fn tau_tree(&self) -> &[Dual] {
        &self.chain.tau_tree
    }

    /// τ_c at the last evaluation.
    pub fn tau_c(&self) -> &[Dual] {
        &self.chain.tau_c
    }
}
