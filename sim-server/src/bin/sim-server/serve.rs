//! `sim-server run` (a swarm run's simulator, from the run's file) and `sim-server serve` (stand-alone, with
//! explicit endpoints): both build a [`ServerConfig`] and serve it until the last step or a stop signal.

use crate::ImageArgs;
use anyhow::Context;
use convcao_process::{NetArgs, RunFileArgs, runtime};
use convcao_proto::keys::RunName;
use convcao_sim_server::config::SimFile;
use convcao_sim_server::lockstep::{WorldConfig, WorldSection};
use convcao_sim_server::service::{ServerConfig, serve as serve_world};
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    file: RunFileArgs,
    /// Also write the summary JSON here.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Append each step's timeline here, one JSON line per step: when it began, each frame's render time and
    /// publication, each command's arrival (wall clock, µs).
    #[arg(long)]
    timeline: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Run name: the key space is convcao/<run>/….
    #[arg(long, default_value = "default")]
    run: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Operational area (1, 2 or 3) where UAVs spawn unless they ask for a pose.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=3))]
    area: u8,
    #[command(flatten)]
    image: ImageArgs,
    /// Longest wait for the live UAVs' commands before a step advances anyway, ms.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(10..=600_000))]
    step_timeout_ms: u64,
    /// UAVs to wait for before the first step.
    #[arg(long, default_value_t = 1)]
    expect_uavs: usize,
    /// Longest wait for them, ms.
    #[arg(long, default_value_t = 30_000)]
    start_timeout_ms: u64,
    #[arg(long)]
    max_steps: Option<u64>,
    /// Missed commands in a row after which a UAV leaves the lockstep until it commands in time again.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    silent_steps: u32,
    /// With no live agent, wait this long for one, then fail, ms.
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(100..=3_600_000))]
    empty_timeout_ms: u64,
    /// Do not publish ground truth.
    #[arg(long)]
    no_truth: bool,
    #[command(flatten)]
    net: NetArgs,
    /// Also write the summary JSON here.
    #[arg(long)]
    summary: Option<PathBuf>,
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let file: SimFile = args.file.load()?;
    let (run, t) = (&file.common.run, file.common.timeouts);
    let config = ServerConfig {
        run: RunName::new(&run.name)?,
        world: WorldConfig {
            seed: run.seed,
            area: run.area as usize - 1,
            shape: file.common.area.clone(),
            camera: file.camera,
            world: file.sim,
        },
        step_timeout: Duration::from_millis(t.commands_ms),
        expect_uavs: run.uavs as usize,
        start_timeout: Duration::from_millis(t.start_ms),
        max_steps: Some(run.steps),
        silent_steps: t.silent_steps,
        empty_timeout: Duration::from_millis(t.empty_ms),
        publish_truth: false,
        timeline: args.timeline.clone(),
        render_threads: convcao_sim_server::frames::default_threads(),
    };
    let net = convcao_process::net::NetConfig::client_of(&file.common.zenoh, convcao_process::security::Identity::Sim);
    serve_and_report(config, net.zenoh()?, args.summary.as_ref())
}

pub fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    let config = ServerConfig {
        run: RunName::new(&args.run)?,
        world: WorldConfig {
            seed: args.seed,
            area: args.area as usize - 1,
            shape: None,
            camera: args.image.spec()?,
            world: WorldSection::default(),
        },
        step_timeout: Duration::from_millis(args.step_timeout_ms),
        expect_uavs: args.expect_uavs,
        start_timeout: Duration::from_millis(args.start_timeout_ms),
        max_steps: args.max_steps,
        silent_steps: args.silent_steps,
        empty_timeout: Duration::from_millis(args.empty_timeout_ms),
        publish_truth: !args.no_truth,
        timeline: None,
        render_threads: convcao_sim_server::frames::default_threads(),
    };
    serve_and_report(config, args.net.config(convcao_process::security::Identity::Sim)?.zenoh()?, args.summary.as_ref())
}

/// Serves until the last step or a stop signal; prints the summary and writes it to `summary_path`.
fn serve_and_report(config: ServerConfig, zenoh: zenoh::Config, summary_path: Option<&PathBuf>) -> anyhow::Result<()> {
    let summary = runtime(2)?.block_on(async {
        let session = zenoh::open(zenoh).await.map_err(|e| anyhow::anyhow!("cannot open the Zenoh session: {e}"))?;
        let summary = serve_world(&session, config, convcao_process::net::shutdown_signal()).await;
        let _ = session.close().await;
        summary
    })?;
    let json = serde_json::to_string_pretty(&summary)?;
    println!("{json}");
    if let Some(path) = summary_path {
        std::fs::write(path, &json).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
