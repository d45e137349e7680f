//! The coordinator process: membership, J(k), every Δ_i(k), the run log. The step itself is
//! `convcao_coordinator::lockstep`; `service` connects it to the run.

use anyhow::Context;
use clap::Parser;
use convcao_coordinator::CoordinatorFile;
use convcao_coordinator::service::{self, CoordinatorConfig};
use convcao_process::security::Identity;
use convcao_process::{RunFileArgs, main_with, open_session, runtime};
use convcao_proto::keys::RunName;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "coordinator",
    version,
    about = "ConvCAO coordinator: scores the swarm's unique detections (J) and \
    publishes every UAV's counterfactual contribution Δ_i, logging each step (JSON lines, with its detections) \
    before publishing it; a restarted coordinator continues from its log. Reads [run], [zenoh], [timeouts] and \
    [coordinator] of the run's file."
)]
struct Cli {
    #[command(flatten)]
    file: RunFileArgs,
    /// The run log (JSON lines); an existing log is continued
    #[arg(long, default_value = "run.jsonl")]
    log: PathBuf,
    /// Record the decentralised swarm instead of coordinating it: score every step into the log, with each
    /// UAV's own Δ_i from its status, and publish nothing (the `recorder` certificate; the swarm flies on
    /// without it)
    #[arg(long)]
    record: bool,
}

fn main() -> ExitCode {
    main_with("coordinator", "info,zenoh=warn", || run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let file: CoordinatorFile = cli.file.load()?;
    let config = CoordinatorConfig {
        run: RunName::new(&file.common.run.name)?,
        steps: file.common.run.steps,
        detections_timeout: Duration::from_millis(file.common.timeouts.detections_ms),
        log: cli.log,
        run_id: file.common.run.id.clone(),
        log_sync: file.runlog,
        contribution: file.coordinator,
        record: cli.record.then(|| Duration::from_millis(file.common.timeouts.delta_ms)),
    };
    let identity = if cli.record { Identity::Recorder } else { Identity::Coordinator };
    runtime(1)?.block_on(async {
        let lost = Duration::from_millis(file.common.timeouts.router_lost_ms);
        let session = open_session(&file.common.zenoh, identity, lost).await?;
        let run = async {
            service::run(&session, config, convcao_process::net::shutdown_signal())
                .await
                .context("the coordinator stopped")
        };
        let result = convcao_process::while_linked(&session, &file.common.zenoh, lost, run).await;
        let _ = session.close().await;
        result
    })
}
