//! One sample through the whole library: closure → tree RNEA → τ_c = Wᵀτ → η. The CLI, the node
//! and the bag tool all call [`Pipeline::step`], so they compute the same numbers.

use crate::closure::{ClosureError, ClosureWorkspace, Guess, closed_chain_torques};
use crate::dynamics::{ForwardError, ForwardWorkspace, Workspace, closed_mass_matrix};
use crate::linalg::cholesky_solve_in_place;
use crate::model::{Description, JointType, Model, ModelError, ParamId};
use crate::sensitivity::TorqueSensitivity;

pub struct Pipeline {
    pub description: Description,
    pub model: Model,
    pub ws: Workspace,
    pub cws: ClosureWorkspace,
    /// The virtual open tree's torques (every tree joint, tree order).
    pub tau_tree: Vec<f64>,
    /// τ_c of the actuated joints (URDF order).
    pub tau_c: Vec<f64>,
    pub sensitivity: TorqueSensitivity,
}

impl Pipeline {
    pub fn new(
        description: Description,
        gravity: [f64; 3],
        params: &[ParamId],
    ) -> Result<Pipeline, ModelError> {
        let model = Model::with_gravity(&description, gravity)?;
        let sensitivity = TorqueSensitivity::new(&description, &model, params)?;
        Ok(Pipeline {
            ws: Workspace::new(&model),
            cws: ClosureWorkspace::new(&model),
            tau_tree: vec![0.0; model.n()],
            tau_c: vec![0.0; model.closure.n_actuated()],
            sensitivity,
            model,
            description,
        })
    }

    /// Solves one sample of a stream (warm-started from the previous one).
    pub fn step(&mut self, qa: &[f64], qda: &[f64], qdda: &[f64]) -> Result<(), ClosureError> {
        closed_chain_torques(
            &self.model,
            &mut self.cws,
            &mut self.ws,
            (qa, qda, qdda),
            Guess::Stream,
            &mut self.tau_tree,
            &mut self.tau_c,
        )?;
        self.sensitivity
            .compute(&self.model, &self.ws, &self.cws, qa, qda, qdda)
    }

    /// Closed-chain forward dynamics: q̈_a from q_a, q̇_a and the actuated torques τ_c, by
    /// D_c q̈_a = τ_c − h_c (D_c = WᵀDW; h_c = τ_c at q̈_a = 0, whose closure supplies Ẇq̇_a).
    pub fn forward_dynamics(
        &mut self,
        fws: &mut ForwardWorkspace,
        qa: &[f64],
        qda: &[f64],
        tau_c: &[f64],
        qdda: &mut [f64],
    ) -> Result<(), ForwardError> {
        closed_chain_torques(
            &self.model,
            &mut self.cws,
            &mut self.ws,
            (qa, qda, &fws.zeros),
            Guess::Stream,
            &mut fws.tau_tree,
            &mut fws.h_c,
        )
        .map_err(ForwardError::Closure)?;
        closed_mass_matrix(&self.model, &mut self.ws, &self.cws, fws)?;
        for ((x, t), h) in qdda.iter_mut().zip(tau_c).zip(&fws.h_c) {
            *x = t - h;
        }
        cholesky_solve_in_place(&fws.chol, qdda);
        Ok(())
    }

    /// How far a given position of tree joint `i` is from the solved one (angles modulo 2π).
    pub fn deviation(&self, i: usize, value: f64) -> f64 {
        let d = value - self.cws.q[i - 1];
        match self.model.kind[i] {
            JointType::Revolute => {
                let tau = std::f64::consts::TAU;
                (d - tau * (d / tau).round()).abs()
            }
            _ => d.abs(),
        }
    }
}
