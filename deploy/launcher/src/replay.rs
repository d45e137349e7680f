//! `swarm replay DIR`: a finished run's J and Δ recomputed from its own log and checked bit for bit.

use anyhow::{Context, bail};
use convcao_coordinator::replay::{ReplayReport, replay};
use convcao_coordinator::runlog::RunLog;
use std::path::Path;

/// Replays `dir/run.jsonl` with the `[coordinator]` section of `dir/swarm.toml`.
pub fn replay_dir(dir: &Path) -> anyhow::Result<ReplayReport> {
    let file = convcao_run_file::SwarmFile::load(&dir.join("swarm.toml"))
        .with_context(|| format!("{} is not a run directory (its swarm.toml)", dir.display()))?;
    let log = dir.join("run.jsonl");
    if !log.is_file() {
        bail!("{} has no run log (run.jsonl)", dir.display());
    }
    let records = RunLog::read(&log)?;
    if records.is_empty() {
        bail!("{} holds no step", log.display());
    }
    if records.iter().any(|r| r.uavs.iter().any(|u| u.found.len() != u.detections)) {
        bail!(
            "{} does not record every detection (written by an older coordinator): it cannot be replayed",
            log.display()
        );
    }
    Ok(replay(&records, &file.coordinator)?)
}
