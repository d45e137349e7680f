//! One step of the decentralised swarm in-process: the agents' exchange of footprints, reports and statuses in
//! the order the distributed agents make it, each agent through its own [`Peers`], each hearing only the UAVs
//! within its radio range.

use anyhow::Context;
use convcao_agent::peers::{CoordinationSection, Peers};
use convcao_coordinator::runlog::StepRecord;
use convcao_proto::messages::{DetectionReport, PeerFootprint, PeerStatus, StepContributions};

/// Every agent's own scoring, by UAV.
pub struct Exchange {
    coordination: CoordinationSection,
    peers: Vec<Peers>,
}

impl Exchange {
    pub fn new(coordination: CoordinationSection, peers: Vec<Peers>) -> Self {
        Self { coordination, peers }
    }

    /// Step k: from every member's report (sorted by UAV, one per agent in `peers`' order), each agent's
    /// Δ(k) message as it reads it; and `record` — the recorder's scoring of every report — gains each UAV's
    /// own Δ_i and m_i, whom it heard, and the Δ_i of the coordinator's scoring beside its own.
    pub fn step(
        &mut self,
        reports: &[DetectionReport],
        record: &mut StepRecord,
    ) -> anyhow::Result<Vec<StepContributions>> {
        let footprints: Vec<PeerFootprint> = reports.iter().map(Peers::footprint).collect();
        let hears = |a: &PeerFootprint, b: &PeerFootprint| {
            self.coordination.in_range((&a.pose, a.altitude), (&b.pose, b.altitude))
        };
        let mut statuses: Vec<PeerStatus> = Vec::with_capacity(reports.len());
        for (own, peers) in reports.iter().zip(self.peers.iter_mut()) {
            let me = Peers::footprint(own);
            let audible: Vec<PeerFootprint> = footprints.iter().filter(|f| hears(&me, f)).copied().collect();
            let wanted = peers.to_hear(own, &audible);
            let heard: Vec<DetectionReport> =
                reports.iter().filter(|r| wanted.binary_search(&r.uav).is_ok()).cloned().collect();
            statuses.push(peers.score(own, &heard).with_context(|| format!("{} scoring its step", own.uav))?);
        }
        let mut messages = Vec::with_capacity(statuses.len());
        for (own, report) in statuses.iter().zip(&footprints) {
            let audible: Vec<PeerStatus> =
                statuses.iter().zip(&footprints).filter(|(_, f)| hears(report, f)).map(|(s, _)| s.clone()).collect();
            messages.push(Peers::contributions(own, &audible));
        }
        if let Some(u) = record.uavs.iter().find(|u| statuses.iter().all(|s| s.uav != u.uav)) {
            anyhow::bail!("{} was scored without a status", u.uav);
        }
        record.take_statuses(&statuses);
        Ok(messages)
    }
}
