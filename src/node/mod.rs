//! Everything ROS: arguments, parameters, names, messages, and the node itself. The math is in
//! the rest of the crate; [`processor`] maps one JointState onto it without any DDS.

pub mod args;
pub mod diagnostics;
pub mod estimator;
pub mod live_trajectory;
pub mod messages;
pub mod names;
pub mod params;
pub mod processor;
pub mod ros;
pub mod setup;
