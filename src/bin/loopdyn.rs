//! `loopdyn`: the command line (`src/cli/`).

#[cfg(feature = "cli")]
fn main() -> std::process::ExitCode {
    loopdyn::cli::main()
}

// No `required-features` in Cargo.toml: colcon's cargo-ament-build installs only the binaries
// whose features it was passed by name, which default features never are.
#[cfg(not(feature = "cli"))]
fn main() -> std::process::ExitCode {
    eprintln!("loopdyn was built without its `cli` feature (cargo build --features cli)");
    std::process::ExitCode::from(2)
}
