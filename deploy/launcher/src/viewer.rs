//! `swarm view DIR`: a finished run's directory in Rerun, through the viewer process (`convcao-view replay`,
//! beside this executable), which starts Rerun's viewer or writes an `.rrd`.

use anyhow::Context;
use std::path::{Path, PathBuf};

/// What to do with the recording.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ViewOptions {
    /// Write the recording here instead of starting a viewer.
    pub save: Option<PathBuf>,
    /// Also show the simulator's ground truth.
    pub truth: bool,
}

/// Replays the run directory `dir` into Rerun and waits for the viewer process.
pub fn view_run(dir: &Path, options: &ViewOptions) -> anyhow::Result<()> {
    let exe = std::env::current_exe()?.with_file_name("convcao-view");
    let mut cmd = std::process::Command::new(&exe);
    cmd.arg("replay").arg(dir);
    match &options.save {
        Some(path) => cmd.arg("--save").arg(path),
        None => cmd.arg("--spawn"),
    };
    if options.truth {
        cmd.arg("--truth");
    }
    let status =
        cmd.status().with_context(|| format!("cannot start {} (cargo build --release --bins)", exe.display()))?;
    anyhow::ensure!(status.success(), "convcao-view failed ({status})");
    Ok(())
}
