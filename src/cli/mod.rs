//! `loopdyn`: inspect a robot, solve closed-chain inverse dynamics and sensitivities from CSV,
//! simulate it, plot results, run the node's computation over a bag, and print the tree's
//! dynamic terms. One subcommand a file.

mod bag;
mod convert;
mod error;
mod excite;
mod identify;
mod inspect;
mod plot;
mod progress;
mod simulate;
mod solve;
mod terms;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::model::{
    DEFAULT_GRAVITY, Description, MAX_GRAVITY, Model, ReadOptions, gravity_is_plausible,
};
use crate::pipeline::Pipeline;
pub(crate) use error::{Error, Result};

#[derive(Parser)]
#[command(
    name = "loopdyn",
    version,
    about = "Inverse dynamics and sensitivities of robots with closed kinematic chains"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    read: ReadArgs,
}

/// How an SDF model is read (its joints form a graph; see docs/loop-annotation.md "SDF").
#[derive(clap::Args)]
struct ReadArgs {
    /// SDF: fix a floating model at its canonical link.
    #[arg(long, global = true)]
    fixed_base: bool,
    /// SDF: cut this joint (a loop joint) instead of the one the rule picks; repeatable.
    #[arg(long = "cut", global = true, value_name = "JOINT")]
    cut: Vec<String>,
    /// SDF: hold this joint fixed at 0 (a spring, say); repeatable.
    #[arg(long = "lock", global = true, value_name = "JOINT")]
    lock: Vec<String>,
    /// SDF: the actuated joints, comma-separated.
    #[arg(long, global = true, value_delimiter = ',', value_name = "JOINTS")]
    actuated: Option<Vec<String>>,
}

/// The command line's reading choices, set once in [`main`] for every command's robot.
static READ: std::sync::OnceLock<ReadOptions> = std::sync::OnceLock::new();

fn read_options() -> ReadOptions {
    READ.get().cloned().unwrap_or_default()
}

