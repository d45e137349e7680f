//! `agent run`: one UAV of the swarm on Zenoh. Per step k it takes its sensor frame, detects and localises,
//! publishes its detections with its pose, waits for its Δ_i(k), runs Algorithm 2 within its constraints and
//! commands its next pose. It holds its pose when its Δ is late, waits (re-asking for its UAV) while the
//! sim-server is away, starts its history afresh when the sim-server restarts, and drops and counts every
//! message it cannot trust.

use clap::Args;
use convcao_agent::detect::localise::{LocaliseConfig, localise};
use convcao_agent::detect::{Detector, DetectorConfig, OnnxDetector};
use convcao_agent::{Cao, CaoParams, ConstraintConfig, Constraints, ObstacleMap};
use convcao_proto::config::{self, Common, field_error};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{
    Detection, DetectionReport, MAX_DETECTIONS, PoseCommand, SensorFrame, SpawnRequest, StepContributions,
};
use convcao_proto::net::NetConfig;
use convcao_proto::{Message, MonitorPose, Point3, Refusals, UavId, camera, encode};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tracing::{info, warn};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// This agent's UAV id (0..=65534); a restarted agent with the same id takes its UAV back
    #[arg(long)]
    id: u32,
    /// The run's TOML file ([run], [zenoh], [timeouts], [algorithm], [constraints], [detector], [localise])
    #[arg(long)]
    config: Option<PathBuf>,
    /// Per-step log of this agent (JSON lines), appended
    #[arg(long)]
    log: Option<PathBuf>,
    /// Router endpoint, overriding [zenoh] router
    #[arg(long)]
    router: Option<String>,
}

/// The agent's view of the run's file.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub struct AgentFile {
    #[serde(flatten)]
    pub common: Common,
    pub algorithm: CaoParams,
    pub constraints: ConstraintConfig,
    pub detector: DetectorConfig,
    pub localise: LocaliseConfig,
}

/// One line of the agent's log.
#[derive(Debug, Serialize)]
struct StepLine {
    uav: UavId,
    step: u64,
    pose: MonitorPose,
    detections: usize,
    detect_ms: f64,
    /// From publishing the detections to receiving Δ(k), milliseconds; `None` when Δ did not come.
    delta_latency_ms: Option<f64>,
    delta: Option<f64>,
    held: bool,
    target: MonitorPose,
    rejected: BTreeMap<String, u64>,
}

enum Event {
    Frame(Vec<u8>),
    Contributions(Vec<u8>),
}

pub fn run(args: &RunArgs) -> Result<(), String> {
    let mut file: AgentFile = match &args.config {
        Some(path) => config::load(path).map_err(|e| e.to_string())?,
        None => AgentFile::default(),
    };
    if let Some(r) = &args.router {
        file.common.zenoh.router = r.clone();
    }
    file.common.validate().map_err(|e| e.to_string())?;
    file.algorithm.validate().map_err(|e| e.to_string())?;
    file.detector.validate().map_err(|e| e.to_string())?;
    if args.id > 0xFFFE {
        return Err(field_error("--id", format!("{} is outside 0..=65534", args.id)).to_string());
    }
    let detector = OnnxDetector::load(&file.detector).map_err(|e| e.to_string())?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let session = NetConfig::client_of(&file.common.zenoh).open().await.map_err(|e| e.to_string())?;
        let result = Agent::new(UavId(args.id), &file, detector, args.log.clone())?.fly(&session).await;
        let _ = session.close().await;
        result
    })
}

struct Agent {
    uav: UavId,
    keys: Keys,
    steps: u64,
    seed: u64,
    params: CaoParams,
    area: convcao_proto::OperationalArea,
    constraint_config: ConstraintConfig,
    localise_config: LocaliseConfig,
    delta_timeout: Duration,
    respawn_after: Duration,
    detector: OnnxDetector,
    cao: Cao,
    obstacles: ObstacleMap,
    others: Vec<MonitorPose>,
    last_step: Option<u64>,
    rejected: Refusals,
    log: Option<std::fs::File>,
}

/// The agent's own random stream: the run's seed mixed with its id.
fn agent_seed(run_seed: u64, uav: UavId) -> u64 {
    run_seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(uav.0 as u64 + 1)
}

