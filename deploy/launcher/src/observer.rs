//! The launcher's own Zenoh session: the run's router (every process connects to it), which also watches the
//! coordinator's Δ messages for progress (in the decentralised mode, the agents' statuses against the sim's
//! tick, [`StatusSteps`]) and, once asked ([`Observer::keep_frames`]), keeps each UAV's latest frame for the
//! final pictures.

use anyhow::Context;
use convcao_agent::peers::StatusSteps;
use convcao_process::config::ZenohSection;
use convcao_process::net::NetConfig;
use convcao_process::security::{Identity, MAX_AGENT_IDS};
use convcao_proto::keys::Keys;
use convcao_proto::messages::{PeerStatus, SensorFrame, StepContributions, Tick};
use convcao_proto::{Refusals, UavId, decode};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// A step as the coordinator published it.
#[derive(Debug, Clone)]
pub struct StepSeen {
    pub step: u64,
    pub j: f64,
    pub uavs: Vec<UavId>,
    pub at: Instant,
}

pub struct Observer {
    pub session: zenoh::Session,
    steps: mpsc::Receiver<StepSeen>,
    frames: Arc<Mutex<BTreeMap<UavId, SensorFrame>>>,
    keeping_frames: bool,
    /// Δ messages that did not decode (logged as they come): a coordinator of another version, or garbage.
    refusals: Arc<Mutex<Refusals>>,
    /// Kept for as long as the observer lives: dropping one undeclares it.
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Observer {
    /// Opens a router on `[zenoh] router`, linked to `[zenoh] mesh`, presenting `router`'s certificate (the
    /// launcher's, or a mesh router's); or, `None`, joins an existing one as the launcher's client.
    pub async fn open(
        z: &ZenohSection,
        keys: &Keys,
        router: Option<Identity>,
        keep_frames: bool,
    ) -> anyhow::Result<Self> {
        let net = match router {
            Some(identity) => NetConfig::router_of(z, keys, MAX_AGENT_IDS, identity),
            None => NetConfig::client_of(z, Identity::Launcher),
        };
        let session = net.open().await.with_context(|| format!("cannot open the run's router on {}", z.router))?;
        // Progress only: when the launcher falls behind, a dropped step shows as a jump of the bar.
        let (tx, steps) = mpsc::channel(4096);
        let tx_status = tx.clone();
        let refusals = Arc::new(Mutex::new(Refusals::default()));
        let counted = refusals.clone();
        let mut subscribers = Vec::new();
        subscribers.push(
            session
                .declare_subscriber(keys.contributions())
                .callback(move |s| {
                    // Untrusted like any message: what does not decode is not progress, and is counted.
                    let key = s.key_expr().as_str();
                    let decoded = counted.lock().expect("refusals").decode::<StepContributions>(
                        "contributions",
                        key,
                        &s.payload().to_bytes(),
                    );
                    if let Some(c) = decoded {
                        let uavs = c.contributions.iter().map(|c| c.uav).collect();
                        let _ = tx.try_send(StepSeen { step: c.step, j: c.score, uavs, at: Instant::now() });
                    }
                })
                .await
                .map_err(|e| anyhow::anyhow!("cannot subscribe to the Δ messages: {e}"))?,
        );
        let assembled = Arc::new(Mutex::new(StatusSteps::default()));
        for (key, what) in [(keys.tick(), "tick"), (keys.statuses_all(), "status")] {
            let (assembled, counted, tx) = (assembled.clone(), refusals.clone(), tx_status.clone());
            let subscriber = session
                .declare_subscriber(&key)
                .callback(move |s| {
                    let (key, bytes) = (s.key_expr().as_str(), s.payload().to_bytes());
                    let mut refusals = counted.lock().expect("refusals");
                    let mut steps = assembled.lock().expect("status steps");
                    let seen = if what == "tick" {
                        refusals.decode::<Tick>(what, key, &bytes).map(|t| steps.on_tick(&t)).unwrap_or_default()
                    } else {
                        refusals.decode::<PeerStatus>(what, key, &bytes).map(|s| steps.on_status(s)).unwrap_or_default()
                    };
                    for c in seen {
                        let uavs = c.contributions.iter().map(|c| c.uav).collect();
                        let _ = tx.try_send(StepSeen { step: c.step, j: c.score, uavs, at: Instant::now() });
                    }
                })
                .await
                .map_err(|e| anyhow::anyhow!("cannot subscribe to {key}: {e}"))?;
            subscribers.push(subscriber);
        }
        let mut observer =
            Self { session, steps, frames: Arc::default(), keeping_frames: false, refusals, subscribers };
        if keep_frames {
            observer.keep_frames(keys).await?;
        }
        Ok(observer)
    }

    /// From now on, keeps each UAV's latest frame. Every frame is half a megabyte: the launcher asks only near
    /// the end of a run, so that the router does not copy every frame of every step to it.
    pub async fn keep_frames(&mut self, keys: &Keys) -> anyhow::Result<()> {
        if self.keeping_frames {
            return Ok(());
        }
        let store = self.frames.clone();
        let subscriber = self
            .session
            .declare_subscriber(keys.frames_all())
            .callback(move |s| {
                if let Ok(f) = decode::<SensorFrame>(&s.payload().to_bytes()) {
                    store.lock().expect("frame store").insert(f.uav, f);
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("cannot subscribe to the frames: {e}"))?;
        self.subscribers.push(subscriber);
        self.keeping_frames = true;
        Ok(())
    }

    /// The next step published, waiting at most `timeout`.
    pub async fn next_step(&mut self, timeout: Duration) -> Option<StepSeen> {
        tokio::time::timeout(timeout, self.steps.recv()).await.ok().flatten()
    }

    /// The Δ messages refused so far, by reason.
    pub fn refused(&self) -> Refusals {
        self.refusals.lock().expect("refusals").clone()
    }

    /// Each UAV's latest frame.
    pub fn last_frames(&self) -> BTreeMap<UavId, SensorFrame> {
        self.frames.lock().expect("frame store").clone()
    }
}
