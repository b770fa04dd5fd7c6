//! The QoS profiles of the node's endpoints, and its DDS participant.

use std::time::Duration;

use ros2_client::dds::rustdds;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, QosProfile};

use crate::node::args::{DiscoveryRange, RosEnv};

/// A QoS profile: reliable or best effort, keep-last `depth`, transient local when `latched`.
pub fn qos(reliable: bool, depth: usize, latched: bool) -> QosProfile {
    let r = if reliable {
        Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        }
    } else {
        Reliability::BestEffort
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

/// The DDS participant for the environment: domain id, and loopback only for LOCALHOST/OFF.
pub(super) fn participant(env: &RosEnv) -> Result<rustdds::DomainParticipant, String> {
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

/// A ros2-client context on the participant the environment (`ROS_DOMAIN_ID`,
/// `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`) asks for, as the node makes it.
pub fn context_from_env() -> Result<Context, String> {
    let env = RosEnv::from_vars(|k| std::env::var(k).ok())?;
    Context::from_domain_participant(participant(&env)?).map_err(|e| format!("{e:?}"))
}
