//! The DDS floor for `benches/node_latency.sh`: a bare ros2-client node that republishes every
//! /joint_states on /relay/torques unchanged, with the node's QoS and participant. Runs until
//! SIGINT/SIGTERM. usage: cargo bench --bench relay
use futures::FutureExt;
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions};

use loopdyn::node::messages::JointState;
use loopdyn::node::ros::{context_from_env, qos};

fn main() {
    let context = context_from_env().unwrap();
    let mut node = context
        .new_node(NodeName::new("/", "relay").unwrap(), NodeOptions::new())
        .unwrap();
    let js = node
        .create_topic(
            &Name::parse("/joint_states").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &qos(false, 1000, false),
        )
        .unwrap();
    let sub = node.create_subscription::<JointState>(&js, None).unwrap();
    let out = node
        .create_topic(
            &Name::parse("/relay/torques").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &qos(true, 100, false),
        )
        .unwrap();
    let publisher = node.create_publisher::<JointState>(&out, None).unwrap();
    let (tx, rx) = smol::channel::bounded::<()>(1);
    let mut signals = signal_hook::iterator::Signals::new([
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
    ])
    .unwrap();
    std::thread::spawn(move || {
        if signals.forever().next().is_some() {
            let _ = tx.try_send(());
        }
    });
    let executor = smol::LocalExecutor::new();
    executor.spawn(node.spinner().unwrap().spin()).detach();
    smol::block_on(executor.run(async {
        loop {
            futures::select! {
                m = sub.async_take().fuse() => if let Ok((msg, _)) = m { let _ = publisher.publish(msg); },
                _ = rx.recv().fuse() => break,
            }
        }
    }));
}