#[derive(Subcommand)]
enum Command {
    /// The robot written in another format: the loop-annotated URDF, URDF+ or MJCF (between the
    /// URDF formats the rest of the file is kept as it is).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// loop-urdf, urdf+ or mjcf (default: mjcf for an .xml output; else URDF+ for a
        /// loop-annotated URDF input, the loop-annotated URDF for any other).
        #[arg(long)]
        to: Option<String>,
    },
    /// Links, joints (actuated / passive / coupled / fixed), the FATHER array, loops and parameter names.
    Inspect {
        urdf: PathBuf,
        #[arg(long)]
        json: bool,
        /// Also the base parameters: the combinations of the standard parameters (each body's
        /// ten inertial parameters, each joint's drive terms) that τ_c determines.
        #[arg(long)]
        base_parameters: bool,
        /// The gravity the base parameters are found under (X,Y,Z in m/s², default 0,0,-9.81).
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            requires = "base_parameters"
        )]
        gravity: Option<Vec<f64>>,
    },
    /// The robot's inertial parameters and drive terms from measured torques: a description
    /// with the identified values, a report, the torques before and after
    /// (docs/identification.md).
    Identify {
        urdf: PathBuf,
        #[command(flatten)]
        options: identify::Options,
    },
    /// An excitation trajectory for `identify`: per actuated joint a Fourier series that starts
    /// and ends at rest at the reference configuration, chosen to minimize the base regressor's
    /// condition number within the joints' limits (docs/identification.md).
    Excite {
        urdf: PathBuf,
        /// Seconds: a whole number of periods of the base frequency.
        #[arg(long)]
        duration: f64,
        /// Harmonics per joint (at least 2).
        #[arg(long, default_value_t = 5)]
        harmonics: usize,
        /// Hz (default: one period in --duration).
        #[arg(long)]
        base_frequency: Option<f64>,
        /// The trajectory: t, q:, dq:, ddq: of the actuated joints (what `solve` reads).
        #[arg(short, long)]
        output: PathBuf,
        /// Also a rosbag2 bag (MCAP) of JointState messages (positions, velocities) on --topic.
        #[arg(long)]
        bag: Option<PathBuf>,
        #[arg(long, default_value = "/joint_states")]
        topic: String,
        /// Samples per second written.
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// rad/s (m/s), besides the URDF's <limit velocity>.
        #[arg(long)]
        max_velocity: Option<f64>,
        /// rad/s² (m/s²).
        #[arg(long)]
        max_acceleration: Option<f64>,
        /// How far from the reference a joint without a position <limit> goes (default 1 rad, 0.1 m).
        #[arg(long)]
        range: Option<f64>,
        /// The smallest singular value of the loops' passive Jacobian J_p kept (default: a
        /// quarter of its value at the reference configuration).
        #[arg(long)]
        loop_margin: Option<f64>,
        /// Nelder–Mead iterations.
        #[arg(long, default_value_t = 2000)]
        iterations: u64,
        /// The search's starting coefficients.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
    },
    /// Closed-chain torques τ_c = Wᵀτ and torque sensitivities for every row of a CSV of states,
    /// or the efforts of planned trajectories (`--trajectory`).
    Solve {
        urdf: PathBuf,
        /// CSV with columns t, q:<joint>, dq:<joint>, ddq:<joint> for the actuated joints.
        #[arg(
            long,
            required_unless_present = "trajectory",
            conflicts_with = "trajectory"
        )]
        states: Option<PathBuf>,
        /// trajectory_msgs/JointTrajectory messages, as YAML (`ros2 topic echo`'s format, one
        /// document per message) or a rosbag2 bag (`--topic`): printed back as YAML with every
        /// point's velocities, accelerations and effort (what the node's ~/trajectory_with_effort
        /// publishes).
        #[arg(long)]
        trajectory: Option<PathBuf>,
        /// The bag topic of the trajectories.
        #[arg(long, default_value = "/loopdyn/trajectory", requires = "trajectory")]
        topic: String,
        /// What a trajectory's efforts are: inverse_dynamics, or gravity (q̇ = q̈ = 0).
        #[arg(long, default_value = "inverse_dynamics", requires = "trajectory")]
        feedforward_mode: String,
        /// Parameters for eta columns, comma-separated (e.g. link2/mass,joint3/origin_x).
        #[arg(long, value_delimiter = ',', conflicts_with = "trajectory")]
        params: Vec<String>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
        /// Also integrate the trajectory sensitivity σ = ∂q_a/∂p (eq. 13) along the rows.
        #[arg(long, conflicts_with = "trajectory")]
        trajectory_sensitivity: bool,
    },
    /// Integrate the closed chain's forward dynamics under the torques of a CSV (t, tau:<joint>).
    Simulate {
        urdf: PathBuf,
        #[arg(long)]
        torques: PathBuf,
        /// Initial state, e.g. q:joint1=0.1,dq:joint1=0 (unlisted: 0).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        initial: Vec<String>,
        /// Parameter values to use instead of the URDF's, e.g. link2/mass=1.2.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        params_override: Vec<String>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
        #[arg(long, default_value_t = 1e-9)]
        rtol: f64,
        #[arg(long, default_value_t = 1e-12)]
        atol: f64,
    },
    /// Run what the node runs on every /joint_states of a rosbag2 (MCAP) bag; write its topics to a new bag.
    Bag {
        input: PathBuf,
        output: PathBuf,
        /// Node parameters, in the ROS 2 parameter-file format (as for the node).
        #[arg(long)]
        params_file: Option<PathBuf>,
        /// Node name and namespace, for the output topic names.
        #[arg(long, default_value = "loopdyn")]
        node: String,
        #[arg(long, default_value = "/")]
        namespace: String,
    },
    /// Plot CSV columns against one another, to PNG or SVG.
    ///
    /// The y axis is labelled from `solve`'s column names: the quantity and its unit when every
    /// column shares them (τ in N·m, q in rad, ∂τ/∂p in N·m per the parameter's unit, ...).
    /// Revolute joints are assumed: a prismatic joint's torque is a force in N and its position
    /// in m.
    Plot {
        csv: PathBuf,
        #[arg(long, default_value = "t")]
        x: String,
        /// Columns to plot, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        y: Vec<String>,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value_t = 1024)]
        width: u32,
        #[arg(long, default_value_t = 640)]
        height: u32,
        #[arg(long)]
        title: Option<String>,
    },
    /// The open tree's terms at one state, as JSON: τ (RNEA), D (CRBA), C, G and the regressor.
    Terms {
        urdf: PathBuf,
        /// Every tree joint's position, in `inspect`'s tree order, comma-separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        dq: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        ddq: Vec<f64>,
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
    },
}

