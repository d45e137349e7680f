//! An agent that is alive but silent (its liveliness token stands, its UAV is spawned, it never commands)
//! costs the command timeout for `timeouts.silent_steps` steps, then leaves the lockstep so the swarm steps at
//! full speed again; one command in time brings it back.

use convcao_process::net::publish;
use convcao_proto::keys::Role;
use convcao_proto::messages::{PoseCommand, SpawnRequest, UavState};
use convcao_proto::{MonitorPose, UavId, decode, encode};
use convcao_tests::TestSwarm;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_agent_leaves_the_lockstep_and_comes_back() {
    let mut swarm = TestSwarm::new("silent", |f| {
        f.run.uavs = 2;
        f.run.steps = 100_000; // ended by the test
        f.timeouts.detections_ms = 400;
        f.timeouts.delta_ms = 800;
        f.timeouts.commands_ms = 1200;
        f.timeouts.silent_steps = 3;
    })
    .await;
    swarm.start(2);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 5 && s.uavs.len() == 2).await;

    // The silent member: a token and a spawned UAV 5, and no command.
    let session = swarm.observer.session.clone();
    let silent = UavId(5);
    let _token = session.liveliness().declare_token(swarm.keys.alive(Role::Agent, 5)).await.unwrap();
    let spawn = SpawnRequest { uav: silent, slot: Some(5), start: None };
    publish(&session, swarm.keys.spawn(silent), encode(&spawn)).await.unwrap();
    let states = session.declare_subscriber(swarm.keys.state(silent)).await.unwrap();

    // It is waited for, then left out; the swarm steps on without it.
    let joined = swarm.wait_for(Duration::from_secs(30), |_| true).await.step;
    let after = swarm.wait_for(Duration::from_secs(60), |s| s.step >= joined + 15).await.step;
    let records = swarm.records();
    let waited: Vec<u64> =
        records.iter().filter(|r| r.members.contains(&silent) && r.missing.contains(&silent)).map(|r| r.step).collect();
    eprintln!("UAV 5 waited for at steps {waited:?}");
    assert!(!waited.is_empty(), "the silent UAV was never a member");
    assert!(waited.len() <= 4, "waited for {} steps, past timeouts.silent_steps = 3", waited.len());
    let last_wait = *waited.last().unwrap();
    let quick = records.iter().filter(|r| r.step > last_wait + 1 && r.step <= after).collect::<Vec<_>>();
    assert!(quick.len() >= 10, "steps after it left: {}", quick.len());
    assert!(quick.iter().all(|r| !r.members.contains(&silent) && r.members.len() == 2));
    let slow = quick.iter().map(|r| r.wait_ms).fold(0.0, f64::max);
    assert!(slow < 400.0, "a step without it still waited {slow:.0} ms");

    // One command for the current step brings it back into the lockstep.
    let state: UavState = loop {
        let sample = states.recv_async().await.unwrap();
        let s: UavState = decode(&sample.payload().to_bytes()).unwrap();
        if s.step > after {
            break s;
        }
    };
    let command =
        PoseCommand { uav: silent, step: state.step, target: MonitorPose::new(state.pose.x, state.pose.y, 0.0) };
    publish(&session, swarm.keys.command(silent), encode(&command)).await.unwrap();
    let back = swarm.wait_for(Duration::from_secs(30), |s| s.step > state.step + 5).await.step;
    swarm.procs.stop_all(Duration::from_secs(3));
    let records = swarm.records();
    let rejoined = records.iter().filter(|r| r.step > state.step && r.step <= back && r.members.contains(&silent));
    assert!(rejoined.count() >= 1, "UAV 5 did not come back after its command for step {}", state.step);
}
