//! The decentralised swarm as real processes over Zenoh: a sim-server, a recorder and the agents, no
//! coordinator; each agent asks its neighbours for their reports and scores its own Δ_i.
//!
//! - Four UAVs over area #1, 40 steps, seed 0: the processes fly the in-process runner's decentralised swarm
//!   bit for bit (J(k), every UAV's own Δ_i(k), whom it heard), while a second session holding agent 1's
//!   certificate tries to speak for UAV 2 — its status, footprint and report on UAV 2's keys and an answer to
//!   queries for UAV 2's report are refused at the router; a status for UAV 2 on its own key is refused by every agent.
//! - SIGKILL one agent, then the recorder, mid-run: the others go on stepping each time, nothing is restarted.

use convcao_in_process::{Policy, SharedDetector, fly};
use convcao_process::net::{NetConfig, publish};
use convcao_process::security::Identity;
use convcao_proto::messages::{DetectionReport, PeerFootprint, PeerStatus};
use convcao_proto::{MonitorPose, UavId, decode, encode};
use convcao_run_file::SwarmFile;
use convcao_tests::TestSwarm;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const STEPS: u64 = 40;
/// What the forged messages claim, so that they can be told from the real ones.
const FORGED_MARGINAL: f64 = 12_345.0;
const FORGED_X: f64 = -77.0;

fn decentralised(f: &mut SwarmFile, steps: u64) {
    (f.run.uavs, f.run.steps, f.run.area, f.run.seed) = (4, steps, 1, 0);
    f.coordination.mode = convcao_agent::peers::CoordinationMode::Decentralised;
}

fn forged_status(uav: UavId, step: u64) -> PeerStatus {
    PeerStatus {
        uav,
        step,
        pose: MonitorPose::new(FORGED_X, 0.0, 0.0),
        marginal: FORGED_MARGINAL,
        own_score: 50.0,
        delta: Some(1e3),
        heard_score: 1e3,
        heard: vec![uav],
    }
}

