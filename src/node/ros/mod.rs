//! The ROS 2 node over ros2-client: [`main`] sets it up, then hands every event — a joint
//! state, a robot description, an accepted parameter, the diagnostics timer, a signal — to one
//! handler of `node::Node`. The only files of loopdyn that speak DDS.

mod lifecycle;
mod liveness;
mod load;
mod log;
mod node;
mod outputs;
mod parameters;
mod qos;

use std::fmt;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{FutureExt, StreamExt, future};
use ros2_client::{Context, NodeName, NodeOptions};

use self::lifecycle::Lifecycle;
use self::log::Logger;
use self::node::Node;
use self::outputs::{command_topic_name, publisher};
use self::parameters::{Accepted, Shared, accept, to_ros, validate};
pub use self::qos::{context_from_env, qos};
use crate::model::ParamId;
use crate::node::args::{DiscoveryRange, LogLevel, RosArgs, RosEnv};
use crate::node::lifecycle::Primary;
use crate::node::messages::DiagnosticArray;
use crate::node::names::Names;
use crate::node::robot::RobotError;
use crate::node::settings::{ParameterValue, Settings, read_params_file};
use crate::node::stats::Stats;

/// Why the node could not start.
#[derive(Debug)]
enum StartError {
    /// The command line, the environment, a parameter file or value.
    Arguments(String),
    /// The robot the parameters name.
    Robot(RobotError),
    /// DDS: the participant, the node or one of its endpoints.
    Dds(String),
}

impl fmt::Display for StartError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StartError::Arguments(e) | StartError::Dds(e) => write!(f, "{e}"),
            StartError::Robot(e) => write!(f, "{e}"),
        }
    }
}

/// `f`, or a future that never completes.
fn maybe<F: std::future::Future>(f: Option<F>) -> future::Either<F, future::Pending<F::Output>> {
    match f {
        Some(f) => future::Either::Left(f),
        None => future::Either::Right(future::pending()),
    }
}

