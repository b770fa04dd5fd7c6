//! One sample through the whole library: closure → tree RNEA → τ_c = Wᵀτ → η. The CLI, the node
//! and the bag tool all call [`Pipeline::step`], so they compute the same numbers.

use std::fmt;

use nalgebra::DMatrix;

use crate::closed_chain::ClosedChain;
use crate::closure::{AssemblyError, ClosureError, Guess};
use crate::model::{Description, JointType, Model, ModelError, ParamId, ParameterError};
use crate::sensitivity::{
    Integration, StreamingTrajectory, TorqueSensitivity, TrajectorySensitivity, UnusableParameter,
};

/// Why a pipeline could not be set up.
#[derive(Clone, Debug, PartialEq)]
pub enum SetupError {
    Model(ModelError),
    /// A parameter name that names nothing.
    Parameter(ParameterError),
    /// The loops cannot be assembled as described.
    Assembly(AssemblyError),
    /// A parameter without a torque sensitivity (one that opens a loop, an offset of a joint
    /// no actuator drives).
    Unusable(UnusableParameter),
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetupError::Model(e) => write!(f, "{e}"),
            SetupError::Parameter(e) => write!(f, "{e}"),
            SetupError::Assembly(e) => write!(f, "{e}"),
            SetupError::Unusable(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SetupError {}

impl From<ModelError> for SetupError {
    fn from(e: ModelError) -> Self {
        SetupError::Model(e)
    }
}
impl From<ParameterError> for SetupError {
    fn from(e: ParameterError) -> Self {
        SetupError::Parameter(e)
    }
}
impl From<AssemblyError> for SetupError {
    fn from(e: AssemblyError) -> Self {
        SetupError::Assembly(e)
    }
}
impl From<UnusableParameter> for SetupError {
    fn from(e: UnusableParameter) -> Self {
        SetupError::Unusable(e)
    }
}

/// A closed-chain robot ready for a stream of samples: its loops checked once, its torque
/// sensitivities set up for a list of parameters, every buffer sized.
pub struct Pipeline {
    pub(crate) chain: ClosedChain,
    sensitivity: TorqueSensitivity,
}

impl Pipeline {
    /// Checks `model`'s loops and sets up η for `params` (named in `model`'s description).
    pub fn new(model: Model, params: &[ParamId]) -> Result<Pipeline, SetupError> {
        let chain = ClosedChain::check(model)?;
        let sensitivity = TorqueSensitivity::new(&chain.model, &chain.assembly, params)?;
        Ok(Pipeline { chain, sensitivity })
    }

    /// Reads a URDF file (with its loop annotation), default gravity, and sets up η for the
    /// parameters named (e.g. `link2/mass`, `joint3/origin_x`).
    pub fn from_urdf_file(
        path: impl AsRef<std::path::Path>,
        params: &[&str],
    ) -> Result<Pipeline, SetupError> {
        let model = Model::from_urdf_file(path)?;
        let ids = ParamId::parse_list(model.description(), params)?;
        Pipeline::new(model, &ids)
    }

    /// Solves one sample of a stream (warm-started from the previous one): q_a, q̇_a, q̈_a of the
    /// actuated joints, in [`Model::actuated`] order.
    pub fn step(&mut self, qa: &[f64], qda: &[f64], qdda: &[f64]) -> Result<(), ClosureError> {
        self.chain
            .inverse_dynamics((qa, qda, qdda), Guess::Stream)?;
        self.sensitivity.compute(&mut self.chain, (qa, qda, qdda))
    }

    /// The same robot without torque sensitivities, its stream state included: for a second
    /// stream of the robot (a planned trajectory, a gravity-compensation state).
    #[cfg(any(feature = "cli", feature = "ros"))]
    pub(crate) fn without_sensitivity(&self) -> Pipeline {
        let sensitivity = TorqueSensitivity::new(&self.chain.model, &self.chain.assembly, &[])
            .expect("no parameter is always usable");
        Pipeline {
            chain: self.chain.clone(),
            sensitivity,
        }
    }

    /// One sample at a configuration another pipeline of the same robot has just closed (`q`,
    /// its tree positions, at these `qa`): no Newton step, the stream state is kept.
    #[cfg(any(feature = "cli", feature = "ros"))]
    pub(crate) fn step_at(
        &mut self,
        q: &[f64],
        qa: &[f64],
        qda: &[f64],
        qdda: &[f64],
    ) -> Result<(), ClosureError> {
        self.chain
            .inverse_dynamics((qa, qda, qdda), Guess::Solved(q))?;
        self.sensitivity.compute(&mut self.chain, (qa, qda, qdda))
    }

    /// Forgets the stream: the next sample is reached from the reference configuration.
    pub fn restart(&mut self) {
        self.chain.cws.reset();
    }

    /// Sets up η for another list of parameters.
    pub fn set_parameters(&mut self, params: &[ParamId]) -> Result<(), UnusableParameter> {
        self.sensitivity = TorqueSensitivity::new(&self.chain.model, &self.chain.assembly, params)?;
        Ok(())
    }

    pub fn model(&self) -> &Model {
        &self.chain.model
    }

    pub fn description(&self) -> &Description {
        self.chain.model.description()
    }

    /// The parameters of η's columns.
    pub fn parameters(&self) -> &[ParamId] {
        &self.sensitivity.params
    }

    /// τ_c of the actuated joints at the last sample (N·m or N).
    pub fn tau_c(&self) -> &[f64] {
        &self.chain.tau_c
    }

    /// The virtual open tree's torques at the last sample (every tree joint, tree order).
    pub fn tau_tree(&self) -> &[f64] {
        &self.chain.tau_tree
    }

    /// The assembled reference configuration (every tree joint, [`Model::joint_names`] order):
    /// the loops closed from the URDF's `<loop:reference>`, where a stream's first sample starts.
    pub fn reference_q(&self) -> &[f64] {
        &self.chain.assembly.reference_q
    }

    /// How [`Pipeline::reference_q`] was found when not as the file gives it (a mechanism drawn
    /// at a singular configuration, see docs/loop-annotation.md).
    pub fn reference_note(&self) -> Option<&str> {
        self.chain.assembly.note.as_deref()
    }

    /// Every tree joint's position at the last sample (the solved passive ones included).
    pub fn q(&self) -> &[f64] {
        &self.chain.cws.q
    }

    pub fn qd(&self) -> &[f64] {
        &self.chain.cws.qd
    }

    pub fn qdd(&self) -> &[f64] {
        &self.chain.cws.qdd
    }

    /// W = ∂q/∂q_a (n × n_a) at the last sample.
    pub fn w(&self) -> &DMatrix<f64> {
        &self.chain.cws.w
    }

    /// η = ∂τ_c/∂p at the last sample (n_a × parameters).
    pub fn eta(&self) -> &DMatrix<f64> {
        &self.sensitivity.eta
    }

    /// ∂τ_tree/∂p (n × parameters).
    pub fn eta_tree(&self) -> &DMatrix<f64> {
        &self.sensitivity.eta_tree
    }

    /// ‖loop-closure residual‖∞ at the last sample (m or rad).
    pub fn residual(&self) -> f64 {
        self.chain.cws.residual
    }

    /// Estimated condition number of the passive joints' constraint Jacobian at the last
    /// sample (1 without loops): near a singular configuration τ_c carries a relative error of
    /// about its square × 1e-16 (docs/cli.md, `loop_condition`).
    pub fn loop_condition(&self) -> f64 {
        self.chain.cws.condition
    }

    /// Newton iterations the last sample took (0 on the affine shortcut).
    pub fn iterations(&self) -> usize {
        self.chain.cws.iterations
    }

    /// Whether the loops' solution is affine in the actuated joints (samples skip Newton).
    pub fn is_affine(&self) -> bool {
        self.chain.assembly.is_affine()
    }

    /// Solves every sample by Newton's method even where the closure is affine (the shortcut
    /// gives the same numbers; this is for comparing them).
    pub fn disable_affine_closure(&mut self) {
        self.chain.assembly = self.chain.assembly.without_affine();
    }

    /// How far a given position of tree joint `i` (1-based) is from the solved one (angles
    /// modulo 2π).
    pub fn deviation(&self, i: usize, value: f64) -> f64 {
        let d = value - self.chain.cws.q[i - 1];
        match self.chain.model.kind[i] {
            JointType::Revolute => {
                let tau = std::f64::consts::TAU;
                (d - tau * (d / tau).round()).abs()
            }
            _ => d.abs(),
        }
    }

    /// The trajectory sensitivity σ of this pipeline's parameters, along a nominal function of
    /// time, integrated adaptively ([`Integration::OFFLINE`]).
    pub fn trajectory_sensitivity(&self) -> Result<TrajectorySensitivity, UnusableParameter> {
        TrajectorySensitivity::new(
            &self.chain.model,
            &self.chain.assembly,
            self.parameters(),
            Integration::OFFLINE,
        )
    }

    /// The trajectory sensitivity σ of this pipeline's parameters along a stream of samples,
    /// integrated by `integration` ([`Integration::OFFLINE`] for `solve`,
    /// [`Integration::LIVE`] for the node).
    pub fn streaming_trajectory(
        &self,
        integration: Integration,
    ) -> Result<StreamingTrajectory, UnusableParameter> {
        StreamingTrajectory::new(
            &self.chain.model,
            &self.chain.assembly,
            self.parameters(),
            integration,
        )
    }
}
