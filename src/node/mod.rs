//! The ROS 2 node: a JointState stream in, torques and sensitivities out.
//!
//! Everything here but `ros/` is free of DDS — the ROS command line and parameters, names,
//! messages, the estimator, and the [`Processor`] that maps one JointState onto the library —
//! so the offline bag tool (`loopdyn bag`) runs exactly the node's code. `ros/` is the only
//! place that speaks DDS (ros2-client): the node's handlers, publishers, QoS and logging.

#[cfg(feature = "ros")]
pub(crate) mod args;
mod estimator;
pub(crate) mod feedforward;
#[cfg(feature = "ros")]
pub(crate) mod lifecycle;
mod live_trajectory;
pub mod messages;
pub(crate) mod names;
pub(crate) mod processor;
mod residual;
pub(crate) mod robot;
pub(crate) mod settings;
#[cfg(feature = "ros")]
pub(crate) mod source;
pub(crate) mod stats;

#[cfg(feature = "ros")]
pub mod ros;

pub use estimator::AccelerationSource;
pub use feedforward::FeedforwardMode;
pub use processor::{Outcome, Processor, Reject};
#[cfg(feature = "ros")]
pub use ros::main;
