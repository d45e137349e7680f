//! The swarm learns, and the experiments measure the real system.
//!
//! Four UAVs over area #1 for 60 steps: the distributed swarm (real processes over Zenoh) gives the same J
//! sequence twice and the same, bit for bit, as the in-process runner of `swarm experiment` on the same run
//! file; its log replays exactly. Then, paired on seeds 10–13 (fixed before any was run), ConvCAO ends above
//! staying put at the start poses.

use convcao_in_process::Policy;
use convcao_in_process::{SharedDetector, fly};
use convcao_run_file::SwarmFile;
use convcao_tests::TestSwarm;
use std::time::Duration;

const STEPS: u64 = 60;

fn setup(f: &mut SwarmFile, seed: u64) {
    f.run.uavs = 4;
    f.run.steps = STEPS;
    f.run.area = 1;
    f.run.seed = seed;
}

/// The distributed run's J sequence, and its run file.
async fn distributed(name: &str, seed: u64) -> (Vec<f64>, SwarmFile) {
    let mut swarm = TestSwarm::new(name, |f| setup(f, seed)).await;
    swarm.start(4);
    swarm.wait_for(Duration::from_secs(120), |s| s.step == STEPS - 1).await;
    swarm.finish(Duration::from_secs(20));
    let records = swarm.records();
    assert_eq!(records.len() as u64, STEPS);
    assert!(records.iter().all(|r| r.missing.is_empty() && r.members.len() == 4), "every step had every UAV");
    let replayed = convcao_launcher::replay::replay_dir(&swarm.dir).expect("the run replays");
    assert!(replayed.matched(), "the log does not reproduce itself: {:?}", replayed.mismatches);
    (records.iter().map(|r| r.j).collect(), swarm.file.clone())
}

fn tail_mean(j: &[f64], n: usize) -> f64 {
    let t = &j[j.len() - n..];
    t.iter().sum::<f64>() / n as f64
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_distributed_swarm_is_the_experiments_swarm_and_beats_staying_put() {
    let (first, file) = distributed("converge-a", 4).await;
    let (again, _) = distributed("converge-b", 4).await;
    assert_eq!(first, again, "same seed, same J sequence, bit for bit");

    let detector = SharedDetector::load(&file).expect("the detector");
    let in_process: Vec<f64> = fly(&file, Policy::ConvCao, &detector).unwrap().iter().map(|r| r.j).collect();
    assert_eq!(first, in_process, "the in-process runner flies the distributed swarm's run exactly");

    let mut wins = 0;
    let mut ratios = Vec::new();
    for seed in 10..14 {
        let mut f = file.clone();
        f.run.seed = seed;
        let cao: Vec<f64> = fly(&f, Policy::ConvCao, &detector).unwrap().iter().map(|r| r.j).collect();
        let stay: Vec<f64> = fly(&f, Policy::Stay, &detector).unwrap().iter().map(|r| r.j).collect();
        let ratio = tail_mean(&cao, 20) / tail_mean(&stay, 20);
        eprintln!(
            "seed {seed}: ConvCAO {:.2}, stay {:.2}, ratio {ratio:.2}",
            tail_mean(&cao, 20),
            tail_mean(&stay, 20)
        );
        wins += usize::from(ratio > 1.0);
        ratios.push(ratio);
    }
    ratios.sort_by(f64::total_cmp);
    let median = (ratios[1] + ratios[2]) / 2.0;
    assert!(wins >= 3 && median > 1.1, "ConvCAO over stay, last 20 of 60 steps: {ratios:?}");
}
