//! Kill the sim-server mid-run and start it again: the agents wait, ask for their UAVs again and fly on in the
//! new world; the coordinator starts its scoring afresh and marks it in the log.

use convcao_tests::TestSwarm;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_swarm_resumes_after_a_sim_server_restart() {
    let steps = 60;
    let mut swarm = TestSwarm::new("simrestart", |f| {
        f.run.uavs = 3;
        f.run.steps = steps;
    })
    .await;
    swarm.start(3);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 20).await;
    swarm.procs.kill("sim-server").unwrap();
    tokio::time::sleep(Duration::from_secs(2)).await;
    swarm.procs.start_sim().unwrap();
    // The new world starts at step 0 and runs the whole run again, with all three UAVs back.
    let again = swarm.wait_for(Duration::from_secs(60), |s| s.step < 20 && s.uavs.len() == 3).await;
    swarm.wait_for(Duration::from_secs(60), |s| s.step == steps - 1).await;
    swarm.finish(Duration::from_secs(20));

    let records = swarm.records();
    let restart = records.iter().position(|r| r.sim_restarted).expect("the log marks the sim-server restart");
    assert!(records[restart].step <= again.step);
    let after = &records[restart..];
    assert!(after.windows(2).all(|w| w[1].step > w[0].step), "after the restart, steps go forward again");
    assert_eq!(after.last().unwrap().step, steps - 1);
    assert!(after.iter().skip(2).all(|r| r.members.len() == 3 && r.missing.is_empty()));
    for id in 0..3 {
        // Each agent flew the new world: its log has a step lower than the one before, then Δ again.
        let steps: Vec<u64> = swarm.agent_lines(id).iter().filter_map(|l| l["step"].as_u64()).collect();
        let back = steps.windows(2).position(|w| w[1] < w[0]).expect("the agent's steps started over");
        assert!(steps[back + 1..].len() > 30, "agent {id} flew on after the restart");
    }
}
