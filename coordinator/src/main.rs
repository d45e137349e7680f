//! The coordinator process: membership, J(k), every Δ_i(k), the run log (see `service`).

use clap::Parser;
use convcao_coordinator::ContributionConfig;
use convcao_coordinator::service::{self, CoordinatorConfig};
use convcao_proto::config::{self, Common};
use convcao_proto::keys::RunName;
use convcao_proto::net::NetConfig;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "coordinator",
    version,
    about = "ConvCAO coordinator: scores the swarm's unique detections (J) and \
    publishes every UAV's counterfactual contribution Δ_i, logging each step (JSON lines) before publishing it; a \
    restarted coordinator continues from its log"
)]
struct Cli {
    /// The run's TOML file ([run], [zenoh], [timeouts], [coordinator] are read; other sections belong to other
    /// processes)
    #[arg(long)]
    config: Option<PathBuf>,
    /// The run log (JSON lines); an existing log is continued
    #[arg(long, default_value = "run.jsonl")]
    log: PathBuf,
    /// Router endpoint, overriding [zenoh] router (e.g. tcp/10.0.0.5:7447 to span hosts)
    #[arg(long)]
    router: Option<String>,
}

fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("coordinator: {e}");
            ExitCode::FAILURE
        }
    }
}

fn init_logging() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
}

/// The coordinator's view of the run's file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(default)]
struct CoordinatorFile {
    #[serde(flatten)]
    common: Common,
    coordinator: ContributionConfig,
}

fn run(cli: Cli) -> Result<(), String> {
    let file: CoordinatorFile = match &cli.config {
        Some(path) => config::load(path).map_err(|e| e.to_string())?,
        None => CoordinatorFile::default(),
    };
    let mut common = file.common;
    if let Some(r) = cli.router {
        common.zenoh.router = r;
    }
    common.validate().map_err(|e| e.to_string())?;
    let run = RunName::new(&common.run.name).map_err(|e| e.to_string())?;
    let config = CoordinatorConfig {
        run,
        steps: common.run.steps,
        detections_timeout: Duration::from_millis(common.timeouts.detections_ms),
        log: cli.log,
        contribution: file.coordinator,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let session = NetConfig::client_of(&common.zenoh).open().await.map_err(|e| e.to_string())?;
        let result =
            service::run(&session, config, convcao_proto::net::shutdown_signal()).await.map_err(|e| e.to_string());
        let _ = session.close().await;
        result
    })
}
