//! One run of the swarm in-process: the simulator's lockstep, one agent node per UAV and the coordinator's
//! lockstep, each the very code the distributed processes run, driven in the order the lockstep imposes on
//! them over Zenoh — so that for the same seed the J sequence is the distributed run's, bit for bit.
//!
//! Per step: the simulator's tick opens the step; each agent takes its frame and reports; the coordinator
//! scores the step and hands out Δ; each agent (or the centralised search of the semi-exhaustive baseline)
//! decides, and the simulator takes the commands and advances.

use crate::Policy;
use crate::decentralised::Exchange;
use crate::semi_exhaustive;
use anyhow::{Context, bail};
use convcao_agent::detect::{BoxDetection, Detector, DetectorError, OnnxDetector};
use convcao_agent::peers::{CoordinationMode, Peers};
use convcao_agent::{AgentNode, FrameOutcome};
use convcao_coordinator::lockstep::Lockstep as Coordinator;
use convcao_coordinator::runlog::StepRecord;
use convcao_proto::UavId;
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::SpawnRequest;
use convcao_run_file::SwarmFile;
use convcao_sim_server::lockstep::{Lockstep as Sim, WorldConfig};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

/// One ONNX Runtime session shared by the agents of a run: they take turns, as they would on one core.
#[derive(Clone)]
pub struct SharedDetector(Rc<RefCell<OnnxDetector>>);

impl SharedDetector {
    pub fn load(file: &SwarmFile) -> anyhow::Result<Self> {
        let detector = OnnxDetector::load(&file.detector).context("cannot load the detector")?;
        Ok(Self(Rc::new(RefCell::new(detector))))
    }
}

impl Detector for SharedDetector {
    fn detect(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<BoxDetection>, DetectorError> {
        self.0.borrow_mut().detect(rgb, width, height)
    }
}

/// Flies the run described by `file` (its seed, area, UAVs and steps) with `policy`; returns the
/// coordinator's record of every step, as `run.jsonl` would hold it. (For [`Policy::ConvCaoPaper`], `file`
/// holds the paper's sections.)
pub fn fly(file: &SwarmFile, policy: Policy, detector: &SharedDetector) -> anyhow::Result<Vec<StepRecord>> {
    file.validate().context("invalid run file")?;
    let run = &file.run;
    let keys = Keys::new(&RunName::new(&run.name)?);
    let world = WorldConfig {
        seed: run.seed,
        area: run.area as usize - 1,
        shape: file.area.clone(),
        camera: file.camera,
        world: file.sim,
    };
    let mut sim = Sim::new(world, keys.clone());
    let run_id = if run.id.is_empty() { format!("{}-seed-{}", run.name, run.seed) } else { run.id.clone() };
    let mut coordinator = Coordinator::new(keys.clone(), run.steps, file.coordinator, &[]).with_run_id(run_id);
    let agent_file = file.agent_view();
    let steering = policy.steering();
    let mut nodes = Vec::with_capacity(run.uavs as usize);
    for id in 0..run.uavs {
        let uav = UavId(id);
        nodes.push(AgentNode::new(uav, &agent_file, detector.clone())?.with_steering(steering));
        // What an agent does when it starts: its liveliness token, then its spawn request.
        let alive = keys.alive(Role::Agent, id);
        sim.on_liveliness(&alive, true);
        coordinator.on_liveliness(&alive, true);
        sim.spawn(uav, SpawnRequest { uav, slot: None, start: None }, &keys.spawn(uav));
    }
    // The decentralised swarm: every agent scores its own share; the coordinator's lockstep is then the
    // recorder's, scoring every report for the run log's J.
    let decentralised =
        policy == Policy::ConvCaoDecentralised || file.coordination.mode == CoordinationMode::Decentralised;
    let mut exchange = decentralised.then(|| {
        let peers = (0..run.uavs).map(|id| Peers::new(UavId(id), file.coordinator, file.coordination.neighbours));
        Exchange::new(file.coordination, peers.collect())
    });
    let mut records = Vec::with_capacity(run.steps as usize);
    for _ in 0..run.steps {
        sim.apply_boundary();
        let live = sim.live();
        let objects = sim.world.traffic.objects();
        // The sim-server's order: the step's cameras (what every report is checked against), then the tick.
        coordinator.cameras(&sim.cameras());
        if coordinator.tick(&sim.tick(&live), Instant::now())?.is_some() {
            bail!("the coordinator scored a step before its reports (a bug of the in-process lockstep)");
        }
        let mut reports = Vec::with_capacity(nodes.len());
        for node in nodes.iter_mut() {
            let uav = node.uav();
            let frame = sim.frame_of(uav, &objects).context("a UAV of the run is not in the world")?;
            match node.on_frame(&frame) {
                // A refused report is counted in the coordinator's refusals, as over Zenoh.
                FrameOutcome::Report(report) => {
                    if exchange.is_some() {
                        reports.push(report.clone());
                    }
                    coordinator.report(uav, report, &keys.detections(uav));
                }
                other => bail!("{uav} did not report its frame: {other:?}"),
            }
        }
        if !coordinator.ready() {
            bail!("step {}: the coordinator still waits for {:?}", coordinator.next_step(), coordinator.waiting());
        }
        let mut scored = coordinator.score(Instant::now())?.context("no step was open")?;
        match exchange.as_mut() {
            Some(exchange) => {
                let messages = exchange.step(&reports, &mut scored.record)?;
                for (node, message) in nodes.iter_mut().zip(&messages) {
                    node.on_contributions(message);
                }
            }
            None => nodes.iter_mut().for_each(|node| {
                node.on_contributions(&scored.message);
            }),
        }
        let commands = match policy {
            Policy::SemiExhaustive => semi_exhaustive::step(&mut nodes, &sim, &objects, file)?,
            _ => nodes.iter_mut().filter_map(|n| n.decide().map(|(command, _)| command)).collect(),
        };
        for command in commands {
            sim.command(command.uav, command, &keys.command(command.uav));
        }
        records.push(scored.record);
        sim.advance();
    }
    Ok(records)
}
