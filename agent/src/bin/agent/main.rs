//! The agent process of the ConvCAO swarm: one UAV's detection, 3-D localisation and Algorithm 2 over Zenoh.
//! The step itself is `convcao_agent::node`; this binary only connects it to the run.

mod run;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "agent", version, about = "A ConvCAO UAV agent: detection, 3-D localisation and Algorithm 2")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly one UAV of the swarm: detect, localise, publish detections, take Δ_i, decide and command the next
    /// pose, every step, over Zenoh. Reads [run], [zenoh], [timeouts], [algorithm], [constraints], [detector]
    /// and [localise] of the run's file.
    Run(run::RunArgs),
}

fn main() -> ExitCode {
    convcao_proto::process::main_with("agent", "info,zenoh=warn,ort=warn", || match Cli::parse().command {
        Command::Run(args) => run::run(&args),
    })
}
