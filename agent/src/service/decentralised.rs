//! The decentralised step on Zenoh: after its report y_i(k), the agent
//! 1. publishes its footprint and waits for those of the step's members (the sim's tick names them; a member
//!    whose liveliness went is not waited for);
//! 2. asks the neighbours [`Peers::to_hear`] names for their reports of step k, one query each on their own
//!    `uav/<id>/detections` (each agent answers for its own last reports), so what it receives grows with its
//!    neighbours, not with the swarm;
//! 3. scores its own m_i(k) and Δ_i(k) ([`Peers::score`]), publishes its status and waits for the members';
//! 4. hands the node the statuses as a coordinator's Δ(k) ([`Peers::contributions`]).
//!
//! Everything waits until one deadline (`timeouts.delta_ms` after its report); whoever did not come by then is
//! done without and named in the step's log line. Messages are untrusted: each is decoded, checked against the
//! key it came on and its step, and counted by reason when refused.

use super::{Event, Listening, Shell, Waited};
use crate::AgentFile;
use crate::heard::Heard;
use crate::peers::{CoordinationSection, Peers};
use convcao_process::net::publish;
use convcao_process::{Inbox, InboxSender, forward_liveliness, forward_samples};
use convcao_proto::keys::{Keys, Role};
use convcao_proto::messages::{DetectionReport, PeerFootprint, PeerStatus, SensorFrame, StepCameras, Tick};
use convcao_proto::{Refusals, UavId, encode};
use convcao_score::claims;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use zenoh::Wait;

/// This agent's last reports, encoded, for its neighbours' queries: the step being scored and the one before
/// (a slow neighbour may still ask for it).
const REPORTS_KEPT: usize = 2;

type Store = Arc<Mutex<VecDeque<(u64, Vec<u8>)>>>;

pub(super) struct Decentralised {
    peers: Peers,
    heard: Heard,
    coordination: CoordinationSection,
    reports: Store,
    last_step: Option<u64>,
}

impl Decentralised {
    pub(super) fn new(uav: UavId, file: &AgentFile) -> Self {
        Self {
            peers: Peers::new(uav, file.coordinator, file.coordination.neighbours),
            heard: Heard::new(uav),
            coordination: file.coordination,
            reports: Arc::default(),
            last_step: None,
        }
    }

