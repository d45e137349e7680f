//! Start with two agents, launch two more during the run: both join and contribute detections.

use convcao_proto::UavId;
use convcao_tests::TestSwarm;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn agents_launched_mid_run_join() {
    let mut swarm = TestSwarm::new("scale", |f| {
        f.run.uavs = 2; // the sim-server starts with two
        f.run.steps = 100_000;
        f.run.seed = 3;
    })
    .await;
    swarm.start(2);
    let early = swarm.wait_for(Duration::from_secs(120), |s| s.step >= 15).await;
    assert_eq!(early.uavs, vec![UavId(0), UavId(1)]);
    swarm.procs.start_agent(2).unwrap();
    swarm.procs.start_agent(3).unwrap();
    let grown = swarm.wait_for(Duration::from_secs(15), |s| s.uavs.len() == 4).await;
    swarm.wait_for(Duration::from_secs(15), |s| s.step >= grown.step + 40).await;
    swarm.procs.stop_all(Duration::from_secs(3));

    let records = swarm.records();
    for uav in [UavId(2), UavId(3)] {
        let joined = records.iter().find(|r| r.joined.contains(&uav)).expect("the log shows the join");
        assert!(joined.step > early.step);
        let seen: usize = records.iter().flat_map(|r| &r.uavs).filter(|u| u.uav == uav).map(|u| u.detections).sum();
        assert!(seen > 0, "{uav} contributed no detection");
        assert!(records.iter().flat_map(|r| &r.uavs).any(|u| u.uav == uav && u.delta.is_some()), "{uav} got a Δ");
    }
}
