//! `convcao-view live`: a read-only member of a running swarm that logs it to Rerun. It authenticates as the
//! run's `viewer` (its own certificate), and the router lets it subscribe and nothing else: to Δ(k) and the
//! detection reports, a few kB a step. No member waits for it, its inbox is bounded (what does not fit is
//! dropped and counted), and it runs at a lower priority than the swarm's processes.
//!
//! Each step is logged when its Δ(k) arrives, with the reports of that step: poses, 3-D detections, the unique
//! objects (grouped by the coordinator's own code), J, Δ_i and s_i. Every `--frames-every` steps it renders each
//! UAV's view itself ([`crate::world`]) and draws the detector's boxes on it, with the model the agents run.
//!
//! (Frames sent to the viewer over the router, a first version, cost the swarm its determinism: a viewer that
//! read its megabytes of previews slowly made the router drop every agent's liveliness for a step, about one
//! run in four on a saturated 2-core host. Reports and Δ are all a viewer needs.)

use crate::replay::camera_of;
use crate::scene::{self, TIMELINE};
use crate::sink::{self, SinkArgs};
use crate::world::{ViewArgs, Views};
use anyhow::Context;
use convcao_agent::peers::StatusSteps;
use convcao_process::net::NetConfig;
use convcao_process::security::Identity;
use convcao_proto::keys::{Keys, RunName};
use convcao_proto::messages::{DetectionReport, PeerStatus, StepContributions, Tick};
use convcao_proto::{Refusals, UavId};
use convcao_run_file::SwarmFile;
use convcao_score::{Scene, UavDetections};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::sync::mpsc;
use tracing::{info, warn};

#[derive(clap::Args, Debug)]
pub struct LiveArgs {
    /// The run's file (the launcher's DIR/swarm.toml)
    #[arg(long)]
    pub config: PathBuf,
    #[command(flatten)]
    pub sink: SinkArgs,
    #[command(flatten)]
    pub views: ViewArgs,
    /// Stop when no step has come for this long, seconds
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub idle_s: u64,
    /// Allow a plain tcp/ router (no TLS, no access control); without it a tcp/ router is refused
    #[arg(long)]
    pub insecure: bool,
}

enum Message {
    Contributions(Vec<u8>),
    Report(String, Vec<u8>),
    /// The decentralised mode's, from which the step's Δ message is assembled ([`StatusSteps`]).
    Tick(Vec<u8>),
    Status(String, Vec<u8>),
}

/// Steps of reports kept while their Δ has not come.
const PENDING_STEPS: usize = 4;

/// How much lower than the swarm's processes the observer runs: on a machine it shares with them, it takes
/// only the CPU they leave (a saturated 2-core host once lost every agent's liveliness for a step while the
/// observer ran at the same priority).
const NICENESS: i32 = 10;

pub fn live(args: &LiveArgs) -> anyhow::Result<()> {
    // SAFETY: nice only changes this process's scheduling priority; its -1 return on failure is harmless here.
    if unsafe { libc::nice(NICENESS) } == -1 {
        warn!("cannot lower the viewer's priority: it competes with the swarm for the CPU");
    }
    let file = SwarmFile::load(&args.config)?;
    file.validate().context("invalid run file")?;
    convcao_process::require_secured(&file.zenoh, args.insecure)?;
    let rec = sink::open(&file.run.id, file.run.uavs, &args.sink)?;
    let area = file
        .common()
        .operational_area()
        .unwrap_or_else(|| convcao_proto::paper_areas()[file.run.area as usize - 1].clone());
    scene::log_city(&rec, &convcao_sim_server::city::City::generate(file.run.seed), &area)?;
    let keys = Keys::new(&RunName::new(&file.run.name)?);
    let dropped = Arc::new(AtomicU64::new(0));
    let outcome = convcao_process::runtime(1)?.block_on(async {
        let session = NetConfig::client_of(&file.common().zenoh, Identity::Viewer)
            .open()
            .await
            .with_context(|| format!("cannot reach the run's router at {}", file.zenoh.router))?;
        let (tx, mut rx) = mpsc::channel::<Message>(256);
        let subscribe = |session: &zenoh::Session, key: String, wrap: fn(String, Vec<u8>) -> Message| {
            let (tx, dropped) = (tx.clone(), dropped.clone());
            let session = session.clone();
            async move {
                session
                    .declare_subscriber(key.clone())
                    .callback(move |s| {
                        let message = wrap(s.key_expr().to_string(), s.payload().to_bytes().into_owned());
                        if tx.try_send(message).is_err() {
                            dropped.fetch_add(1, Ordering::Relaxed);
                        }
                    })
                    .await
                    .map_err(|e| anyhow::anyhow!("cannot subscribe to {key}: {e}"))
            }
        };
        let _subscribers = [
            subscribe(&session, keys.contributions(), |_, b| Message::Contributions(b)).await?,
            subscribe(&session, keys.detections_all(), Message::Report).await?,
            subscribe(&session, keys.tick(), |_, b| Message::Tick(b)).await?,
            subscribe(&session, keys.statuses_all(), Message::Status).await?,
        ];
        let mut assembled = StatusSteps::default();
        drop(tx);
        let stop = convcao_process::net::shutdown_signal();
        tokio::pin!(stop);
        let mut view = LiveView::default();
        let mut done = false;
        let mut frames = Views::new(&file, &args.views)?;
        loop {
            let message = tokio::select! {
                _ = &mut stop => break,
                m = tokio::time::timeout(Duration::from_secs(args.idle_s), rx.recv()) => match m {
                    Ok(Some(m)) => m,
                    Ok(None) => break,
                    Err(_) => {
                        warn!(idle_s = args.idle_s, "no message for a while: the viewer stops");
                        break;
                    }
                },
            };
            let steps: Vec<StepContributions> = match message {
                Message::Report(key, bytes) => {
                    if let Some(r) = view.refusals.decode::<DetectionReport>("detections", &key, &bytes) {
                        view.on_report(&keys, &key, r);
                    }
                    continue;
                }
                Message::Contributions(bytes) => view
                    .refusals
                    .decode::<StepContributions>("contributions", "contributions", &bytes)
                    .into_iter()
                    .collect(),
                Message::Tick(bytes) => match view.refusals.decode::<Tick>("tick", &keys.tick(), &bytes) {
                    Some(t) => assembled.on_tick(&t),
                    None => continue,
                },
                Message::Status(key, bytes) => match view.refusals.decode::<PeerStatus>("status", &key, &bytes) {
                    Some(st) if keys.uav_of(&key).is_ok_and(|u| u == st.uav) => assembled.on_status(st),
                    Some(_) => {
                        view.refusals.refuse("status", &key, "uav_mismatch");
                        continue;
                    }
                    None => continue,
                },
            };
            for c in steps {
                let reports = view.log_step(&rec, &file, &c)?;
                let last = c.step + 1 >= file.run.steps;
                frames.log(&rec, c.step, last, reports.values().map(|r| (r.uav, r.pose, r.altitude)))?;
                if last {
                    info!(step = c.step, "the run's last step is logged");
                    done = true;
                }
            }
            if done {
                break;
            }
        }
        let _ = session.close().await;
        anyhow::Ok(view)
    });
    let view = outcome?;
    rec.flush_blocking().context("cannot finish the recording")?;
    eprintln!(
        "convcao-view: {} steps logged; {} messages dropped by a full inbox; refused: {:?}",
        view.steps,
        dropped.load(Ordering::Relaxed),
        view.refusals.counts
    );
    Ok(())
}

