//! `swarm`: launches the distributed ConvCAO swarm on this host (see `convcao_deploy::swarm`).

use clap::{Args, Parser, Subcommand};
use convcao_deploy::swarm::config::SwarmFile;
use convcao_deploy::swarm::launch::{LaunchOptions, launch};
use convcao_deploy::swarm::process::Binaries;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "swarm", version, about = "Launches and inspects ConvCAO swarm runs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the swarm: the launcher's Zenoh router, the sim-server, the coordinator and one agent per UAV as
    /// separate processes on loopback (explicit endpoints, no multicast). Leaves in DIR: swarm.toml (the run's
    /// effective file), run.jsonl (one line per step), agents/, logs/, summary.json, j.png, trajectories.png
    /// and views/uav-N.png (each UAV's final view with its detections).
    Run(RunArgs),
    /// Print the run's file with every default filled in (a starting point for --config).
    DefaultConfig,
}

#[derive(Args)]
struct RunArgs {
    /// The run's TOML file; the options below override it
    #[arg(long)]
    config: Option<PathBuf>,
    /// Number of UAVs (one agent process each)
    #[arg(long)]
    uavs: Option<u32>,
    /// Operational area: 1 (roundabout), 2 (office complex) or 3 (semi-urban district)
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=3))]
    area: Option<u8>,
    /// Steps to run
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of the world and of every agent's random choices
    #[arg(long)]
    seed: Option<u64>,
    /// Router endpoint the launcher listens on and every process connects to, e.g. tcp/127.0.0.1:7447
    #[arg(long)]
    router: Option<String>,
    /// Run directory (must not hold a run already)
    #[arg(long, default_value = "runs/latest")]
    out: PathBuf,
    /// Directory of the sim-server, coordinator and agent binaries [default: beside this executable]
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// No progress bar (for logs and CI)
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    let result = match Cli::parse().command {
        Command::Run(args) => run(args),
        Command::DefaultConfig => {
            print!("{}", SwarmFile::default().to_toml());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: RunArgs) -> Result<(), String> {
    let mut file = match &args.config {
        Some(p) => SwarmFile::load(p).map_err(|e| e.to_string())?,
        None => SwarmFile::default(),
    };
    if let Some(v) = args.uavs {
        file.run.uavs = v;
    }
    if let Some(v) = args.area {
        file.run.area = v;
    }
    if let Some(v) = args.steps {
        file.run.steps = v;
    }
    if let Some(v) = args.seed {
        file.run.seed = v;
    }
    if let Some(v) = args.router {
        file.zenoh.router = v;
    }
    // The model path is relative to the directory the swarm was started from; the processes get it absolute.
    if file.detector.model.is_relative() {
        file.detector.model = std::env::current_dir().map_err(|e| e.to_string())?.join(&file.detector.model);
    }
    let bins = match &args.bin_dir {
        Some(d) => Binaries::in_dir(d)?,
        None => Binaries::beside_current_exe()?,
    };
    let out = args.out.clone();
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| e.to_string())?;
    let summary = runtime.block_on(launch(LaunchOptions { file, out: args.out, bins, progress: !args.quiet }))?;
    println!(
        "{} steps with {} UAVs on area #{}: J from {:.2} (first 5 steps) to {:.2} (last 50), {:.1} steps/s, \
         coordination overhead {:.2} ms (median)",
        summary.steps,
        summary.uavs,
        summary.area,
        summary.initial_j,
        summary.final_j,
        summary.steps_per_s,
        summary.coordination_overhead_ms.median
    );
    println!("results in {}: summary.json, run.jsonl, j.png, trajectories.png, views/", out.display());
    Ok(())
}
