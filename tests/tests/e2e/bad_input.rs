//! A foreign Zenoh session floods every key of the run with random bytes, wrong-version payloads and NaN
//! poses while four agents fly: nothing crashes, every step is scored, and the refusals are counted.

use convcao_process::net::NetConfig;
use convcao_process::security::Identity;
use convcao_proto::messages::{
    CameraPose, Contribution, DespawnRequest, DetectionReport, Intrinsics, PoseCommand, SensorFrame, SpawnRequest,
    StepContributions, Tick,
};
use convcao_proto::{MonitorPose, Point3, UavId, encode};
use convcao_tests::TestSwarm;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

/// What the attacker sends on each key in one round: random bytes, a wrong-version envelope, or well-formed
/// messages holding NaN/∞, in turn.
fn garbage(rng: &mut ChaCha8Rng, round: u64, uav: UavId) -> Vec<Vec<u8>> {
    let nan = MonitorPose { x: f64::NAN, y: 1.0, yaw: 0.0 };
    let valid_shapes: Vec<Vec<u8>> = vec![
        encode(&PoseCommand { uav, step: round, target: nan }),
        encode(&DetectionReport { uav, step: round, pose: nan, altitude: 15.0, detections: vec![] }),
        encode(&SpawnRequest { uav, slot: None, start: Some(nan) }),
        encode(&StepContributions { step: round, score: f64::NAN, contributions: vec![] }),
        encode(&StepContributions {
            step: round,
            score: 1.0,
            contributions: vec![Contribution { uav, pose: nan, delta: Some(f64::INFINITY), marginal: f64::NAN }],
        }),
        encode(&Tick { step: round, sim_time_s: f64::NAN, live: vec![uav] }),
        encode(&SensorFrame {
            uav,
            step: round,
            camera: CameraPose { position: Point3::new(0.0, 0.0, 15.0), yaw: f64::NAN, pitch: -0.7, roll: 0.0 },
            intrinsics: Intrinsics { width: 2, height: 1, fx: 1.0, fy: 1.0, cx: 1.0, cy: 0.5 },
            rgb: vec![0; 6],
            depth: vec![f32::NAN, 1.0],
        }),
    ];
    let mut out = Vec::new();
    for payload in valid_shapes {
        let kind = round % 3;
        let bytes = match kind {
            0 => (0..rng.random_range(0..200)).map(|_| rng.random::<u8>()).collect(),
            1 => {
                // A well-formed envelope of another protocol version (and a valid despawn under it).
                let mut b = encode(&DespawnRequest { uav });
                b[2..4].copy_from_slice(&99u16.to_le_bytes());
                b
            }
            _ => payload,
        };
        out.push(bytes);
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_on_every_key_is_refused_and_counted() {
    let steps = 80;
    // Insecure on purpose: every process's own checks, with nothing refused at the router first.
    let mut swarm = TestSwarm::new("garbage", |f| {
        f.zenoh.router = "tcp/127.0.0.1:0".into();
        f.run.uavs = 4;
        f.run.steps = steps;
        f.run.seed = 2;
    })
    .await;
    swarm.start(4);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 2).await;

    let attacker = NetConfig::client_of(&swarm.file.zenoh, Identity::Agent(0)).open().await.unwrap();
    let keys = swarm.keys.clone();
    let flood = tokio::spawn(async move {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for round in 0u64.. {
            let uav = UavId(rng.random_range(0..4));
            let targets = [
                keys.tick(),
                keys.frame(uav),
                keys.state(uav),
                keys.truth(),
                keys.detections(uav),
                keys.command(uav),
                keys.spawn(uav),
                keys.despawn(uav),
                keys.contributions(),
                format!("{}/uav/not-a-number/detections", keys.all().trim_end_matches("/**")),
            ];
            for key in targets {
                for bytes in garbage(&mut rng, round, uav) {
                    if attacker.put(key.clone(), bytes).await.is_err() {
                        return;
                    }
                }
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    });
    swarm.wait_for(Duration::from_secs(120), |s| s.step == steps - 1).await;
    flood.abort();
    swarm.finish(Duration::from_secs(20));

    let records = swarm.records();
    assert_eq!(records.len() as u64, steps, "every step was scored");
    assert!(records.iter().all(|r| r.members.len() == 4), "no agent was lost or despawned");
    let rejected = &records.last().unwrap().rejected;
    eprintln!("coordinator refused: {rejected:?}");
    for reason in ["detections:foreign", "detections:invalid", "detections:", "tick:"] {
        assert!(rejected.keys().any(|k| k.starts_with(reason)), "no {reason}* refusal counted: {rejected:?}");
    }
    assert!(rejected.values().sum::<u64>() > 100);
    for id in 0..4 {
        let last = swarm.agent_lines(id).pop().expect("agent log");
        let counted = last["rejected"].as_object().unwrap();
        assert!(counted.keys().any(|k| k.starts_with("frame:")), "agent {id} counted no refused frame: {last}");
        assert!(counted.keys().any(|k| k.starts_with("contributions:")), "agent {id}: no refused Δ: {last}");
    }
    let sim: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(swarm.dir.join("sim-summary.json")).unwrap()).unwrap();
    let sim_rejected = sim["rejected"].as_object().unwrap();
    eprintln!("sim-server refused: {sim_rejected:?}");
    for reason in ["command:", "spawn:", "despawn:"] {
        assert!(sim_rejected.keys().any(|k| k.starts_with(reason)), "sim-server counted no {reason}*");
    }
}
