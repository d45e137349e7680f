//! `swarm run`: the whole swarm as separate OS processes on this host — the launcher's router, the
//! sim-server, the coordinator and one agent per UAV — with a progress bar, a clean stop at the end or on
//! Ctrl-C, and the run directory filled with the logs, `summary.json` and the pictures.

use crate::observer::Observer;
use crate::outputs::summary::{Summary, summarise};
use crate::outputs::{html, phases, pictures};
use crate::process::{Binaries, Processes};
use anyhow::{Context, bail};
use convcao_agent::detect::{Detector, OnnxDetector};
use convcao_coordinator::runlog::{RunLog, StepRecord};
use convcao_process::security::Identity;
use convcao_proto::keys::{Keys, RunName};
use convcao_proto::{MonitorPose, UavId};
use convcao_run_file::SwarmFile;
use convcao_sim_server::city::City;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub struct LaunchOptions {
    pub file: SwarmFile,
    pub out: PathBuf,
    pub bins: Binaries,
    pub progress: bool,
    /// Make the run's certificates in `[zenoh] certs` first (a new CA for this run).
    pub issue_certs: bool,
    /// More agents to launch during the run.
    pub grow: Option<Grow>,
    /// Watch the run in Rerun.
    pub view: Option<View>,
}

/// Where the run's Rerun recording goes: a viewer started for it, an `.rrd` file, or both.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct View {
    pub spawn: bool,
    pub save: Option<PathBuf>,
    /// Also show the simulator's ground truth.
    pub truth: bool,
}

/// The swarm grows mid-run: `uavs` more agents (ids after the run's own) start once step `at_step` is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grow {
    pub uavs: u32,
    pub at_step: u64,
}

impl Grow {
    /// Refuses a growth the run cannot take: past its last step, or beyond the ids a run may have.
    pub fn check(&self, run: &convcao_process::config::RunSection) -> anyhow::Result<()> {
        if self.uavs == 0 {
            bail!("--add-uavs: 0 agents to add");
        }
        if self.at_step + 1 >= run.steps {
            bail!("--add-at-step {}: the run's last step is {}", self.at_step, run.steps.saturating_sub(1));
        }
        let total = run.uavs + self.uavs;
        if total > convcao_process::security::MAX_AGENT_IDS {
            bail!("--add-uavs {}: {total} UAVs in all, above {}", self.uavs, convcao_process::security::MAX_AGENT_IDS);
        }
        Ok(())
    }
}

