//! `loopdyn_node`: the ROS 2 node (`src/node/`). Takes the ROS 2 command line (`--ros-args ...`).

#[cfg(feature = "ros")]
fn main() -> std::process::ExitCode {
    loopdyn::node::main(std::env::args().collect())
}

// No `required-features` in Cargo.toml: colcon's cargo-ament-build installs only the binaries
// whose features it was passed by name, which default features never are.
#[cfg(not(feature = "ros"))]
fn main() -> std::process::ExitCode {
    eprintln!("loopdyn_node was built without its `ros` feature (cargo build --features ros)");
    std::process::ExitCode::from(2)
}
