//! Where a recording goes: an `.rrd` file, a viewer this process starts, a viewer already running, or a file
//! and a viewer at once.

use anyhow::{Context, bail};
use rerun::RecordingStream;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone, Default)]
pub struct SinkArgs {
    /// Write the recording to this .rrd file (open it later with `rerun FILE`)
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Start a Rerun viewer and stream to it: the `rerun` executable on PATH, from
    /// `pip install rerun-sdk==0.36.3` (deploy/scripts/setup-rerun.sh puts it in target/rerun-sdk/bin)
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a viewer already running at this URL, e.g. rerun+http://127.0.0.1:9876/proxy
    #[arg(long, conflicts_with = "spawn")]
    pub connect: Option<String>,
}

/// A recording stream named after the run, to every sink asked for, laid out for `uavs` UAVs.
pub fn open(run_id: &str, uavs: u32, args: &SinkArgs) -> anyhow::Result<RecordingStream> {
    let builder = rerun::RecordingStreamBuilder::new("convcao-swarm")
        .recording_id(run_id.to_string())
        .with_blueprint(crate::layout::blueprint(uavs));
    let viewer = if args.spawn {
        let port = rerun::spawn(&spawn_options())
            .context("cannot start the Rerun viewer (is `rerun` on PATH? deploy/scripts/setup-rerun.sh)")?
            .port;
        Some(format!("rerun+http://127.0.0.1:{port}/proxy"))
    } else {
        args.connect.clone()
    };
    Ok(match (&args.save, viewer) {
        (None, None) => bail!("nowhere to send the recording: give --save FILE, --spawn or --connect URL"),
        (Some(path), None) => builder.save(path).with_context(|| format!("cannot write {}", path.display()))?,
        (None, Some(url)) => builder.connect_grpc_opts(url.clone()).with_context(|| format!("cannot reach {url}"))?,
        (Some(path), Some(url)) => {
            let uri = url.parse().with_context(|| format!("{url} is not a Rerun viewer URL"))?;
            let file = rerun::sink::FileSink::new(path).with_context(|| format!("cannot write {}", path.display()))?;
            builder.set_sinks((rerun::sink::GrpcSink::new(uri), file))?
        }
    })
}

/// The viewer of this checkout when deploy/scripts/setup-rerun.sh fetched one (`target/rerun-sdk`, beside
/// the profile directory this binary is in), else `rerun` on PATH.
fn spawn_options() -> rerun::SpawnOptions {
    let mut opts = rerun::SpawnOptions::default();
    let sdk = std::env::current_exe().ok().and_then(|exe| Some(exe.parent()?.parent()?.join("rerun-sdk")));
    if let Some(sdk) = sdk.filter(|d| d.join("bin/rerun").is_file()) {
        opts.executable_path = Some(sdk.join("bin/rerun").display().to_string());
        let path = format!("{}:{}", sdk.display(), sdk.join("rerun_sdk").display());
        opts.extra_env.push(("PYTHONPATH".into(), path));
    }
    opts
}
