//! `loopdyn_node`: the ROS 2 node. Takes the ROS 2 command line (`--ros-args ...`).

fn main() -> std::process::ExitCode {
    loopdyn::node::main(std::env::args().collect())
}
