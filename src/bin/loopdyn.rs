//! `loopdyn`: the command line (`src/cli/`).

fn main() -> std::process::ExitCode {
    loopdyn::cli::main()
}