impl Agent {
    fn new(uav: UavId, file: &AgentFile, detector: OnnxDetector, log: Option<PathBuf>) -> Result<Self, String> {
        let run = RunName::new(&file.common.run.name).map_err(|e| e.to_string())?;
        let log = match log {
            Some(p) => Some(
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&p)
                    .map_err(|e| format!("{}: {e}", p.display()))?,
            ),
            None => None,
        };
        let seed = agent_seed(file.common.run.seed, uav);
        let t = file.common.timeouts;
        Ok(Self {
            uav,
            keys: Keys::new(&run),
            steps: file.common.run.steps,
            seed,
            params: file.algorithm,
            area: convcao_sim::city::operational_areas()[file.common.run.area as usize - 1].clone(),
            constraint_config: file.constraints,
            localise_config: file.localise,
            delta_timeout: Duration::from_millis(t.delta_ms),
            // Re-asking is harmless (the sim-server keeps an existing UAV), so a restarted server gets its
            // swarm back within about two seconds.
            respawn_after: Duration::from_secs(2),
            detector,
            cao: Cao::new(file.algorithm, seed).map_err(|e| e.to_string())?,
            obstacles: ObstacleMap::new(),
            others: Vec::new(),
            last_step: None,
            rejected: Refusals::default(),
            log,
        })
    }

    fn reject(&mut self, what: &str, reason: &str) {
        self.rejected.refuse(what, &self.keys.frame(self.uav), reason);
    }

    fn decoded<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<M> {
        self.rejected.decode(what, key, bytes)
    }

    async fn fly(mut self, session: &zenoh::Session) -> Result<(), String> {
        let z = |e: zenoh::Error| e.to_string();
        let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
        let forward = |make: fn(Vec<u8>) -> Event| {
            let tx = tx.clone();
            move |s: zenoh::sample::Sample| {
                let _ = tx.send(make(s.payload().to_bytes().into_owned()));
            }
        };
        let _frames =
            session.declare_subscriber(self.keys.frame(self.uav)).callback(forward(Event::Frame)).await.map_err(z)?;
        let _deltas = session
            .declare_subscriber(self.keys.contributions())
            .callback(forward(Event::Contributions))
            .await
            .map_err(z)?;
        let _token = session.liveliness().declare_token(self.keys.alive(Role::Agent, self.uav.0)).await.map_err(z)?;
        let spawn = encode(&SpawnRequest { uav: self.uav, slot: None, start: None });
        convcao_proto::net::publish(session, self.keys.spawn(self.uav), spawn.clone()).await.map_err(z)?;
        info!(uav = %self.uav, "asked for its UAV");
        let stop = convcao_proto::net::shutdown_signal();
        tokio::pin!(stop);
        let mut last_frame = Instant::now();
        let mut pending: Option<SensorFrame> = None;
        loop {
            let frame = match pending.take() {
                Some(f) => f,
                None => tokio::select! {
                    _ = &mut stop => return Ok(()),
                    _ = tokio::time::sleep(Duration::from_secs(1)) => {
                        if self.last_step.is_none() || last_frame.elapsed() > self.respawn_after {
                            // No sim-server yet, or it went away: ask again (a restarted server needs it).
                            convcao_proto::net::publish(session, self.keys.spawn(self.uav), spawn.clone()).await.map_err(z)?;
                        }
                        continue;
                    }
                    event = rx.recv() => match event {
                        None => return Ok(()),
                        Some(Event::Contributions(_)) => continue, // for a step this agent is not in
                        Some(Event::Frame(bytes)) => match self.frame(&bytes) {
                            Some(f) => f,
                            None => continue,
                        },
                    },
                },
            };
            last_frame = Instant::now();
            if frame.step >= self.steps {
                info!(uav = %self.uav, step = frame.step, "the run is over");
                return Ok(());
            }
            if self.last_step.is_some_and(|s| frame.step <= s) {
                warn!(uav = %self.uav, step = frame.step, "the sim-server restarted: starting afresh");
                self.cao = Cao::new(self.params, self.seed).map_err(|e| e.to_string())?;
                self.obstacles = ObstacleMap::new();
            }
            self.last_step = Some(frame.step);
            let pose = MonitorPose::new(frame.camera.position.x, frame.camera.position.y, frame.camera.yaw);
            let t = Instant::now();
            let detections = match self.sense(&frame) {
                Ok(d) => d,
                Err(e) => {
                    // A failed inference costs this step's detections, not the agent.
                    warn!(uav = %self.uav, step = frame.step, "detection failed: {e}");
                    self.rejected.refuse("detector", "-", "error");
                    Vec::new()
                }
            };
            let detect_ms = t.elapsed().as_secs_f64() * 1e3;
            let report = DetectionReport {
                uav: self.uav,
                step: frame.step,
                pose,
                altitude: frame.camera.position.z,
                detections,
            };
            let n_detections = report.detections.len();
            convcao_proto::net::publish(session, self.keys.detections(self.uav), encode(&report)).await.map_err(z)?;
            let published = Instant::now();
            // Wait for Δ(k); a newer frame means the sim moved on without us.
            let deadline = tokio::time::Instant::now() + self.delta_timeout;
            let mut delta: Option<(Option<f64>, f64)> = None;
            while delta.is_none() {
                tokio::select! {
                    _ = &mut stop => return Ok(()),
                    _ = tokio::time::sleep_until(deadline) => break,
                    event = rx.recv() => match event {
                        None => return Ok(()),
                        Some(Event::Frame(bytes)) => {
                            if let Some(f) = self.frame(&bytes) {
                                pending = Some(f);
                                break;
                            }
                        }
                        Some(Event::Contributions(bytes)) => {
                            let Some(c) = self.decoded::<StepContributions>("contributions", &self.keys.contributions(), &bytes) else { continue };
                            if c.step != frame.step {
                                continue;
                            }
                            let Some(mine) = c.contributions.iter().find(|c| c.uav == self.uav) else { continue };
                            self.others = c.contributions.iter().filter(|o| o.uav != self.uav).map(|o| o.pose).collect();
                            delta = Some((mine.delta, published.elapsed().as_secs_f64() * 1e3));
                        }
                    },
                }
            }
            if pending.is_some() {
                self.write_log(frame.step, pose, n_detections, detect_ms, None, pose, true);
                continue; // too late to command step k
            }
            let (target, held) = match delta {
                Some((d, _)) => {
                    self.cao.observe(pose, d);
                    let constraints = Constraints {
                        config: self.constraint_config,
                        area: &self.area,
                        obstacles: &self.obstacles,
                        altitude_m: frame.camera.position.z,
                        others: &self.others,
                    };
                    let decision = self.cao.decide(pose, &constraints);
                    (decision.target, decision.held)
                }
                None => {
                    warn!(uav = %self.uav, step = frame.step, "no Δ before the timeout: holding position");
                    (pose, true)
                }
            };
            let command = PoseCommand { uav: self.uav, step: frame.step, target };
            convcao_proto::net::publish(session, self.keys.command(self.uav), encode(&command)).await.map_err(z)?;
            let (d, latency) = delta.map_or((None, None), |(d, l)| (d, Some(l)));
            self.write_log(frame.step, pose, n_detections, detect_ms, latency.map(|l| (l, d)), target, held);
        }
    }

    /// A frame for this UAV, or `None` (counted) when it cannot be trusted.
    fn frame(&mut self, bytes: &[u8]) -> Option<SensorFrame> {
        let f = self.decoded::<SensorFrame>("frame", &self.keys.frame(self.uav), bytes)?;
        if f.uav != self.uav {
            self.reject("frame", "uav_mismatch");
            return None;
        }
        if self.last_step == Some(f.step) {
            self.reject("frame", "repeated_step");
            return None;
        }
        Some(f)
    }

    /// Detections of the frame with their world points, and what its depth shows of the obstacles.
    fn sense(&mut self, frame: &SensorFrame) -> Result<Vec<Detection>, String> {
        let k = &frame.intrinsics;
        let boxes = self.detector.detect(&frame.rgb, k.width, k.height).map_err(|e| e.to_string())?;
        let mut detections = localise(&boxes, &frame.depth, k, &frame.camera, &self.localise_config);
        detections.truncate(MAX_DETECTIONS);
        // Every 4th pixel of every 4th row is enough to know where the buildings are.
        let points =
            (0..k.height).step_by(4).flat_map(|v| (0..k.width).step_by(4).map(move |u| (u, v))).filter_map(|(u, v)| {
                let d = frame.depth[(v * k.width + u) as usize];
                (d > 0.0 && d < 60.0)
                    .then(|| camera::unproject(&frame.camera, k, u as f64 + 0.5, v as f64 + 0.5, d as f64))
            });
        self.obstacles.insert(points.collect::<Vec<Point3>>());
        Ok(detections)
    }

    #[allow(clippy::too_many_arguments)]
    fn write_log(
        &mut self,
        step: u64,
        pose: MonitorPose,
        detections: usize,
        detect_ms: f64,
        delta: Option<(f64, Option<f64>)>,
        target: MonitorPose,
        held: bool,
    ) {
        let Some(file) = &mut self.log else { return };
        let line = StepLine {
            uav: self.uav,
            step,
            pose,
            detections,
            detect_ms,
            delta_latency_ms: delta.map(|d| d.0),
            delta: delta.and_then(|d| d.1),
            held,
            target,
            rejected: self.rejected.counts.clone(),
        };
        let text = serde_json::to_string(&line).expect("log lines serialise") + "\n";
        if let Err(e) = file.write_all(text.as_bytes()) {
            warn!("agent log: {e}");
        }
    }
}
