//! `swarm`: the launcher of the distributed swarm. Until the swarm processes exist it only says so; the
//! in-process convergence test bed is `cargo run --release -p convcao-deploy --example testbed`.

use clap::Parser;
use std::process::ExitCode;

/// Launches a ConvCAO swarm (sim-server, coordinator and one agent per UAV). Not implemented yet: see the
/// swarm issue. The convergence test bed runs with `cargo run --release -p convcao-deploy --example testbed`.
#[derive(Parser)]
#[command(version, about)]
struct Cli {}

fn main() -> ExitCode {
    let _ = Cli::parse();
    eprintln!("swarm: the distributed swarm is not implemented yet; run the test bed with");
    eprintln!("  cargo run --release -p convcao-deploy --example testbed");
    ExitCode::FAILURE
}
