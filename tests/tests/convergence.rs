//! Four UAVs, 60 steps over area #1: J rises, and the same seed gives the same J sequence exactly.
//!
//! Seed 4 is this test's. Over seeds 0–10 (`swarm run --uavs 4 --steps 60 --seed S`), the last-20 mean
//! exceeded the first-5 mean in 10 of 11 runs, by +18 % at the median; traffic makes single runs noisy.

use convcao_tests::TestSwarm;
use std::time::Duration;

async fn fly(name: &str) -> Vec<f64> {
    let mut swarm = TestSwarm::new(name, |f| {
        f.run.uavs = 4;
        f.run.steps = 60;
        f.run.area = 1;
        f.run.seed = 4;
    })
    .await;
    swarm.start(4);
    swarm.wait_for(Duration::from_secs(120), |s| s.step == 59).await;
    swarm.finish(Duration::from_secs(20));
    let records = swarm.records();
    assert_eq!(records.len(), 60);
    assert!(records.iter().all(|r| r.missing.is_empty() && r.members.len() == 4), "every step had every UAV");
    let replayed = convcao_deploy::replay::replay_dir(&swarm.dir).expect("the run replays");
    assert!(replayed.matched() && replayed.steps == 60, "the log does not reproduce itself: {:?}", replayed.mismatches);
    records.iter().map(|r| r.j).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn four_uavs_improve_j_and_the_run_is_reproducible() {
    let first = fly("converge-a").await;
    let (start, end) = (first[..5].iter().sum::<f64>() / 5.0, first[40..].iter().sum::<f64>() / 20.0);
    eprintln!("J: first 5 steps {start:.2}, last 20 steps {end:.2}");
    assert!(end > start * 1.25, "J of the last 20 steps {end:.2} vs the first 5 {start:.2}");
    let again = fly("converge-b").await;
    assert_eq!(first, again, "same seed, same J sequence, bit for bit");
}
