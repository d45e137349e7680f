//! SIGKILL one agent mid-run: the coordinator drops it within 2 s, the others keep stepping without waiting
//! past the timeout, the log shows the change; the same id restarted rejoins within 3 s and steps again.

use convcao_proto::UavId;
use convcao_tests::TestSwarm;
use std::time::{Duration, Instant};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_agent_is_dropped_and_rejoins() {
    let mut swarm = TestSwarm::new("kill", |f| {
        f.run.uavs = 4;
        f.run.steps = 100_000; // ended by the test
    })
    .await;
    swarm.start(4);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 20 && s.uavs.len() == 4).await;

    let killed = Instant::now();
    swarm.procs.kill("agent-2").unwrap();
    let dropped = swarm.wait_for(Duration::from_secs(10), |s| !s.uavs.contains(&UavId(2))).await;
    let drop_s = (dropped.at - killed).as_secs_f64();
    eprintln!("dropped after {drop_s:.2} s, at step {}", dropped.step);
    assert!(drop_s < 2.0, "the coordinator took {drop_s:.2} s to drop the killed agent");
    // The others go on.
    let later = swarm.wait_for(Duration::from_secs(10), |s| s.step >= dropped.step + 10).await;
    assert_eq!(later.uavs, vec![UavId(0), UavId(1), UavId(3)]);

    let restarted = Instant::now();
    swarm.procs.start_agent(2).unwrap();
    let back = swarm.wait_for(Duration::from_secs(10), |s| s.uavs.contains(&UavId(2))).await;
    let rejoin_s = (back.at - restarted).as_secs_f64();
    eprintln!("rejoined after {rejoin_s:.2} s, at step {}", back.step);
    assert!(rejoin_s < 3.0, "the restarted agent took {rejoin_s:.2} s to rejoin");
    let end = swarm.wait_for(Duration::from_secs(10), |s| s.step >= back.step + 10 && s.uavs.len() == 4).await;
    swarm.procs.stop_all(Duration::from_secs(3));

    let records = swarm.records();
    let timeout_ms = swarm.file.timeouts.detections_ms as f64;
    let worst = records.iter().map(|r| r.wait_ms).fold(0.0, f64::max);
    assert!(worst <= timeout_ms + 250.0, "a step waited {worst:.0} ms, over the {timeout_ms} ms timeout");
    let left = records.iter().find(|r| r.left.contains(&UavId(2))).expect("the log shows agent 2 leaving");
    assert_eq!(left.step, dropped.step, "the logged leave is the first step without agent 2");
    let joined = records.iter().find(|r| r.step > left.step && r.joined.contains(&UavId(2))).expect("and rejoining");
    // The log's join is the step at which the launcher first saw agent 2 back, and it flew on after it.
    assert_eq!(joined.step, back.step, "the logged join is the step agent 2 came back in");
    assert!(records.iter().filter(|r| r.step > joined.step && r.step <= end.step).all(|r| r.members.len() == 4));
    // The restarted agent flew again: it has log lines after its restart with Δ taken.
    let lines = swarm.agent_lines(2);
    assert!(lines.iter().any(|l| l["step"].as_u64() > Some(joined.step) && !l["delta"].is_null()));
}