/// A client of the run's router with `identity`'s certificate, once its link is up.
async fn member(swarm: &TestSwarm, identity: Identity) -> zenoh::Session {
    let session = NetConfig::client_of(&swarm.file.zenoh, identity).open().await.unwrap();
    let linked = Instant::now();
    while session.info().routers_zid().await.count() == 0 {
        assert!(linked.elapsed() < Duration::from_secs(10), "{identity:?}'s certificate got no link to the router");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    session
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_processes_fly_the_in_process_swarm_bit_for_bit_and_no_member_speaks_for_another() {
    let mut swarm = TestSwarm::new("dec-equal", |f| decentralised(f, STEPS)).await;
    let keys = swarm.keys.clone();
    // Everything that reaches the router on the agents' footprint and status keys, checked for the forgeries.
    let forged_seen = Arc::new(AtomicU64::new(0));
    let mut watch = Vec::new();
    for key in [keys.statuses_all(), keys.footprints_all(), keys.detections_all()] {
        let seen = forged_seen.clone();
        let two = [keys.status(UavId(2)), keys.footprint(UavId(2)), keys.detections(UavId(2))];
        watch.push(
            swarm
                .observer
                .session
                .declare_subscriber(&key)
                .callback(move |s| {
                    let bytes = s.payload().to_bytes();
                    let forged = decode::<PeerStatus>(&bytes).is_ok_and(|p| p.marginal == FORGED_MARGINAL)
                        || decode::<PeerFootprint>(&bytes).is_ok_and(|f| f.pose.x == FORGED_X)
                        || decode::<DetectionReport>(&bytes).is_ok_and(|r| r.pose.x == FORGED_X);
                    if forged && two.iter().any(|k| k == s.key_expr().as_str()) {
                        seen.fetch_add(1, Ordering::Relaxed);
                    }
                })
                .await
                .unwrap(),
        );
    }
    let attacker = member(&swarm, Identity::Agent(1)).await;
    let two = UavId(2);
    let forged_report = {
        let (key, found) = (keys.detections(two), Arc::new(AtomicU64::new(0)));
        let asked = found.clone();
        // Refused at the router: agent 1 may answer queries on its own report only.
        let queryable = attacker
            .declare_queryable(&key)
            .callback(move |q| {
                asked.fetch_add(1, Ordering::Relaxed);
                let _ = zenoh::Wait::wait(q.reply(q.key_expr().clone(), vec![0u8; 16]));
            })
            .await
            .unwrap();
        (queryable, found)
    };
    swarm.start_decentralised(4);
    let stop = Arc::new(AtomicBool::new(false));
    let (stopped, k) = (stop.clone(), keys.clone());
    let attack = tokio::spawn(async move {
        let mut rounds = 0u64;
        while !stopped.load(Ordering::Relaxed) {
            for step in 0..STEPS {
                let footprint = PeerFootprint {
                    uav: two,
                    step,
                    pose: MonitorPose::new(FORGED_X, 0.0, 0.0),
                    altitude: 20.0,
                    detections: None,
                };
                publish(&attacker, k.status(two), encode(&forged_status(two, step))).await.unwrap();
                let report =
                    DetectionReport { uav: two, step, pose: footprint.pose, altitude: 20.0, detections: vec![] };
                publish(&attacker, k.detections(two), encode(&report)).await.unwrap();
                publish(&attacker, k.footprint(two), encode(&footprint)).await.unwrap();
                // On its own key the router lets it through: the agents refuse a status that names another UAV.
                publish(&attacker, k.status(UavId(1)), encode(&forged_status(two, step))).await.unwrap();
            }
            rounds += 1;
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        rounds
    });
    swarm.wait_for(Duration::from_secs(240), |s| s.step == STEPS - 1).await;
    swarm.finish(Duration::from_secs(30));
    stop.store(true, Ordering::Relaxed);
    let rounds = attack.await.unwrap();
    assert!(rounds > 10, "the attack ran {rounds} rounds");

    // Nothing forged reached the router on UAV 2's keys; no query for UAV 2's report reached agent 1's answer.
    assert_eq!(forged_seen.load(Ordering::Relaxed), 0, "a forged status, footprint or report for UAV 2 got through");
    let asker = member(&swarm, Identity::Agent(3)).await;
    let replies = asker.get(format!("{}?step=0", keys.detections(two))).timeout(Duration::from_secs(2)).await.unwrap();
    let mut answered = 0;
    while let Ok(r) = replies.recv_async().await {
        answered += usize::from(r.result().is_ok());
    }
    assert_eq!((answered, forged_report.1.load(Ordering::Relaxed)), (0, 0), "agent 1 answered for UAV 2's report");
    let refused: u64 = (0..4)
        .filter_map(|id| swarm.agent_lines(id).last().cloned())
        .filter_map(|l| l["rejected"]["status:uav_mismatch"].as_u64())
        .sum();
    assert!(refused > 0, "the agents never refused the status that named another UAV");

    // The processes' run is the in-process runner's, bit for bit.
    let records = swarm.records();
    assert_eq!(records.len() as u64, STEPS);
    assert!(records.iter().all(|r| r.uavs.len() == 4 && r.uavs.iter().all(|u| u.heard.is_some())));
    let detector = SharedDetector::load(&swarm.file).expect("the detector");
    let in_process = fly(&swarm.file, Policy::ConvCaoDecentralised, &detector).unwrap();
    let j = |r: &[convcao_coordinator::runlog::StepRecord]| r.iter().map(|s| s.j.to_bits()).collect::<Vec<_>>();
    assert_eq!(j(&records), j(&in_process), "J(k)");
    let own = |r: &[convcao_coordinator::runlog::StepRecord]| {
        r.iter()
            .flat_map(|s| s.uavs.iter().map(|u| (u.uav, u.delta.map(f64::to_bits), u.heard.clone(), u.pose)))
            .collect::<Vec<_>>()
    };
    assert_eq!(own(&records), own(&in_process), "each UAV's Δ_i(k), whom it heard, x_i(k)");
    for id in 0..4 {
        assert!(swarm.agent_lines(id).iter().all(|l| l.get("unheard").is_none()), "agent {id} missed a member");
    }
    let replayed = convcao_launcher::replay::replay_dir(&swarm.dir).expect("the run replays");
    assert!(replayed.matched(), "{:?}", replayed.mismatches);
}

/// The steps seen until `count` more came, with the longest gap between two (from `since`).
async fn steps_for(
    swarm: &mut TestSwarm,
    count: usize,
    since: Instant,
) -> (Vec<convcao_launcher::observer::StepSeen>, f64) {
    let mut seen = Vec::new();
    let mut last = since;
    let mut longest: f64 = 0.0;
    while seen.len() < count {
        let s = swarm.wait_for(Duration::from_secs(30), |_| true).await;
        longest = longest.max((s.at - last).as_secs_f64());
        last = s.at;
        seen.push(s);
    }
    (seen, longest)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn killing_an_agent_or_the_recorder_does_not_stop_the_others() {
    let mut swarm = TestSwarm::new("dec-kill", |f| decentralised(f, 100_000)).await;
    swarm.start_decentralised(4);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 15 && s.uavs.len() == 4).await;
    let (_, before) = steps_for(&mut swarm, 10, Instant::now()).await;

    let killed = Instant::now();
    swarm.procs.kill("agent-2").unwrap();
    let (after_agent, agent_pause) = steps_for(&mut swarm, 15, killed).await;
    let three = vec![UavId(0), UavId(1), UavId(3)];
    assert_eq!(after_agent.last().unwrap().uavs, three, "the others fly on without agent 2");

    let killed = Instant::now();
    let recorded = swarm.records().last().map(|r| r.step).unwrap();
    swarm.procs.kill("recorder").unwrap();
    let (after_recorder, recorder_pause) = steps_for(&mut swarm, 15, killed).await;
    assert!(after_recorder.iter().all(|s| s.uavs == three));
    swarm.procs.stop_all(Duration::from_secs(3));
    eprintln!(
        "longest pause: {before:.2} s before, {agent_pause:.2} s after killing agent 2 ({} steps on), {recorder_pause:.2} \
         s after killing the recorder ({} steps on, from step {} to {})",
        after_agent.len(),
        after_recorder.len(),
        after_recorder[0].step,
        after_recorder.last().unwrap().step
    );
    // An agent waits for a member that left at most until its link lease ends (then it is not waited for).
    let bound = (swarm.file.zenoh.lease_ms + swarm.file.timeouts.delta_ms) as f64 / 1e3;
    assert!(agent_pause < bound, "a pause of {agent_pause:.2} s after agent 2 died (bound {bound} s)");
    assert!(recorder_pause < bound, "a pause of {recorder_pause:.2} s after the recorder died");
    let records = swarm.records();
    assert!(records.iter().any(|r| r.left.contains(&UavId(2))), "the log shows agent 2 leaving");
    let last_logged = records.last().unwrap().step;
    assert!(last_logged >= recorded && last_logged < after_recorder.last().unwrap().step, "the swarm flew unrecorded");
}
