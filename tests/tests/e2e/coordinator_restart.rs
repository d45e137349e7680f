//! Kill the coordinator mid-run and start it again: it continues from its log and the run finishes.

use convcao_tests::TestSwarm;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restarted_coordinator_continues_from_its_log() {
    let steps = 120;
    let mut swarm = TestSwarm::new("restart", |f| {
        f.run.uavs = 3;
        f.run.steps = steps;
    })
    .await;
    swarm.start(3);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 30).await;
    swarm.procs.kill("coordinator").unwrap();
    let before = swarm.records().len();
    tokio::time::sleep(Duration::from_secs(2)).await;
    swarm.procs.start_coordinator().unwrap();
    swarm.wait_for(Duration::from_secs(60), |s| s.step == steps - 1).await;
    swarm.finish(Duration::from_secs(20));

    let records = swarm.records();
    let resumed: Vec<_> = records.iter().filter(|r| r.resumed).collect();
    assert_eq!(resumed.len(), 1, "one step marks the restart");
    assert!(resumed[0].step as usize >= before, "it continued after the last logged step");
    // The log gave the restarted coordinator the previous step's detections: Δ at once.
    assert!(resumed[0].uavs.iter().all(|u| u.delta.is_some()), "a step without Δ after the restart: {:?}", resumed[0]);
    assert!(records.windows(2).all(|w| w[1].step > w[0].step), "steps only increase: nothing scored twice");
    assert_eq!(records.last().unwrap().step, steps - 1, "the run finished");
    assert!(records.len() as u64 > steps - 10, "few steps were lost to the restart ({} logged)", records.len());
}
