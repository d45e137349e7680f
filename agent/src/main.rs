//! The agent process of the ConvCAO swarm: one UAV's detection, 3-D localisation and Algorithm 2 over Zenoh.
//! The step is `convcao_agent::node`, its Zenoh shell `convcao_agent::service`; this binary parses and calls.

use clap::{Args, Parser, Subcommand};
use convcao_process::RunFileArgs;
use convcao_proto::UavId;
use std::path::PathBuf;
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
    Run(RunArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// This agent's UAV id (0..=65534); a restarted agent with the same id takes its UAV back
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=0xFFFE))]
    id: u32,
    #[command(flatten)]
    file: RunFileArgs,
    /// Per-step log of this agent (JSON lines), appended
    #[arg(long)]
    log: Option<PathBuf>,
}

/// Zenoh's runtimes of an agent, unless `ZENOH_RUNTIME` says otherwise: its receiving, sending, accepting and
/// timer tasks handed over to the one application runtime, so that an agent, which moves a few small messages and
/// one frame a step, runs its Zenoh work on that runtime's two threads instead of six of Zenoh's own. Measured with `swarm bench-scale --sizes 4,16,64`
/// alternating against Zenoh's defaults (BENCHMARKS.md): ratio to the ideal 0.69 → 0.71 / 0.75 → 0.78 /
/// 0.71 → 0.73 (medians), no step missing. Only the agents: the router keeps Zenoh's defaults (one thread for
/// all its receiving made 80 agents joining at once lose their liveliness).
const AGENT_ZENOH_RUNTIME: &str =
    "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app))";

fn main() -> ExitCode {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // SAFETY: the first statement of main, before any thread of this process exists (Zenoh reads the
        // variable when it first starts a runtime), so nothing can read the environment concurrently.
        unsafe { std::env::set_var("ZENOH_RUNTIME", AGENT_ZENOH_RUNTIME) };
    }
    convcao_process::main_with("agent", "info,zenoh=warn,ort=warn", || match Cli::parse().command {
        Command::Run(args) => convcao_agent::service::run(UavId(args.id), &args.file.load()?, args.log.as_deref()),
    })
}
