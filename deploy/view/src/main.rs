//! `convcao-view`: the ConvCAO swarm in Rerun.
//!
//! - `live --config DIR/swarm.toml`: joins a running swarm as a read-only member and logs it as it flies
//!   (`swarm run --rerun` / `--save FILE` start it);
//! - `replay DIR`: turns a finished run's directory into the same recording from its logs (`swarm view DIR`).
//!
//! Either writes an `.rrd` (`--save`), starts a viewer (`--spawn`) or streams to one (`--connect`). The viewer
//! is the Python package of the same version: `pip install rerun-sdk==0.36.3`, then `rerun FILE.rrd`.

mod layout;
mod live;
mod replay;
mod scene;
mod sink;
mod world;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "convcao-view",
    version,
    about = "The ConvCAO swarm in Rerun: live, or replayed from a run's directory"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Watch a running swarm: subscribe to its scores, reports and previews as the run's read-only `viewer`
    Live(live::LiveArgs),
    /// A finished run's directory (`swarm run --out DIR`) into Rerun, from its logs
    Replay(replay::ReplayArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    convcao_process::main_with("convcao-view", "info,zenoh=warn,ort=warn,re_=warn", || match &cli.command {
        Command::Live(args) => live::live(args),
        Command::Replay(args) => replay::replay(args),
    })
}
