//! A flood from inside the swarm: three sessions holding agent 1's real certificate put junk on agent 1's own keys
//! at a fixed 50 MB/s (so that what is measured is starvation, not the attacker's own CPU on a 2-core host) —
//! half of it over the size its message kind may be, half at the limit — while agent 3 is killed and restarted.
//! The same run without the flood is the yardstick: the swarm's steps/s under the flood is at least 0.8 of it, no
//! step misses a live member, the restarted agent rejoins within 2 steps of its token, and the processes' logs
//! grow by a bounded amount.

use convcao_process::net::NetConfig;
use convcao_process::security::Identity;
use convcao_proto::keys::Role;
use convcao_proto::{Message, UavId};
use convcao_tests::TestSwarm;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const STEPS: u64 = 80;
const KILL_AT: u64 = 20;
const RESTART_AT: u64 = 30;
/// The flood's rate, bytes per second, over all its sessions.
const FLOOD_BYTES_PER_S: u64 = 50_000_000;
const SESSIONS: u64 = 3;

/// What one run measured.
struct Measured {
    steps_per_s: f64,
    /// Steps from agent 3's token coming back to its first step as a member.
    rejoin_steps: u64,
    log_bytes: u64,
    /// Steps whose `missing` named someone other than the killed agent around its kill.
    missing: Vec<(u64, Vec<UavId>)>,
    refused: std::collections::BTreeMap<String, u64>,
}

fn log_bytes(dir: &std::path::Path) -> u64 {
    let mut total = 0;
    for entry in walk(dir) {
        if entry.extension().is_some_and(|e| e == "log") {
            total += std::fs::metadata(&entry).map_or(0, |m| m.len());
        }
    }
    total
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() { out.extend(walk(&p)) } else { out.push(p) }
    }
    out
}

async fn fly(name: &str, flood: bool) -> Measured {
    let mut swarm = TestSwarm::new(name, |f| {
        f.run.uavs = 4;
        f.run.steps = STEPS;
        f.run.seed = 9;
    })
    .await;
    let keys = swarm.keys.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    let mut floods = Vec::new();
    if flood {
        for s in 0..SESSIONS {
            let session = NetConfig::client_of(&swarm.file.zenoh, Identity::Agent(1)).open().await.unwrap();
            let (keys, stop, sent) = (keys.clone(), stop.clone(), sent.clone());
            floods.push(tokio::spawn(async move {
                // Alternately over the kind's limit (the router drops it) and at the limit (the members refuse it).
                let over = vec![0xA5u8; 1 << 20];
                let at = vec![0x5Au8; convcao_proto::messages::DetectionReport::MAX_BYTES];
                let per_session = FLOOD_BYTES_PER_S / SESSIONS;
                let started = Instant::now();
                let mut bytes = 0u64;
                let targets = [keys.detections(UavId(1)), keys.command(UavId(1)), keys.footprint(UavId(1))];
                for i in 0u64.. {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let payload = if (i + s) % 2 == 0 { &over } else { &at };
                    let key = &targets[(i % 3) as usize];
                    // Dropped under congestion rather than blocking: the flood's rate is the sender's, not Zenoh's.
                    let _ = session.put(key, payload.clone()).await;
                    bytes += payload.len() as u64;
                    sent.fetch_add(payload.len() as u64, Ordering::Relaxed);
                    let due = Duration::from_secs_f64(bytes as f64 / per_session as f64);
                    if let Some(wait) = due.checked_sub(started.elapsed()) {
                        tokio::time::sleep(wait).await;
                    }
                }
                let _ = session.close().await;
            }));
        }
    }
    // When agent 3's token comes back, by the step the observer had seen then.
    let tokens = swarm.observer.session.liveliness().declare_subscriber(keys.alive(Role::Agent, 3)).await.unwrap();
    let flood_started = Instant::now();
    swarm.start(4);
    swarm.wait_for(Duration::from_secs(240), |s| s.step >= KILL_AT).await;
    swarm.procs.kill("agent-3").unwrap();
    let before = swarm.wait_for(Duration::from_secs(60), |s| s.step >= RESTART_AT).await;
    while tokens.try_recv().ok().flatten().is_some() {}
    swarm.procs.start_agent(3).unwrap();
    let mut token_step = None;
    let back = swarm
        .wait_for(Duration::from_secs(120), |s| {
            if token_step.is_none()
                && let Ok(Some(sample)) = tokens.try_recv()
                && sample.kind() == zenoh::sample::SampleKind::Put
            {
                token_step = Some(s.step);
            }
            s.uavs.contains(&UavId(3))
        })
        .await;
    swarm.wait_for(Duration::from_secs(240), |s| s.step == STEPS - 1).await;
    swarm.finish(Duration::from_secs(30));
    stop.store(true, Ordering::Relaxed);
    for f in floods {
        let _ = f.await;
    }
    let elapsed = flood_started.elapsed().as_secs_f64();
    if flood {
        let rate = sent.load(Ordering::Relaxed) as f64 / elapsed / 1e6;
        eprintln!("the flood sent {rate:.1} MB/s over {elapsed:.0} s");
        assert!(rate > 0.8 * FLOOD_BYTES_PER_S as f64 / 1e6, "the flood fell short of its rate: {rate:.1} MB/s");
    }

    let records = swarm.records();
    let times: Vec<u64> = records.iter().filter_map(|r| r.timeline.as_ref().map(|t| t.scored_us)).collect();
    let span_s = (times.last().unwrap() - times.first().unwrap()) as f64 / 1e6;
    // Agent 3 may be missing from the step it was killed in, before its loss took effect.
    let excused = |r: &convcao_coordinator::runlog::StepRecord| {
        (KILL_AT..=before.step + 1).contains(&r.step) && r.missing == [UavId(3)]
    };
    let missing =
        records.iter().filter(|r| !r.missing.is_empty() && !excused(r)).map(|r| (r.step, r.missing.clone())).collect();
    // Agent 3's token came back when its process started; its first step as a member is `back`.
    let token_step = token_step.unwrap_or(back.step);
    Measured {
        steps_per_s: (times.len() - 1) as f64 / span_s,
        rejoin_steps: back.step.saturating_sub(token_step),
        log_bytes: log_bytes(&swarm.dir),
        missing,
        refused: records.last().map(|r| r.rejected.clone()).unwrap_or_default(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_member_flooding_its_own_keys_starves_nobody() {
    let calm = fly("flood-calm", false).await;
    let flooded = fly("flood", true).await;
    let ratio = flooded.steps_per_s / calm.steps_per_s;
    eprintln!(
        "steps/s: {:.2} calm, {:.2} flooded ({ratio:.2}); rejoin {} / {} steps; logs {} / {} bytes; refused {:?}",
        calm.steps_per_s,
        flooded.steps_per_s,
        calm.rejoin_steps,
        flooded.rejoin_steps,
        calm.log_bytes,
        flooded.log_bytes,
        flooded.refused
    );
    assert!(ratio >= 0.8, "under the flood the swarm stepped at {ratio:.2} of its calm rate");
    assert_eq!(flooded.missing, vec![], "steps that missed a live member under the flood");
    assert_eq!(calm.missing, vec![], "steps that missed a live member");
    assert!(flooded.rejoin_steps <= 2, "the restarted agent took {} steps to rejoin", flooded.rejoin_steps);
    // One line a second per reason at most: the flood adds tens of kilobytes, not the megabytes it sends.
    let grown = flooded.log_bytes.saturating_sub(calm.log_bytes);
    assert!(grown < 256 * 1024, "the logs grew by {grown} bytes under the flood");
}
