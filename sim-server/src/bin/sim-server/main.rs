//! `sim-server`: the embedded city simulator. `run` serves a swarm run's world on Zenoh; `serve` does the same
//! stand-alone with explicit endpoints; `snapshot` renders one view and writes what a person wants to look at;
//! `dataset` writes labelled frames for training a detector; `census` counts the objects of interest per area.

mod census;
mod dataset;
mod serve;
mod snapshot;

use clap::{Parser, Subcommand};
use convcao_sim_server::camera::CameraSpec;
use std::process::ExitCode;

/// The ConvCAO city simulator: a seeded procedural city with traffic, UAVs and RGB + depth cameras.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one UAV view and write rgb.png, depth.pfm (lossless metres), depth.png (for the eye), truth.json,
    /// truth_boxes.png (the ground-truth boxes drawn) and map.png (the city from above with the three areas
    /// and the camera footprint) into DIR.
    Snapshot(snapshot::SnapshotArgs),
    /// Serve the world over Zenoh in the swarm's lockstep (docs/ARCHITECTURE.md) until --max-steps or Ctrl-C,
    /// with explicit endpoints; prints a JSON summary (steps, timeouts, refused messages by reason) at the end.
    Serve(serve::ServeArgs),
    /// Serve the world for a swarm run described by the run's TOML file ([run], [zenoh], [timeouts], [camera],
    /// [sim]), as a client of the run's router; stops after [run] steps, on Ctrl-C or SIGTERM.
    Run(serve::RunArgs),
    /// Write N frames with YOLO labels (images/, labels/, depth/, classes.txt) into DIR, from poses sampled in
    /// the three areas as the swarm would fly them, traffic moving between frames.
    Dataset(dataset::DatasetArgs),
    /// Count the objects of interest in each operational area of a few cities: cars, trucks, people, and how
    /// many never move (parked vehicles, people standing still).
    Census(census::CensusArgs),
}

/// Image size of the UAV cameras.
#[derive(clap::Args, Debug, Clone, Copy)]
struct ImageArgs {
    /// Image width, pixels (8..=1024).
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Image height, pixels (8..=1024).
    #[arg(long, default_value_t = 240)]
    height: u32,
}

impl ImageArgs {
    fn spec(&self) -> anyhow::Result<CameraSpec> {
        let spec = CameraSpec { width: self.width, height: self.height, ..Default::default() };
        spec.validate()?;
        Ok(spec)
    }
}

fn main() -> ExitCode {
    convcao_process::main_with("sim-server", "info,zenoh=warn", || match Cli::parse().command {
        Command::Snapshot(args) => snapshot::run(&args),
        Command::Serve(args) => serve::serve(&args),
        Command::Run(args) => serve::run(&args),
        Command::Dataset(args) => dataset::run(&args),
        Command::Census(args) => census::run(&args),
    })
}