    /// Subscribes to the tick, every footprint and status and the agents' liveliness, and answers queries for
    /// its own reports. The handles live as long as the returned vector.
    pub(super) async fn listen(
        &mut self,
        session: &zenoh::Session,
        keys: &Keys,
        inbox: &InboxSender<Event>,
    ) -> anyhow::Result<Listening> {
        let own = keys.detections(self.peers.uav());
        let store = self.reports.clone();
        let reply_key = own.clone();
        let queryable = session
            .declare_queryable(&own)
            .callback(move |query| {
                let step = query.parameters().get("step").and_then(|s| s.parse::<u64>().ok());
                let found = step.and_then(|k| {
                    let kept = store.lock().expect("report store");
                    kept.iter().find(|(s, _)| *s == k).map(|(_, bytes)| bytes.clone())
                });
                // Nothing kept for that step: no reply, and the query ends (the asker counts it unheard).
                if let Some(bytes) = found
                    && let Err(e) = query.reply(&reply_key, bytes).wait()
                {
                    tracing::warn!("cannot answer a neighbour's query: {e}");
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("cannot answer queries on {own}: {e}"))?;
        let subscribers = vec![
            forward_samples(session, keys.tick(), inbox, Event::Tick).await?,
            forward_samples(session, keys.cameras(), inbox, Event::Cameras).await?,
            forward_samples(session, keys.footprints_all(), inbox, Event::Footprint).await?,
            forward_samples(session, keys.statuses_all(), inbox, Event::Status).await?,
            forward_liveliness(session, keys.alive_all(Role::Agent), inbox, Event::Alive).await?,
        ];
        Ok(Listening { _subscribers: subscribers, _queryable: Some(queryable) })
    }

    /// Keeps its report of `step` for the neighbours' queries; a step at or before the last one is a restarted
    /// simulator's: the history starts afresh.
    pub(super) fn keep_report(&mut self, report: &DetectionReport, encoded: &[u8], step: u64) {
        if self.last_step.is_some_and(|s| step <= s) {
            self.peers.restart();
        }
        self.last_step = Some(step);
        self.heard.open(step);
        let mut kept = self.reports.lock().expect("report store");
        kept.retain(|(s, _)| *s < report.step);
        kept.push_back((report.step, encoded.to_vec()));
        while kept.len() > REPORTS_KEPT {
            kept.pop_front();
        }
    }

    /// A message of the decentralised mode from the inbox, decoded and kept, or refused and counted.
    pub(super) fn on_event(&mut self, event: Event, refusals: &mut Refusals, inbox: &Inbox<Event>, keys: &Keys) {
        inbox.drain_drops(refusals);
        let sender = |key: &str| keys.uav_of(key).ok();
        let outcome = match event {
            Event::Tick(key, bytes) => match refusals.decode::<Tick>("tick", &key, &bytes) {
                Some(t) => self.heard.on_tick(&t).map_err(|e| ("tick", key, e)),
                None => Ok(()),
            },
            Event::Cameras(key, bytes) => match refusals.decode::<StepCameras>("cameras", &key, &bytes) {
                Some(c) => self.heard.on_cameras(&c).map_err(|e| ("cameras", key, e)),
                None => Ok(()),
            },
            Event::Footprint(key, bytes) => {
                match (refusals.decode::<PeerFootprint>("footprint", &key, &bytes), sender(&key)) {
                    (Some(f), Some(from)) => self.heard.on_footprint(from, f).map_err(|e| ("footprint", key, e)),
                    (Some(_), None) => Err(("footprint", key, crate::heard::Unheard::UavMismatch)),
                    (None, _) => Ok(()),
                }
            }
            Event::Status(key, bytes) => match (refusals.decode::<PeerStatus>("status", &key, &bytes), sender(&key)) {
                (Some(s), Some(from)) => self.heard.on_status(from, s).map_err(|e| ("status", key, e)),
                (Some(_), None) => Err(("status", key, crate::heard::Unheard::UavMismatch)),
                (None, _) => Ok(()),
            },
            Event::Alive(key, up) => {
                if let Ok((Role::Agent, id)) = keys.parse_alive(&key) {
                    self.heard.on_liveliness(UavId(id), up);
                }
                Ok(())
            }
            Event::Frame(..) | Event::Contributions(..) => Ok(()),
        };
        if let Err((what, key, why)) = outcome {
            refusals.refuse(what, &key, why.reason());
        }
    }

    /// Steps 1–4 of the module's list for `own`, the report just published.
    pub(super) async fn exchange(
        &mut self,
        shell: &mut Shell,
        session: &zenoh::Session,
        inbox: &mut Inbox<Event>,
        stop: &mut (impl std::future::Future<Output = ()> + Unpin),
        own: &DetectionReport,
        deadline: tokio::time::Instant,
    ) -> anyhow::Result<Waited> {
        let started = Instant::now();
        let step = own.step;
        let z = |e: zenoh::Error| anyhow::anyhow!("cannot publish: {e}");
        let footprint = Peers::footprint(own);
        publish(session, shell.keys.footprint(own.uav), encode(&footprint)).await.map_err(z)?;

        // 1. The members' footprints.
        if let Some(w) = self.wait(shell, inbox, stop, deadline, |h| h.missing_footprints(step)).await {
            return Ok(w);
        }
        let mut unheard = self.heard.missing_footprints(step).unwrap_or_default();

        // 2. The neighbours' reports.
        let audible = self.heard.footprints(step, &footprint, &self.coordination);
        let wanted = self.peers.to_hear(own, &audible);
        let (reports, missing) = match self.ask_reports(shell, session, inbox, stop, (&wanted, step), deadline).await {
            Ok(heard) => heard,
            Err(w) => return Ok(w),
        };
        unheard.extend(missing);

        // 3. Its own Δ_i, and the members' statuses.
        let status = self.peers.score(own, &reports)?;
        publish(session, shell.keys.status(own.uav), encode(&status)).await.map_err(z)?;
        if let Some(w) = self.wait(shell, inbox, stop, deadline, |h| h.missing_statuses(step)).await {
            return Ok(w);
        }
        unheard.extend(self.heard.missing_statuses(step).unwrap_or_default());
        unheard.sort();
        unheard.dedup();

        // 4. Δ(k) as the node reads it.
        let statuses = self.heard.statuses(step, &footprint, &self.coordination);
        let contributions = Peers::contributions(&status, &statuses);
        if !shell.node.on_contributions(&contributions) {
            anyhow::bail!("the node refused its own Δ({step}): a bug in the decentralised mode");
        }
        Ok(Waited::Delta(started.elapsed().as_secs_f64() * 1e3, unheard))
    }

    /// Takes the inbox's messages until `missing` says nobody is missing (`Some(empty)`), the deadline passes
    /// (`None`: go on with what came), the next frame comes or the agent is stopped (`Some(why)`).
    async fn wait(
        &mut self,
        shell: &mut Shell,
        inbox: &mut Inbox<Event>,
        stop: &mut (impl std::future::Future<Output = ()> + Unpin),
        deadline: tokio::time::Instant,
        missing: impl Fn(&Heard) -> Option<Vec<UavId>>,
    ) -> Option<Waited> {
        loop {
            if missing(&self.heard).is_some_and(|m| m.is_empty()) {
                return None;
            }
            tokio::select! {
                _ = &mut *stop => return Some(Waited::Stop),
                _ = tokio::time::sleep_until(deadline) => return None,
                event = inbox.recv() => match event.inspect(|e| shell.received += e.coordination_bytes()) {
                    None => return Some(Waited::Stop),
                    Some(Event::Frame(key, bytes)) => {
                        if let Some(f) = shell.decode::<SensorFrame>(inbox, &key, &bytes)
                            && shell.node.accepts(&f)
                        {
                            return Some(Waited::Overtaken(f));
                        }
                    }
                    Some(other) => self.on_event(other, shell.node.refusals_mut(), inbox, &shell.keys),
                },
            }
        }
    }

    /// The reports of step `step` of the UAVs `wanted`, asked for all at once and taken until `deadline`, and
    /// the UAVs whose report did not come (or was refused: another UAV's, another step's, undecodable). While it
    /// waits the inbox is served: a neighbour whose liveliness goes is not waited for (a query routed to a dead
    /// host is not always closed before its timeout); a newer frame or a stop ends the wait (`Err`).
    async fn ask_reports(
        &mut self,
        shell: &mut Shell,
        session: &zenoh::Session,
        inbox: &mut Inbox<Event>,
        stop: &mut (impl std::future::Future<Output = ()> + Unpin),
        (wanted, step): (&[UavId], u64),
        deadline: tokio::time::Instant,
    ) -> Result<(Vec<DetectionReport>, Vec<UavId>), Waited> {
        let timeout = deadline.saturating_duration_since(tokio::time::Instant::now());
        let mut asked = Vec::with_capacity(wanted.len());
        for &uav in wanted {
            let key = shell.keys.detections(uav);
            match session.get(format!("{key}?step={step}")).timeout(timeout).await {
                Ok(replies) => asked.push((uav, key, replies)),
                Err(e) => tracing::warn!(%uav, "cannot ask for its report: {e}"),
            }
        }
        let (mut reports, mut missing) = (Vec::new(), Vec::new());
        for (uav, key, replies) in asked {
            let mut got = None;
            while !self.heard.is_gone(uav) {
                tokio::select! {
                    _ = &mut *stop => return Err(Waited::Stop),
                    reply = replies.recv_async() => {
                        let Ok(reply) = reply else { break }; // every reply came, or the timeout
                        let Ok(sample) = reply.result() else { continue };
                        let bytes = sample.payload().to_bytes();
                        shell.received += bytes.len() as u64;
                        let refusals = shell.node.refusals_mut();
                        if sample.key_expr().as_str() != key {
                            refusals.refuse("report", sample.key_expr().as_str(), "wrong_key");
                            continue;
                        }
                        // The first reply its camera can have made is the neighbour's report (a second session
                        // with its certificate may answer too).
                        match refusals.decode::<DetectionReport>("report", &key, &bytes) {
                            Some(r) if r.uav == uav && r.step == step && got.is_none() => {
                                match claims::check_report(&r, self.heard.camera(step, uav)) {
                                    Ok(()) => got = Some(r),
                                    Err(why) => refusals.refuse("report", &key, why.reason()),
                                }
                            }
                            Some(_) if got.is_some() => {}
                            Some(_) => refusals.refuse("report", &key, "uav_or_step_mismatch"),
                            None => {}
                        }
                    }
                    event = inbox.recv() => match event.inspect(|e| shell.received += e.coordination_bytes()) {
                        None => return Err(Waited::Stop),
                        Some(Event::Frame(k, bytes)) => {
                            if let Some(f) = shell.decode::<SensorFrame>(inbox, &k, &bytes)
                                && shell.node.accepts(&f)
                            {
                                return Err(Waited::Overtaken(f));
                            }
                        }
                        Some(other) => self.on_event(other, shell.node.refusals_mut(), inbox, &shell.keys),
                    },
                }
            }
            match got {
                Some(r) => reports.push(r),
                None => missing.push(uav),
            }
        }
        Ok((reports, missing))
    }
}