/// Runs the swarm to its last step; returns its summary (also written to `out/summary.json`).
pub async fn launch(opts: LaunchOptions) -> anyhow::Result<Summary> {
    let LaunchOptions { mut file, out, bins, progress, issue_certs, mut grow, view } = opts;
    file.validate().context("invalid run file")?;
    let decentralised = file.coordination.mode == convcao_agent::peers::CoordinationMode::Decentralised;
    if let Some(g) = &grow {
        g.check(&file.run)?;
    }
    let all_uavs = file.run.uavs + grow.map_or(0, |g| g.uavs);
    if file.run.id.is_empty() {
        file.run.id = convcao_coordinator::service::fresh_run_id(&RunName::new(&file.run.name)?);
    }
    file.pin_area();
    raise_lease_for_one_machine(&mut file, all_uavs);
    if out.join("run.jsonl").exists() {
        bail!("{} already holds a run (run.jsonl): choose another --out, or remove it", out.display());
    }
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    if let (true, Some(dir)) = (issue_certs, &file.zenoh.certs) {
        // Certificates for the agents of the run; more agents need `swarm certs` for their ids.
        let identities = Identity::of_run(all_uavs);
        let issue = crate::certs::Issue::for_run(&file.run.name, &identities);
        crate::certs::issue(dir, &issue).context("cannot make the run's certificates")?;
    }
    let config_path = out.join("swarm.toml");
    std::fs::write(&config_path, file.to_toml()).with_context(|| format!("cannot write {}", config_path.display()))?;
    let keys = Keys::new(&RunName::new(&file.run.name)?);
    // The last frames are kept for the pictures; only the last few steps' are asked for (see `keep_frames`).
    const FRAMES_FROM_END: u64 = 3;
    let mut observer =
        Observer::open(&file.zenoh, &keys, Some(Identity::Launcher), file.run.steps <= FRAMES_FROM_END).await?;
    let mut procs = Processes::new(bins, &out, &config_path)
        .context("cannot prepare the run directory")?
        .insecure(!file.zenoh.secured());
    let start = |r: std::io::Result<()>, what: &str| r.with_context(|| format!("cannot start {what}"));
    if let Some(v) = &view {
        // First, so that it is subscribed before step 0.
        let mut sink: Vec<String> = Vec::new();
        if let Some(path) = &v.save {
            sink.extend(["--save".into(), path.display().to_string()]);
        }
        if v.spawn {
            sink.push("--spawn".into());
        }
        if v.truth {
            sink.push("--truth".into());
        }
        start(procs.start_viewer(&sink), "the viewer")?;
        wait_for_viewer(&observer.session, &keys).await?;
    }
    start(procs.start_sim(), "the sim-server")?;
    if decentralised {
        start(procs.start_recorder(), "the recorder")?;
    } else {
        start(procs.start_coordinator(), "the coordinator")?;
    }
    for id in 0..file.run.uavs {
        start(procs.start_agent(id), &format!("agent {id}"))?;
    }

    let steps = file.run.steps;
    let bar = if progress { ProgressBar::new(steps) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] [{bar:40}] {pos}/{len} steps  {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    bar.set_message(if decentralised {
        "starting the swarm (sim-server, recorder, agents)"
    } else {
        "starting the swarm (sim-server, coordinator, agents)"
    });
    let (mut first, mut last): (Option<Instant>, Option<Instant>) = (None, None);
    let mut last_progress = Instant::now();
    let stall = Duration::from_millis(file.timeouts.start_ms + 30_000);
    let ctrl_c = convcao_process::net::shutdown_signal();
    tokio::pin!(ctrl_c);
    // Agents of this launcher that failed, each with the last line of its log: the run may go on without them
    // (another host's agents can still join), but the user is told at once, and again if the run fails.
    let mut failed_agents: Vec<String> = Vec::new();
    let outcome: Result<(), String> = loop {
        tokio::select! {
            _ = &mut ctrl_c => break Err("interrupted (Ctrl-C or SIGTERM): the swarm was stopped".to_string()),
            seen = observer.next_step(Duration::from_millis(250)) => {
                if let Some(s) = seen {
                    first.get_or_insert(s.at);
                    last = Some(s.at);
                    last_progress = Instant::now();
                    bar.set_position(s.step + 1);
                    bar.set_message(format!("J = {:.2}  ({} UAVs)", s.j, s.uavs.len()));
                    if let Some(g) = grow.take_if(|g| s.step >= g.at_step) {
                        tracing::info!(step = s.step, more = g.uavs, "the swarm grows: launching more agents");
                        for id in file.run.uavs..file.run.uavs + g.uavs {
                            start(procs.start_agent(id), &format!("agent {id}"))?;
                        }
                    }
                    if s.step + FRAMES_FROM_END >= steps
                        && let Err(e) = observer.keep_frames(&keys).await
                    {
                        tracing::warn!("the final pictures will lack the views: {e}");
                    }
                    if s.step + 1 >= steps {
                        break Ok(());
                    }
                }
            }
        }
        for (name, status) in procs.ended_agents() {
            if !status.success() {
                let why = last_log_line(&out.join("logs").join(format!("{name}.log")));
                bar.suspend(|| tracing::warn!(agent = %name, %status, "an agent failed: {why}"));
                failed_agents.push(format!("{name} ({status}): {why}"));
            }
        }
        // The decentralised swarm flies on without its recorder: only the log of the steps after it is lost.
        if decentralised
            && let Some(status) = procs.exited("recorder")
            && !(status.success() && last_logged_step(&out) == Some(steps - 1))
        {
            let why = last_log_line(&out.join("logs").join("recorder.log"));
            bar.suspend(|| tracing::warn!(%status, "the recorder ended; the swarm flies on, unrecorded: {why}"));
        }
        let needed: &[&str] = if decentralised { &["sim-server"] } else { &["sim-server", "coordinator"] };
        let ended = needed.iter().find_map(|&n| procs.exited(n).map(|s| (n, s)));
        if let Some((name, status)) = ended {
            // The coordinator ends right after publishing the last step, which may still be on its way here.
            if status.success() && last_logged_step(&out) == Some(steps - 1) {
                break Ok(());
            }
            break Err(ended_early(status.success(), name, &out.join("logs").join(format!("{name}.log"))));
        }
        if last_progress.elapsed() > stall {
            break Err(format!(
                "no step in {} s; still running: {:?}; see the logs in {}",
                stall.as_secs(),
                procs.running(),
                out.join("logs").display()
            ));
        }
    };
    bar.finish_and_clear();
    let outcome = outcome.map_err(|e| with_failed_agents(e, &failed_agents));
    // The processes end by themselves after the last step; give them a moment, then stop the rest.
    if outcome.is_ok() {
        procs.wait_all(Duration::from_secs(10));
    }
    procs.stop_all(Duration::from_secs(3));
    let frames = observer.last_frames();
    let refused = observer.refused();
    if !refused.counts.is_empty() {
        // The swarm may have run well without the launcher: what it missed is its progress, its rate and views.
        tracing::warn!(
            counts = ?refused.counts,
            "the launcher could not decode the coordinator's Δ messages it names (a coordinator of another \
             version?): the progress, steps/s and final views miss those steps"
        );
    }
    let _ = observer.session.close().await;
    // Whatever ran is summarised and drawn, an interrupted or failed run included.
    let records = RunLog::read(&out.join("run.jsonl"))?;
    if records.is_empty() {
        outcome.map_err(anyhow::Error::msg)?;
        bail!("the coordinator logged no step; see the logs in {}", out.join("logs").display());
    }
    let steps_per_s = match (first, last) {
        (Some(a), Some(b)) if records.len() > 1 && b > a => (records.len() - 1) as f64 / (b - a).as_secs_f64(),
        _ => 0.0,
    };
    let render = crate::outputs::summary::read_render_times(&out.join("sim-summary.json"));
    let phases = phases::phases(
        &phases::read_sim_timeline(&out.join("sim-steps.jsonl")),
        &records,
        &phases::read_agent_timings(&out.join("agents")),
    );
    let summary = summarise(&records, &out.join("agents"), &file.run, steps_per_s, render, phases);
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(out.join("summary.json"), json + "\n").context("cannot write summary.json")?;
    draw_pictures(&file, &out, &records, &frames).context("cannot draw the run's pictures")?;
    write_report(&out, &summary, &records)?;
    outcome.map(|()| summary).map_err(|e| anyhow::anyhow!("{e}; what ran is summarised in {}", out.display()))
}

/// Secures the run unless `insecure`: a `tls/` router, and the certificates in `out/certs` (to be made by the
/// launcher: returns `true`) unless the file names its own. A `tcp/` router without `insecure` is refused.
pub fn secure(file: &mut SwarmFile, insecure: bool, out: &Path) -> anyhow::Result<bool> {
    if insecure {
        if let Some(rest) = file.zenoh.router.strip_prefix("tls/") {
            file.zenoh.router = format!("tcp/{rest}");
        }
        file.zenoh.certs = None;
        let router = &file.zenoh.router;
        eprintln!(
            "swarm: WARNING: --insecure: no TLS and no access control on {router}; any program that reaches it can \
             fly the UAVs and end the run"
        );
        return Ok(false);
    }
    if !file.zenoh.secured() {
        let router = &file.zenoh.router;
        bail!(
            "the router {router} is not secured: use a tls/ endpoint (the launcher makes the certificates), or pass \
             --insecure to run without TLS and access control"
        );
    }
    if file.zenoh.certs.is_some() {
        return Ok(false);
    }
    file.zenoh.certs = Some(std::path::absolute(out)?.join("certs"));
    Ok(true)
}

/// The run's rate against the ideal, or why there is none: the launcher times the steps it sees, and one that
/// saw fewer than two (it could not decode the coordinator's messages, say) has nothing to time.
pub fn rate_phrase(steps_per_s: f64, ideal_steps_per_s: f64, cores: usize) -> String {
    if steps_per_s <= 0.0 {
        return "steps/s not measured (the launcher saw fewer than two steps)".into();
    }
    format!(
        "{steps_per_s:.1} steps/s ({:.0} % of the {ideal_steps_per_s:.1} that rendering and detection alone would \
         allow on {cores} cores)",
        100.0 * steps_per_s / ideal_steps_per_s.max(1e-9)
    )
}

/// Every process of `swarm run` shares this machine's cores. With many agents, the router's and the other
/// processes' link tasks can go unscheduled for longer than a 1 s lease while the agents detect: 64 agents on
/// 2 cores with the default 1 s lease lost every session at once twice in 40 steps (each process saw all the
/// others leave, then join again a step later), with 3 s none did. The lease is raised to 50 ms per UAV when
/// it is shorter, and the run's file says so.
pub fn raise_lease_for_one_machine(file: &mut SwarmFile, uavs: u32) {
    let floor = 50 * u64::from(uavs);
    if file.zenoh.lease_ms < floor {
        tracing::info!(
            from = file.zenoh.lease_ms,
            to = floor,
            "a lease of 50 ms per UAV: they share this machine's cores"
        );
        file.zenoh.lease_ms = floor.min(60_000);
    }
}

/// `report.html` in the run directory, from what the run left there.
pub fn write_report(out: &Path, summary: &Summary, records: &[StepRecord]) -> anyhow::Result<()> {
    let path = out.join("report.html");
    std::fs::write(&path, html::page(out, summary, records)).with_context(|| format!("cannot write {}", path.display()))
}

/// `report.html` again for a finished run's directory (its `summary.json` and `run.jsonl`).
pub fn rewrite_report(out: &Path) -> anyhow::Result<PathBuf> {
    let path = out.join("summary.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let summary: Summary = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a run summary (written by this version of swarm run?)", path.display()))?;
    let records = RunLog::read(&out.join("run.jsonl"))?;
    write_report(out, &summary, &records)?;
    Ok(out.join("report.html"))
}

