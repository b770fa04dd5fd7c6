//! The ROS 2 node over ros2-client: a thin layer that maps messages onto [`Processor`].

use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures::{FutureExt, StreamExt, future};
use ros2_client::dds::{Publisher, Subscription, rustdds};
use ros2_client::log::LogLevel as RosLevel;
use ros2_client::qos::{Durability, History, Reliability as QosReliability, WhenFull};
use ros2_client::rosout::RosoutRaw;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, QosProfile,
};

use super::args::{DiscoveryRange, LogLevel, RosArgs, RosEnv};
use super::diagnostics::Stats;
use super::messages::{DiagnosticArray, JointState, StringMsg, Time};
use super::names::Names;
use super::params::{Reliability, STARTUP_ONLY, Settings, read_params_file};
use super::processor::{Outcome, PASSIVE_TOLERANCE, Processor, Reject};
use super::setup::{TORQUE, TRAJECTORY, build_processor, load, sensitivity_ids, sensitivity_topic};
use crate::model::{Description, ParamId};

/// Logs to stdout (rcl's console format) and to `/rosout`.
struct Logger {
    level: LogLevel,
    stdout: bool,
    name: String,
    /// Last time each throttled warning was shown.
    throttle: Vec<(String, Instant)>,
}

impl Logger {
    fn log(&mut self, node: Option<&Node>, level: LogLevel, msg: &str) {
        if level < self.level {
            return;
        }
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        if self.stdout {
            let tag = match level {
                LogLevel::Debug => "DEBUG",
                LogLevel::Info => "INFO",
                LogLevel::Warn => "WARN",
                LogLevel::Error => "ERROR",
                LogLevel::Fatal => "FATAL",
            };
            println!(
                "[{tag}] [{}.{:09}] [{}]: {msg}",
                now.as_secs(),
                now.subsec_nanos(),
                self.name
            );
        }
        if let Some(node) = node {
            let l = match level {
                LogLevel::Debug => RosLevel::Debug,
                LogLevel::Info => RosLevel::Info,
                LogLevel::Warn => RosLevel::Warn,
                LogLevel::Error => RosLevel::Error,
                LogLevel::Fatal => RosLevel::Fatal,
            };
            let stamp = ros2_client::builtin_interfaces::Time::from_nanos(now.as_nanos() as i64);
            node.rosout_raw(stamp, l, &self.name, msg, file!(), "loopdyn_node", line!());
        }
    }

    /// A warning shown at most once a second per `key`.
    fn warn_throttled(&mut self, node: Option<&Node>, key: &str, msg: &str) {
        let now = Instant::now();
        match self.throttle.iter_mut().find(|(k, _)| k == key) {
            Some((_, t)) if now.duration_since(*t) < Duration::from_secs(1) => return,
            Some((_, t)) => *t = now,
            None => self.throttle.push((key.to_string(), now)),
        }
        self.log(node, LogLevel::Warn, msg);
    }
}

/// What the parameter validator needs to know (shared with the spinner's thread).
struct Shared {
    description: Option<Description>,
    settings: Settings,
    /// False while the node declares its parameters (the validator sees those too).
    started: bool,
}