/// Runs the command line of this process.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let _ = READ.set(ReadOptions {
        fixed_base: cli.read.fixed_base,
        cut: cli.read.cut,
        lock: cli.read.lock,
        actuated: cli.read.actuated,
    });
    let result = match cli.command {
        Command::Inspect {
            urdf,
            json,
            base_parameters,
            gravity,
        } => inspect::inspect(&urdf, json, base_parameters, gravity),
        Command::Convert { input, output, to } => convert::run(&input, &output, to.as_deref()),
        Command::Identify { urdf, options } => identify::identify(&urdf, &options),
        Command::Excite {
            urdf,
            duration,
            harmonics,
            base_frequency,
            output,
            bag,
            topic,
            rate,
            max_velocity,
            max_acceleration,
            range,
            loop_margin,
            iterations,
            seed,
            gravity,
        } => excite::excite(
            &urdf,
            &crate::identification::excitation::Options {
                duration,
                harmonics,
                base_frequency,
                max_velocity,
                max_acceleration,
                range,
                loop_margin,
                iterations,
                seed,
                rate,
            },
            &excite::Output {
                csv: output,
                bag,
                topic,
                gravity,
            },
        ),
        Command::Solve {
            urdf,
            states: Some(states),
            params,
            gravity,
            trajectory_sensitivity,
            ..
        } => solve::solve(&urdf, &states, &params, gravity, trajectory_sensitivity),
        Command::Solve {
            urdf,
            trajectory: Some(trajectory),
            topic,
            feedforward_mode,
            gravity,
            ..
        } => solve::solve_trajectory(&urdf, &trajectory, &topic, &feedforward_mode, gravity),
        Command::Solve { .. } => Err(Error::Argument(
            "solve needs --states or --trajectory".into(),
        )),
        Command::Simulate {
            urdf,
            torques,
            initial,
            params_override,
            gravity,
            rtol,
            atol,
        } => simulate::simulate(
            &urdf,
            &torques,
            &initial,
            &params_override,
            gravity,
            rtol,
            atol,
        ),
        Command::Plot {
            csv,
            x,
            y,
            output,
            width,
            height,
            title,
        } => plot::plot(&csv, &x, &y, &output, width, height, title.as_deref()),
        Command::Bag {
            input,
            output,
            params_file,
            node,
            namespace,
        } => bag::bag(&input, &output, params_file.as_deref(), &node, &namespace),
        Command::Terms {
            urdf,
            q,
            dq,
            ddq,
            gravity,
        } => terms::terms(&urdf, &q, &dq, &ddq, gravity),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Writes to stdout; a closed pipe (`loopdyn inspect | head`) is not an error.
fn emit(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

/// A URDF file with its loop annotation; what loads but is physically suspect is said on stderr.
fn read_robot(path: &Path) -> Result<Description> {
    let d = Description::from_file_with(path, &read_options())?;
    for w in d.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(d)
}

/// The robot of a URDF file under `--gravity`, its loops checked, no sensitivity parameter.
fn load(path: &Path, gravity: Option<Vec<f64>>) -> Result<Pipeline> {
    let d = read_robot(path)?;
    let m = Model::with_gravity(&d, gravity_arg(gravity)?)?;
    checked(Pipeline::new(m, &[])?)
}

/// `p`, having said on stderr how its reference configuration was found when not as the file
/// gives it (the assembly branch every result is on).
fn checked(p: Pipeline) -> Result<Pipeline> {
    if let Some(note) = p.reference_note() {
        eprintln!("warning: {}: {note}", p.description().source());
    }
    Ok(p)
}

fn gravity_arg(gravity: Option<Vec<f64>>) -> Result<[f64; 3]> {
    match gravity {
        None => Ok(DEFAULT_GRAVITY),
        Some(g) if g.len() == 3 && gravity_is_plausible([g[0], g[1], g[2]]) => {
            Ok([g[0], g[1], g[2]])
        }
        Some(g) => Err(Error::Argument(format!(
            "--gravity takes three finite numbers X,Y,Z (m/s²) of norm at most {MAX_GRAVITY} (got {g:?})"
        ))),
    }
}