/// What the observer has seen so far.
#[derive(Default)]
struct LiveView {
    /// Reports by step, for the steps whose Δ has not come yet.
    pending: BTreeMap<u64, BTreeMap<UavId, DetectionReport>>,
    members: BTreeSet<UavId>,
    steps: u64,
    refusals: Refusals,
}

impl LiveView {
    /// A report that came on `key`: kept for its step's Δ, unless it names another UAV than its key or its step
    /// already holds a report of every UAV a run may have.
    fn on_report(&mut self, keys: &Keys, key: &str, r: DetectionReport) {
        if !keys.uav_of(key).is_ok_and(|u| u == r.uav) {
            self.refusals.refuse("detections", key, "uav_mismatch");
            return;
        }
        let step = self.pending.entry(r.step).or_default();
        if step.len() >= convcao_proto::messages::MAX_UAVS && !step.contains_key(&r.uav) {
            self.refusals.refuse("detections", key, "too_many_uavs");
            return;
        }
        step.insert(r.uav, r);
        while self.pending.len() > PENDING_STEPS {
            self.pending.pop_first();
        }
    }

    /// Logs step `c.step`; returns its reports.
    fn log_step(
        &mut self,
        rec: &rerun::RecordingStream,
        file: &SwarmFile,
        c: &StepContributions,
    ) -> anyhow::Result<BTreeMap<UavId, DetectionReport>> {
        rec.set_time_sequence(TIMELINE, c.step as i64);
        let reports = self.pending.remove(&c.step).unwrap_or_default();
        self.pending.retain(|&s, _| s > c.step);
        let mut scored = Vec::new();
        for u in &c.contributions {
            let report = reports.get(&u.uav);
            let altitude = report.map_or(convcao_sim_server::world::altitude_of_slot(u.uav.0), |r| r.altitude);
            let camera = camera_of(file, u.pose, altitude);
            scene::log_camera(rec, u.uav, &camera.pose(), &camera.k)?;
            if let Some(r) = report {
                scene::log_detections(rec, u.uav, &r.detections)?;
                scored.push(UavDetections { uav: u.uav, detections: &r.detections });
            }
        }
        let scene = Scene::new(&scored, &file.coordinator.score).ok();
        let objects = scene.as_ref().map(|s| s.objects()).unwrap_or_default();
        scene::log_objects(rec, &objects)?;
        let own: BTreeMap<UavId, f64> =
            scene.map(|s| s.report().own_scores.iter().copied().collect()).unwrap_or_default();
        let scores: Vec<(UavId, Option<f64>, f64)> =
            c.contributions.iter().map(|u| (u.uav, u.delta, own.get(&u.uav).copied().unwrap_or(0.0))).collect();
        scene::log_scores(rec, c.score, objects.len(), &scores)?;
        let members: BTreeSet<UavId> = c.contributions.iter().map(|u| u.uav).collect();
        let ids = |s: Vec<&UavId>| s.iter().map(|u| u.0.to_string()).collect::<Vec<_>>().join(", ");
        let joined: Vec<&UavId> = members.difference(&self.members).collect();
        let left: Vec<&UavId> = self.members.difference(&members).collect();
        if !joined.is_empty() {
            scene::log_event(rec, &format!("step {}: UAV {} joined ({} members)", c.step, ids(joined), members.len()))?;
        }
        if !left.is_empty() {
            scene::log_event(rec, &format!("step {}: UAV {} left ({} members)", c.step, ids(left), members.len()))?;
        }
        self.members = members;
        self.steps += 1;
        Ok(reports)
    }
}