fn validate(shared: &Mutex<Shared>, name: &str, value: &ParameterValue) -> Result<(), String> {
    let s = shared.lock().map_err(|_| "internal error".to_string())?;
    if !s.started {
        return Ok(());
    }
    if STARTUP_ONLY.contains(&name) {
        return Err(format!(
            "parameter '{name}' takes effect only at start-up (pass it with -p or --params-file)"
        ));
    }
    let mut next = s.settings.clone();
    next.apply(name, value)?;
    match name {
        "urdf_path" | "robot_description" | "gravity" => {
            if let Some(d) = load(&next)? {
                crate::model::Model::with_gravity(&d, next.gravity).map_err(|e| e.to_string())?;
                if name != "gravity" {
                    sensitivity_ids(&d, &next).map_err(|e| {
                        format!("the new robot does not have every sensitivity parameter: {e}")
                    })?;
                }
            }
        }
        "sensitivity_parameters" => {
            if let Some(d) = &s.description {
                let ids = sensitivity_ids(d, &next)?;
                // Geometric parameters that would open a loop are refused here, with the reason.
                let model = crate::model::Model::with_gravity(d, next.gravity)
                    .map_err(|e| e.to_string())?;
                crate::sensitivity::TorqueSensitivity::new(d, &model, &ids)
                    .map_err(|e| e.message)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// A QoS profile: reliable or best effort, keep-last `depth`, transient local when `latched`.
pub fn qos(reliable: bool, depth: usize, latched: bool) -> QosProfile {
    let r = if reliable {
        QosReliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        }
    } else {
        QosReliability::BestEffort
    };
    QosProfile::subscription_default()
        .reliability(r)
        .durability(if latched {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth })
}

struct Outputs {
    torques: Publisher<Arc<JointState>>,
    tree: Publisher<Arc<JointState>>,
    sensitivity: Vec<(String, Publisher<Arc<JointState>>)>,
    trajectory: Vec<(String, Publisher<Arc<JointState>>)>,
}

impl Outputs {
    /// The sensitivity publishers for `proc` (reusing those whose topic stays).
    fn update(
        &mut self,
        node: &mut Node,
        names: &Names,
        d: &Description,
        proc: &Processor,
        q: &QosProfile,
    ) -> Result<(), String> {
        self.sensitivity = sensitivity_publishers(
            node,
            names,
            d,
            proc,
            TORQUE,
            std::mem::take(&mut self.sensitivity),
            q,
        )?;
        let old = std::mem::take(&mut self.trajectory);
        if proc.trajectory.is_some() {
            self.trajectory = sensitivity_publishers(node, names, d, proc, TRAJECTORY, old, q)?;
        }
        Ok(())
    }
}

fn publisher<M: serde::Serialize>(
    node: &mut Node,
    names: &Names,
    topic: &str,
    pkg: &str,
    ty: &str,
    q: &QosProfile,
) -> Result<(String, Publisher<M>), String> {
    let full = names.resolve(topic)?;
    let name = Name::parse(&full).map_err(|e| format!("topic {full}: {e:?}"))?;
    let t = node
        .create_topic(&name, MessageTypeName::new(pkg, ty), q)
        .map_err(|e| format!("topic {full}: {e:?}"))?;
    let p = node
        .create_publisher(&t, None)
        .map_err(|e| format!("publisher {full}: {e:?}"))?;
    Ok((full, p))
}

/// The publishers of `~/<prefix>/...` for `proc`'s parameters, reusing those whose topic stays.
#[allow(clippy::type_complexity)]
fn sensitivity_publishers(
    node: &mut Node,
    names: &Names,
    d: &Description,
    proc: &Processor,
    prefix: &str,
    mut old: Vec<(String, Publisher<Arc<JointState>>)>,
    q: &QosProfile,
) -> Result<Vec<(String, Publisher<Arc<JointState>>)>, String> {
    let mut out = Vec::new();
    for p in &proc.pipeline.sensitivity.params {
        let topic = sensitivity_topic(prefix, d, p);
        let full = names.resolve(&topic)?;
        match old.iter().position(|(t, _)| *t == full) {
            Some(k) => out.push(old.swap_remove(k)),
            None => out.push(publisher(
                node,
                names,
                &topic,
                "sensor_msgs",
                "JointState",
                q,
            )?),
        }
    }
    Ok(out)
}

pub fn main(argv: Vec<String>) -> ExitCode {
    match run(argv) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[FATAL] [loopdyn]: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The DDS participant for the environment: domain id, and loopback only for LOCALHOST/OFF.
pub fn participant(env: &RosEnv) -> Result<rustdds::DomainParticipant, String> {
    let b = rustdds::DomainParticipantBuilder::new(env.domain_id);
    let b = match env.range {
        DiscoveryRange::Subnet => b,
        DiscoveryRange::Localhost | DiscoveryRange::Off => {
            b.with_only_networks([std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST)])
        }
    };
    b.build().map_err(|e| {
        format!(
            "cannot create the DDS participant on domain {}: {e:?}",
            env.domain_id
        )
    })
}

fn run(argv: Vec<String>) -> Result<(), String> {
    let args = RosArgs::parse(argv.get(1..).unwrap_or(&[]))?;
    let env = RosEnv::from_vars(|k| std::env::var(k).ok())?;
    let names = Names::new(
        args.node_name.as_deref().unwrap_or("loopdyn"),
        args.namespace.as_deref().unwrap_or("/"),
        args.remaps.clone(),
    )?;
    let mut log = Logger {
        level: args.log_level.unwrap_or(LogLevel::Info),
        stdout: args.stdout,
        name: names.node.clone(),
        throttle: Vec::new(),
    };

    // Parameters: defaults, then parameter files, then -p (rcl's precedence).
    let mut settings = Settings::default();
    let mut overrides = Vec::new();
    for f in &args.params_files {
        overrides.extend(read_params_file(f, &names.fully_qualified())?);
    }
    overrides.extend(args.params.iter().cloned());
    let mut use_sim_time = false;
    for (name, v) in &overrides {
        settings.apply(name, v)?;
        if name == "use_sim_time" {
            use_sim_time = matches!(v, ParameterValue::Boolean(true));
        }
    }
    let description = load(&settings)?;
    let mut processor = match &description {
        Some(d) => Some(build_processor(d, &settings)?),
        None => None,
    };
    let default_params: Vec<String> = description
        .as_ref()
        .map(|d| ParamId::masses(d).iter().map(|p| p.name(d)).collect())
        .unwrap_or_default();

    if !env.static_peers.is_empty() {
        log.log(
            None,
            LogLevel::Warn,
            &format!(
                "ROS_STATIC_PEERS={} is set, but RustDDS cannot add static peers: ignored",
                env.static_peers.join(";")
            ),
        );
    }
    if env.range == DiscoveryRange::Off {
        log.log(None, LogLevel::Warn, "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot turn discovery off; discovering on loopback only");
    }
    let context =
        Context::from_domain_participant(participant(&env)?).map_err(|e| format!("{e:?}"))?;

    let shared = Arc::new(Mutex::new(Shared {
        description: description.clone(),
        settings: settings.clone(),
        started: false,
    }));
    let (param_tx, param_rx) = smol::channel::unbounded::<(String, ParameterValue)>();
    let mut options = NodeOptions::new().enable_rosout(args.rosout);
    for (n, v) in settings.declared(&default_params) {
        options = options.declare_parameter(n, v);
    }
    let (shared_v, shared_a) = (Arc::clone(&shared), Arc::clone(&shared));
    options = options
        .parameter_validator(Box::new(move |name, value| {
            validate(&shared_v, name, value)
        }))
        .parameter_set_action(Box::new(move |name, value| {
            // Declarations run this too; only later sets are changes.
            if shared_a.lock().is_ok_and(|s| s.started) {
                let _ = param_tx.try_send((name.to_string(), value.clone()));
            }
            Ok(())
        }));
    let node_name =
        NodeName::new(&names.namespace, &names.node).map_err(|e| format!("node name: {e:?}"))?;
    let mut node = context
        .new_node(node_name, options)
        .map_err(|e| format!("cannot create the node: {e:?}"))?;
    if use_sim_time {
        node.set_parameter("use_sim_time", ParameterValue::Boolean(true))?;
    }
    if let Ok(mut s) = shared.lock() {
        s.started = true;
    }

    let executor = smol::LocalExecutor::new();
    executor
        .spawn(node.spinner().map_err(|e| format!("{e:?}"))?.spin())
        .detach();

    let out_qos = qos(true, settings.joint_states_depth.max(10), false);
    let (_, torques) = publisher(
        &mut node,
        &names,
        "~/torques",
        "sensor_msgs",
        "JointState",
        &out_qos,
    )?;
    let (_, tree) = publisher(
        &mut node,
        &names,
        "~/tree_joint_states",
        "sensor_msgs",
        "JointState",
        &out_qos,
    )?;
    let mut outputs = Outputs {
        torques,
        tree,
        sensitivity: Vec::new(),
        trajectory: Vec::new(),
    };
    if let (Some(p), Some(d)) = (&processor, &description) {
        outputs.update(&mut node, &names, d, p, &out_qos)?;
    }
    let (_, diagnostics) = publisher::<DiagnosticArray>(
        &mut node,
        &names,
        "/diagnostics",
        "diagnostic_msgs",
        "DiagnosticArray",
        &qos(true, 10, false),
    )?;

    let js_qos = qos(
        settings.joint_states_reliability == Reliability::Reliable,
        settings.joint_states_depth,
        false,
    );
    let js_name = names.resolve("joint_states")?;
    let js_topic = node
        .create_topic(
            &Name::parse(&js_name).map_err(|e| format!("{js_name}: {e:?}"))?,
            MessageTypeName::new("sensor_msgs", "JointState"),
            &js_qos,
        )
        .map_err(|e| format!("{e:?}"))?;
    let js_sub: Subscription<JointState> = node
        .create_subscription(&js_topic, None)
        .map_err(|e| format!("{e:?}"))?;
    let rd_name = names.resolve("robot_description")?;
    let mut rd_sub: Option<Subscription<StringMsg>> = None;
    let subscribe_rd = |node: &mut Node| -> Result<Subscription<StringMsg>, String> {
        let t = node
            .create_topic(
                &Name::parse(&rd_name).map_err(|e| format!("{e:?}"))?,
                MessageTypeName::new("std_msgs", "String"),
                &qos(true, 1, true),
            )
            .map_err(|e| format!("{e:?}"))?;
        node.create_subscription(&t, None)
            .map_err(|e| format!("{e:?}"))
    };
    if description.is_none() {
        rd_sub = Some(subscribe_rd(&mut node)?);
        log.log(
            Some(&node),
            LogLevel::Info,
            &format!("no urdf_path or robot_description: waiting for the robot on {rd_name}"),
        );
    }

    let (sig_tx, sig_rx) = smol::channel::bounded::<i32>(4);
    let mut signals = signal_hook::iterator::Signals::new([
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
    ])
    .map_err(|e| format!("signals: {e}"))?;
    let sig_handle = signals.handle();
    std::thread::spawn(move || {
        for s in signals.forever() {
            let _ = sig_tx.try_send(s);
        }
    });

    let robot_name = |d: &Option<Description>| d.as_ref().map_or(String::new(), |d| d.name.clone());
    let mut robot = robot_name(&description);
    let mut description = description;
    let mut stats = Stats::default();
    if let Some(d) = &description {
        log.log(Some(&node), LogLevel::Info, &format!(
            "robot '{}' loaded from {}: {} actuated joints; subscribed to {js_name}; publishing {}/torques",
            d.name,
            d.source,
            processor.as_ref().map_or(0, |p| p.torques.name.len()),
            names.fully_qualified()
        ));
    }
    let mut timer = smol::Timer::interval(Duration::from_secs(1));

    smol::block_on(executor.run(async {
        loop {
            let rd_next = match &rd_sub {
                Some(s) => future::Either::Left(s.async_take()),
                None => future::Either::Right(future::pending()),
            };
            futures::select! {
                m = js_sub.async_take().fuse() => {
                    let Ok((msg, _)) = m else { continue };
                    let Some(proc) = processor.as_mut() else {
                        stats.received += 1;
                        stats.rejected_no_model += 1;
                        log.warn_throttled(Some(&node), "no_model", "joint state ignored: no robot model loaded yet");
                        continue;
                    };
                    match stats.process(proc, &msg) {
                        Ok(Outcome::Primed) => {}
                        Ok(Outcome::Published) => {
                            // The outputs are volatile: a sample no subscriber is matched to is
                            // never seen by anyone, so it is not even serialized.
                            // A clone of the Arc, not of the message: nothing is allocated
                            // here (the Processor's fields say why).
                            let send = |p: &Publisher<Arc<JointState>>, m: &Arc<JointState>| {
                                if p.get_subscription_count(&node) > 0 {
                                    let _ = p.publish(Arc::clone(m));
                                }
                            };
                            send(&outputs.torques, &proc.torques);
                            if settings.publish_tree_joint_states {
                                send(&outputs.tree, &proc.tree);
                            }
                            for ((_, p), m) in outputs.sensitivity.iter().zip(&proc.sensitivity) {
                                send(p, m);
                            }
                            if let Some(t) = proc.trajectory.as_ref() {
                                if proc.trajectory_ready {
                                    for ((_, p), m) in outputs.trajectory.iter().zip(&t.messages) {
                                        send(p, m);
                                    }
                                } else if let Some(why) = &t.suspended {
                                    log.warn_throttled(Some(&node), "trajectory", &format!("trajectory sensitivity suspended, nothing published for it: {why}"));
                                }
                            }
                            if proc.passive_deviation > PASSIVE_TOLERANCE {
                                log.warn_throttled(Some(&node), "passive", &format!(
                                    "given passive joint positions are {:.3e} from the loop solution (tolerance {PASSIVE_TOLERANCE:e})", proc.passive_deviation));
                            }
                        }
                        Err(r) => {
                            let why = if r == Reject::LoopNotClosed { format!(": {}", proc.last_error) } else { String::new() };
                            log.warn_throttled(Some(&node), r.key(), &format!(
                                "rejected a joint state (stamp {:.6}): {}{why} ({} so far)", msg.header.stamp.seconds(), r.key(), stats.rejected[r.index()]));
                        }
                    }
                }
                m = rd_next.fuse() => {
                    let Ok((msg, _)) = m else { continue };
                    match Description::from_str(&msg.data, &format!("{rd_name} (topic)")).map_err(|e| e.to_string()).and_then(|d| build_processor(&d, &settings).map(|p| (d, p))) {
                        Ok((d, p)) => {
                            if let Err(e) = outputs.update(&mut node, &names, &d, &p, &out_qos) {
                                log.log(Some(&node), LogLevel::Error, &e);
                            }
                            log.log(Some(&node), LogLevel::Info, &format!("robot '{}' loaded from {rd_name}", d.name));
                            robot = d.name.clone();
                            if let Ok(mut s) = shared.lock() {
                                s.description = Some(d.clone());
                            }
                            description = Some(d);
                            processor = Some(p);
                        }
                        Err(e) => log.log(Some(&node), LogLevel::Error, &format!("cannot use the robot from {rd_name}: {e}")),
                    }
                }
                change = param_rx.recv().fuse() => {
                    let Ok((name, value)) = change else { continue };
                    if let Err(e) = settings.apply(&name, &value) {
                        log.log(Some(&node), LogLevel::Error, &e);
                        continue;
                    }
                    if let Ok(mut s) = shared.lock() {
                        s.settings = settings.clone();
                    }
                    let result: Result<(), String> = (|| {
                        match name.as_str() {
                            "acceleration_source" => {
                                if let Some(p) = processor.as_mut() { p.set_acceleration_source(settings.acceleration_source) }
                            }
                            "sensitivity_parameters" => {
                                if let (Some(p), Some(d)) = (processor.as_mut(), &description) {
                                    p.set_parameters(&sensitivity_ids(d, &settings)?).map_err(|e| e.to_string())?;
                                    outputs.update(&mut node, &names, d, p, &out_qos)?;
                                }
                            }
                            "trajectory_sensitivity" => {
                                if let (Some(p), Some(d)) = (processor.as_mut(), &description) {
                                    p.set_trajectory_sensitivity(settings.trajectory_sensitivity).map_err(|e| e.to_string())?;
                                    outputs.update(&mut node, &names, d, p, &out_qos)?;
                                }
                            }
                            "urdf_path" | "robot_description" | "gravity" => {
                                description = load(&settings)?;
                                if description.is_none() && rd_sub.is_none() {
                                    rd_sub = Some(subscribe_rd(&mut node)?);
                                }
                                processor = match &description { Some(d) => Some(build_processor(d, &settings)?), None => None };
                                if let (Some(p), Some(d)) = (&processor, &description) {
                                    outputs.update(&mut node, &names, d, p, &out_qos)?;
                                }
                                robot = robot_name(&description);
                                if let Ok(mut s) = shared.lock() { s.description = description.clone(); }
                            }
                            _ => {}
                        }
                        Ok(())
                    })();
                    match result {
                        Ok(()) => log.log(Some(&node), LogLevel::Info, &format!("parameter {name} = {value:?}")),
                        Err(e) => log.log(Some(&node), LogLevel::Error, &format!("parameter {name}: {e}")),
                    }
                }
                _ = timer.next().fuse() => {
                    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
                    let stamp = if use_sim_time { Time::from_nanos(node.time_now().to_nanos()) } else { Time::from_nanos(now.as_nanos() as i64) };
                    let _ = diagnostics.publish(stats.report(stamp, &names.fully_qualified(), &robot, processor.as_ref()));
                }
                s = sig_rx.recv().fuse() => {
                    log.log(Some(&node), LogLevel::Info, &format!("signal {}: leaving the graph", s.unwrap_or(0)));
                    break;
                }
            }
        }
    }));
    sig_handle.close();
    node.stop_spinner();
    // Drop order matters for a clean goodbye to the other participants: endpoints, the
    // node, its executor, then the context (RustDDS sends its leave messages then).
    drop(outputs);
    drop(diagnostics);
    drop(js_sub);
    drop(rd_sub);
    drop(node);
    drop(executor);
    drop(context);
    Ok(())
}