/// The last step in the run log, if any.
fn last_logged_step(out: &Path) -> Option<u64> {
    RunLog::read(&out.join("run.jsonl")).ok()?.last().map(|r| r.step)
}

/// The last non-empty line of a process's log ("(empty log)" when there is none).
fn last_log_line(log: &Path) -> String {
    std::fs::read_to_string(log)
        .ok()
        .and_then(|t| t.lines().rev().find(|l| !l.trim().is_empty()).map(str::to_owned))
        .unwrap_or_else(|| "(empty log)".to_owned())
}

/// A failed run's message, with the agents that failed before it (at most five named).
fn with_failed_agents(message: String, failed: &[String]) -> String {
    if failed.is_empty() {
        return message;
    }
    let mut listed: Vec<&str> = failed.iter().take(5).map(String::as_str).collect();
    let more = format!("… and {} more", failed.len().saturating_sub(5));
    if failed.len() > 5 {
        listed.push(&more);
    }
    format!("{message}\n{} agent(s) of this launcher failed before that:\n  {}", failed.len(), listed.join("\n  "))
}

/// A process the run cannot go on without ended before the last step.
fn ended_early(success: bool, name: &str, log: &Path) -> String {
    let how = if success { "ended early" } else { "failed" };
    let tail: String = std::fs::read_to_string(log)
        .map(|t| t.lines().rev().take(5).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n"))
        .unwrap_or_default();
    format!("the {name} {how} before the last step; the end of {}:\n{tail}", log.display())
}

fn draw_pictures(
    file: &SwarmFile,
    out: &Path,
    records: &[StepRecord],
    frames: &BTreeMap<UavId, convcao_proto::messages::SensorFrame>,
) -> anyhow::Result<()> {
    pictures::j_picture(records)?.save_png(&out.join("j.png"))?;
    let mut tracks: BTreeMap<UavId, Vec<MonitorPose>> = BTreeMap::new();
    for r in records {
        for u in &r.uavs {
            tracks.entry(u.uav).or_default().push(u.pose);
        }
    }
    let finals = frames
        .iter()
        .map(|(uav, f)| {
            let pose = MonitorPose::new(f.camera.position.x, f.camera.position.y, f.camera.yaw);
            (*uav, pictures::camera_at(file.camera, pose, f.camera.position.z))
        })
        .collect();
    let area_index = file.run.area as usize - 1;
    let city = City::generate(file.run.seed);
    let area = &file.common().operational_area().unwrap_or_else(|| convcao_proto::paper_areas()[area_index].clone());
    pictures::trajectories(&city, area, area_index, &tracks, &finals)?.save_png(&out.join("trajectories.png"))?;
    // Each UAV's last view with what its detector sees in it, as the agents ran it.
    std::fs::create_dir_all(out.join("views"))?;
    let mut detector = OnnxDetector::load(&file.detector)?;
    for (uav, f) in frames {
        let (w, h) = (f.intrinsics.width, f.intrinsics.height);
        let boxes = pictures::labelled(&detector.detect(&f.rgb, w, h)?);
        convcao_plot::overlay::detections(&f.rgb, w, h, &boxes, 2)?
            .save_png(&out.join(format!("views/uav-{}.png", uav.0)))?;
    }
    Ok(())
}

/// Waits until the viewer has subscribed, so that it sees step 0 however long it takes to start (it loads the city
/// first): a probe publisher on the key it subscribes to last (the statuses) matches once its subscriber exists.
async fn wait_for_viewer(session: &zenoh::Session, keys: &Keys) -> anyhow::Result<()> {
    const WAIT: std::time::Duration = std::time::Duration::from_secs(60);
    let probe = session
        .declare_publisher(keys.status(convcao_proto::UavId(0)))
        .await
        .map_err(|e| anyhow::anyhow!("cannot watch for the viewer: {e}"))?;
    let since = std::time::Instant::now();
    loop {
        let matching =
            probe.matching_status().await.map_err(|e| anyhow::anyhow!("cannot watch for the viewer: {e}"))?;
        if matching.matching() {
            return Ok(());
        }
        if since.elapsed() > WAIT {
            bail!("the viewer did not subscribe within {} s (its log is in logs/)", WAIT.as_secs());
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_is_given_against_the_ideal_or_said_to_be_missing() {
        assert_eq!(
            rate_phrase(22.4, 31.2, 2),
            "22.4 steps/s (72 % of the 31.2 that rendering and detection alone would allow on 2 cores)"
        );
        assert_eq!(rate_phrase(0.0, 31.2, 2), "steps/s not measured (the launcher saw fewer than two steps)");
    }

    #[test]
    fn an_unsecured_router_is_refused_without_insecure_and_insecure_drops_tls() {
        let out = Path::new("/tmp/convcao-secure-test");
        let mut f = SwarmFile::default();
        assert!(secure(&mut f, false, out).unwrap(), "the launcher makes the certificates");
        assert_eq!(f.zenoh.certs.as_deref(), Some(out.join("certs").as_path()));
        let mut f = SwarmFile::default();
        f.zenoh.router = "tcp/127.0.0.1:7447".into();
        assert!(secure(&mut f, false, out).unwrap_err().to_string().contains("--insecure"));
        let mut f = SwarmFile::default();
        assert!(!secure(&mut f, true, out).unwrap());
        assert_eq!((f.zenoh.router.as_str(), f.zenoh.certs.is_none()), ("tcp/127.0.0.1:7447", true));
    }

    #[test]
    fn a_large_swarm_on_one_machine_gets_a_longer_lease_and_a_small_one_keeps_its_own() {
        let lease = |uavs, lease_ms| {
            let mut f = SwarmFile::default();
            (f.run.uavs, f.zenoh.lease_ms) = (uavs, lease_ms);
            raise_lease_for_one_machine(&mut f, uavs);
            f.zenoh.lease_ms
        };
        assert_eq!(lease(4, 1000), 1000);
        assert_eq!(lease(16, 1000), 1000);
        assert_eq!(lease(64, 1000), 3200);
        assert_eq!(lease(64, 5000), 5000, "a longer lease of the file's own is kept");
        assert_eq!(lease(256, 1000), 12_800);
    }

    #[test]
    fn a_growth_the_run_cannot_take_is_refused_with_the_option_named() {
        let mut run = SwarmFile::default().run;
        (run.uavs, run.steps) = (64, 60);
        assert!(Grow { uavs: 16, at_step: 20 }.check(&run).is_ok());
        let refused = |g: Grow| g.check(&run).unwrap_err().to_string();
        assert!(refused(Grow { uavs: 0, at_step: 20 }).starts_with("--add-uavs"));
        assert!(refused(Grow { uavs: 16, at_step: 59 }).contains("last step is 59"));
        assert!(refused(Grow { uavs: 200, at_step: 20 }).contains("264 UAVs in all"));
    }
}