/// Runs the node with the command line `argv` (`argv[0]` is the program), until SIGINT or
/// SIGTERM.
pub fn main(argv: Vec<String>) -> ExitCode {
    match run(argv) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[FATAL] [loopdyn]: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(argv: Vec<String>) -> Result<(), StartError> {
    use StartError::{Arguments, Dds, Robot};
    let args = RosArgs::parse(argv.get(1..).unwrap_or(&[])).map_err(Arguments)?;
    let env = RosEnv::from_vars(|k| std::env::var(k).ok()).map_err(Arguments)?;
    let names = Names::new(
        args.node_name.as_deref().unwrap_or("loopdyn"),
        args.namespace.as_deref().unwrap_or("/"),
        args.remaps.clone(),
    )
    .map_err(Arguments)?;
    let mut log = Logger::new(
        args.log_level.unwrap_or(LogLevel::Info),
        args.stdout,
        &names.node,
    );

    // Parameters: defaults, then parameter files, then -p (rcl's precedence).
    let mut settings = Settings::default();
    let mut overrides = Vec::new();
    for f in &args.params_files {
        overrides.extend(read_params_file(f, &names.fully_qualified()).map_err(Arguments)?);
    }
    overrides.extend(args.params.iter().cloned());
    let mut use_sim_time = false;
    for (name, v) in &overrides {
        settings.apply(name, v).map_err(Arguments)?;
        if name == "use_sim_time" {
            use_sim_time = matches!(v, ParameterValue::Boolean(true));
        }
    }
    if !settings.effort_command_topic.is_empty() {
        command_topic_name(&names, &settings.effort_command_topic).map_err(Arguments)?;
    }
    // A managed node loads its robot when it is configured; any other, now: a robot that
    // does not load ends it.
    let robot = if settings.lifecycle {
        None
    } else {
        load::within(load::Source::Settings, settings.clone(), load::LOAD_LIMIT).map_err(Robot)?
    };
    let d = robot.as_ref().map(|p| p.pipeline.description().clone());
    let default_params: Vec<String> = d
        .as_ref()
        .map(|d| ParamId::masses(d).iter().map(|p| p.name(d)).collect())
        .unwrap_or_default();

    if !env.static_peers.is_empty() {
        let msg = format!(
            "ROS_STATIC_PEERS={} is set, but RustDDS cannot add static peers: ignored",
            env.static_peers.join(";")
        );
        log.log(None, LogLevel::Warn, &msg);
    }
    if env.range == DiscoveryRange::Off {
        log.log(
            None,
            LogLevel::Warn,
            "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot turn discovery off; discovering on loopback only",
        );
    }
    let context = Context::from_domain_participant(qos::participant(&env).map_err(Dds)?)
        .map_err(|e| Dds(format!("{e:?}")))?;

    let shared = Arc::new(Mutex::new(Shared {
        started: false,
        settings: settings.clone(),
        description: d.clone(),
        checked: Vec::new(),
        names: names.clone(),
    }));
    let (param_tx, param_rx) = smol::channel::unbounded::<Accepted>();
    let mut options = NodeOptions::new().enable_rosout(args.rosout);
    for (n, v) in settings.declared(&default_params) {
        options = options.declare_parameter(n, to_ros(v));
    }
    let (shared_v, shared_a) = (Arc::clone(&shared), Arc::clone(&shared));
    options = options
        .parameter_validator(Box::new(move |name, value| {
            validate(&shared_v, name, value)
        }))
        .parameter_set_action(Box::new(move |name, value| {
            accept(&shared_a, &param_tx, name, value)
        }));
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| Arguments(format!("node name: {e:?}")))?;
    let mut ros = context
        .new_node(node_name, options)
        .map_err(|e| Dds(format!("cannot create the node: {e:?}")))?;
    if use_sim_time {
        ros.set_parameter("use_sim_time", ros2_client::ParameterValue::Boolean(true))
            .map_err(Arguments)?;
    }
    if let Ok(mut s) = shared.lock() {
        s.started = true;
    }

    // The parameter services (and the validator, which may load a robot) run on their own
    // thread: a slow set never stops the event loop below.
    let spinner = ros.spinner().map_err(|e| Dds(format!("{e:?}")))?;
    let (spun_tx, spun_rx) = std::sync::mpsc::channel::<()>();
    std::thread::spawn(move || {
        let _ = smol::block_on(spinner.spin());
        let _ = spun_tx.send(());
    });

    let (_, diagnostics) = publisher::<DiagnosticArray>(
        &mut ros,
        &names,
        "/diagnostics",
        ("diagnostic_msgs", "DiagnosticArray"),
        &qos(true, 10, false),
    )
    .map_err(Dds)?;
    let lifecycle = if settings.lifecycle {
        Some(Lifecycle::new(&mut ros, &names).map_err(Dds)?)
    } else {
        None
    };
    let (loaded_tx, loaded_rx) = smol::channel::bounded(4);
    let robot_description_topic = names.resolve("robot_description").map_err(Arguments)?;
    let mut node = Node {
        ros,
        names,
        log,
        robot: None,
        stats: Stats::default(),
        outputs: None,
        outputs_qos: qos(true, settings.joint_states_depth.max(10), false),
        joint_states: None,
        joint_states_qos: qos(
            settings.joint_states_reliability == crate::node::settings::Reliability::Reliable,
            settings.joint_states_depth,
            false,
        ),
        trajectories: None,
        lifecycle,
        diagnostics,
        robot_description: None,
        robot_description_topic,
        shared,
        use_sim_time,
        loaded: loaded_tx,
        configuration: 0,
        liveness: liveness::Liveness::new(),
        source: Default::default(),
        settings,
    };
    if node.lifecycle.is_some() {
        node.stats.lifecycle_state = Some(Primary::Unconfigured.label());
        let msg = format!(
            "managed node: unconfigured, waiting for transitions on {}/change_state",
            node.names.fully_qualified()
        );
        node.log.log(Some(&node.ros), LogLevel::Info, &msg);
    } else {
        // Subscribed before the robot's "loaded" line: whoever waits for it can publish.
        node.activate().map_err(Dds)?;
        node.configure(robot).map_err(Dds)?;
    }

    let (sig_tx, sig_rx) = smol::channel::bounded::<i32>(4);
    let mut signals = signal_hook::iterator::Signals::new([
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
    ])
    .map_err(|e| Arguments(format!("signals: {e}")))?;
    let sig_handle = signals.handle();
    std::thread::spawn(move || {
        for s in signals.forever() {
            let _ = sig_tx.try_send(s);
        }
    });
    let mut timer = smol::Timer::interval(Duration::from_secs(1));

    let mut stopped = None;
    smol::block_on(async {
        loop {
            let robot_description = maybe(node.robot_description.as_ref().map(|s| s.async_take()));
            let joint_states = maybe(node.joint_states.as_ref().map(|s| s.async_take()));
            let trajectories = maybe(node.trajectories.as_ref().map(|s| s.async_take()));
            let lifecycle = maybe(node.lifecycle.as_ref().map(|l| l.next()));
            futures::select! {
                m = joint_states.fuse() => {
                    if let Ok((msg, info)) = m {
                        node.on_joint_state(&msg, info.publisher_gid());
                    }
                }
                m = trajectories.fuse() => {
                    if let Ok((msg, _)) = m {
                        node.on_trajectory(&msg);
                    }
                }
                r = lifecycle.fuse() => node.on_lifecycle(r),
                m = robot_description.fuse() => {
                    if let Ok((msg, _)) = m {
                        node.on_robot_description(&msg);
                    }
                }
                built = loaded_rx.recv().fuse() => {
                    if let Ok(built) = built {
                        node.on_robot_loaded(built);
                    }
                }
                change = param_rx.recv().fuse() => {
                    if let Ok(change) = change {
                        node.on_parameter(change);
                    }
                }
                _ = timer.next().fuse() => {
                    if let Err(e) = node.on_timer() {
                        stopped = Some(e);
                        break;
                    }
                }
                s = sig_rx.recv().fuse() => {
                    let msg = format!("signal {}: leaving the graph", s.unwrap_or(0));
                    node.log.log(Some(&node.ros), LogLevel::Info, &msg);
                    break;
                }
            }
        }
    });
    sig_handle.close();
    node.ros.stop_spinner();
    // The spinner's thread holds the DDS context too: let it end (it may be in a slow set).
    let _ = spun_rx.recv_timeout(Duration::from_millis(500));
    // Drop order matters for a clean goodbye to the other participants: endpoints, the
    // node, then the context (RustDDS sends its leave messages then).
    let Node {
        ros,
        outputs,
        joint_states,
        trajectories,
        lifecycle,
        diagnostics,
        robot_description,
        ..
    } = node;
    drop(joint_states);
    drop(trajectories);
    drop(outputs);
    drop(lifecycle);
    drop(diagnostics);
    drop(robot_description);
    drop(ros);
    drop(context);
    match stopped {
        Some(e) => Err(Dds(e)),
        None => Ok(()),
    }
}
