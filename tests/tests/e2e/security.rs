//! The secured swarm against an outsider with a real second Zenoh session: without a certificate of the swarm's
//! CA it cannot connect; with agent 1's certificate it still cannot command UAV 2, tick, publish Δ, despawn a
//! UAV or declare another agent's token — each refused at the router, whose access-control log says so — and
//! the run's J sequence is that of the same run undisturbed.

use convcao_launcher::certs::Issue;
use convcao_process::net::{NetConfig, publish};
use convcao_process::security::Identity;
use convcao_proto::keys::Role;
use convcao_proto::messages::{Contribution, DespawnRequest, PoseCommand, SpawnRequest, StepContributions, Tick};
use convcao_proto::{MonitorPose, UavId, encode};
use convcao_tests::TestSwarm;
use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

const STEPS: u64 = 40;

/// The router's access-control log (the test process is the router): zenoh logs each refusal at trace level.
#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn capture_acl_log() -> Captured {
    let log = Captured::default();
    let writer = log.clone();
    tracing_subscriber::fmt()
        .with_env_filter("zenoh::net::routing::interceptor::access_control=trace")
        .with_ansi(false)
        .with_writer(move || writer.clone())
        .init();
    log
}

async fn secured_swarm(name: &str) -> TestSwarm {
    let swarm = TestSwarm::new(name, |f| {
        f.run.uavs = 3;
        f.run.steps = STEPS;
        f.run.seed = 5;
    })
    .await;
    assert!(swarm.file.zenoh.secured(), "the harness secures a run by default");
    swarm
}

/// A client configuration with the TLS section given, expecting the connection to fail fast.
fn outsider(router: &str, tls: serde_json::Value) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", r#""client""#).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("connect/endpoints", &serde_json::json!([router]).to_string()).unwrap();
    c.insert_json5("connect/timeout_ms", "3000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    c.insert_json5("transport/link/tls", &tls.to_string()).unwrap();
    c
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_outsider_cannot_connect_or_act_beyond_its_certificate() {
    let acl_log = capture_acl_log();
    // The same run, undisturbed, for its J sequence.
    let mut calm = secured_swarm("calm").await;
    calm.start(3);
    calm.wait_for(Duration::from_secs(180), |s| s.step == STEPS - 1).await;
    calm.finish(Duration::from_secs(20));
    let calm_j: Vec<f64> = calm.records().iter().map(|r| r.j).collect();

    let mut swarm = secured_swarm("attacked").await;
    let certs = swarm.file.zenoh.certs.clone().unwrap();
    let router = swarm.file.zenoh.router.clone();
    // No certificate, the CA's trust alone: the router refuses the link.
    let ca = certs.join("ca.pem").display().to_string();
    let anonymous = outsider(&router, serde_json::json!({ "root_ca_certificate": ca, "enable_mtls": false }));
    assert!(zenoh::open(anonymous).await.is_err(), "a client without a certificate connected");
    // A certificate of another swarm's CA.
    let foreign = swarm.dir.join("foreign-certs");
    let name = swarm.keys.run().to_string();
    convcao_launcher::certs::issue(&foreign, &Issue::for_run(&name, &[Identity::Agent(1)])).unwrap();
    let p = |name: &str| foreign.join(name).display().to_string();
    let stranger = outsider(
        &router,
        serde_json::json!({
            "root_ca_certificate": ca, "enable_mtls": true,
            "connect_certificate": p("agent-1.pem"), "connect_private_key": p("agent-1.key"),
        }),
    );
    assert!(zenoh::open(stranger).await.is_err(), "a client with another CA's certificate connected");
    // Plain TCP to the TLS port.
    let plain = outsider(&router.replacen("tls/", "tcp/", 1), serde_json::json!({}));
    assert!(zenoh::open(plain).await.is_err(), "a plain TCP client connected");

    // Agent 1's own certificate: it connects, and may act only as agent 1.
    let session = NetConfig::client_of(&swarm.file.zenoh, Identity::Agent(1)).open().await.unwrap();
    // The session opens before its link is up (clients keep retrying): wait for the router.
    let linked = std::time::Instant::now();
    while session.info().routers_zid().await.count() == 0 {
        assert!(linked.elapsed() < Duration::from_secs(10), "agent 1's certificate did not get a link to the router");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let keys = swarm.keys.clone();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stopped = stop.clone();
    let attack = tokio::spawn(async move {
        let (two, seven) = (UavId(2), UavId(7));
        let _token = session.liveliness().declare_token(keys.alive(Role::Agent, 7)).await.unwrap();
        let mut rounds = 0u64;
        for step in 0u64.. {
            if stopped.load(std::sync::atomic::Ordering::Relaxed) {
                break;
            }
            rounds += 1;
            let puts = [
                (keys.command(two), encode(&PoseCommand { uav: two, step, target: MonitorPose::new(60.0, 0.0, 0.0) })),
                (keys.tick(), encode(&Tick { step: STEPS - 1, sim_time_s: 0.0, live: vec![] })),
                (
                    keys.contributions(),
                    encode(&StepContributions {
                        step,
                        score: 1e6,
                        contributions: vec![Contribution {
                            uav: two,
                            pose: MonitorPose::new(0.0, 0.0, 0.0),
                            delta: Some(1e6),
                            marginal: 1e6,
                        }],
                    }),
                ),
                (keys.despawn(two), encode(&DespawnRequest { uav: two })),
                (keys.spawn(seven), encode(&SpawnRequest { uav: seven, slot: None, start: None })),
            ];
            for (key, bytes) in puts {
                // A refused put is dropped at the router; the sender is not told.
                publish(&session, key, bytes).await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(40)).await;
        }
        rounds
    });
    // The swarm starts under attack.
    swarm.start(3);
    swarm.wait_for(Duration::from_secs(180), |s| s.step == STEPS - 1).await;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let rounds = attack.await.expect("the attacker ran to the end");
    eprintln!("the attacker sent {rounds} rounds of forged messages");
    assert!(rounds >= 10, "the attack was over before the run: {rounds} rounds");
    swarm.finish(Duration::from_secs(20));

    let records = swarm.records();
    let j: Vec<f64> = records.iter().map(|r| r.j).collect();
    assert_eq!(j, calm_j, "the attacked run's J differs from the undisturbed run's");
    assert!(records.iter().all(|r| r.members == [UavId(0), UavId(1), UavId(2)]), "a member was added or lost");
    let log = String::from_utf8_lossy(&acl_log.0.lock().unwrap()).into_owned();
    std::fs::write(swarm.dir.join("router-acl.log"), &log).unwrap();
    let prefix = keys_prefix(&swarm);
    for (what, key) in [
        ("Put (ingress)", format!("{prefix}/uav/2/command")),
        ("Put (ingress)", format!("{prefix}/sim/tick")),
        ("Put (ingress)", format!("{prefix}/coordinator/contributions")),
        ("Put (ingress)", format!("{prefix}/uav/2/despawn")),
        ("Liveliness Token (ingress)", format!("{prefix}/alive/agent/7")),
    ] {
        let refused = log.lines().any(|l| l.contains("unauthorized") && l.contains(what) && l.contains(&key));
        assert!(refused, "no refusal of {what} on {key} in the router's log:\n{}", tail(&log));
    }
}

fn keys_prefix(swarm: &TestSwarm) -> String {
    swarm.keys.all().trim_end_matches("/**").to_string()
}

/// The distinct refusals in the log (without times and session ids).
fn tail(log: &str) -> String {
    let refusals: std::collections::BTreeSet<&str> = log
        .lines()
        .filter(|l| l.contains("unauthorized"))
        .filter_map(|l| l.split_once(" is unauthorized to ").map(|(_, what)| what))
        .collect();
    refusals.into_iter().collect::<Vec<_>>().join("\n")
}

/// `count` cars on a 3 m grid (never denser than a crowd) from `origin` along `dir`, at confidence 1.0.
fn invented(origin: [f64; 2], dir: [f64; 2], count: usize) -> Vec<convcao_proto::messages::Detection> {
    let side = [-dir[1], dir[0]];
    (0..count)
        .map(|i| {
            let (a, b) = ((i / 12) as f64 * 3.0, (i % 12) as f64 * 3.0 - 16.5);
            let at = [origin[0] + a * dir[0] + b * side[0], origin[1] + a * dir[1] + b * side[1]];
            convcao_proto::messages::Detection {
                class: convcao_proto::ClassId::CAR,
                confidence: 1.0,
                point: convcao_proto::Point3::new(at[0], at[1], 0.7),
            }
        })
        .collect()
}

/// A second session with agent 1's certificate sends UAV 1's report of step k+1 before the real agent can: as
/// soon as Δ(k) comes, one from a pose the sim never put it at; as soon as the sim names the cameras of k+1, one
/// from the right pose with 128 cars behind the camera. Both are refused as what they are, the real agent's
/// report still takes its place, and the run's J is the undisturbed run's bit for bit.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_member_cannot_pre_empt_its_agent_with_a_report_its_camera_cannot_have_made() {
    use convcao_proto::messages::{DetectionReport, StepCameras};
    let mut calm = secured_swarm("calm-claims").await;
    calm.start(3);
    calm.wait_for(Duration::from_secs(180), |s| s.step == STEPS - 1).await;
    calm.finish(Duration::from_secs(20));
    let calm_j: Vec<f64> = calm.records().iter().map(|r| r.j).collect();

    let mut swarm = secured_swarm("false-claims").await;
    let session = NetConfig::client_of(&swarm.file.zenoh, Identity::Agent(1)).open().await.unwrap();
    let keys = swarm.keys.clone();
    let deltas = session.declare_subscriber(keys.contributions()).await.unwrap();
    let cameras = session.declare_subscriber(keys.cameras()).await.unwrap();
    let one = UavId(1);
    let sent = Arc::new([std::sync::atomic::AtomicU64::new(0), std::sync::atomic::AtomicU64::new(0)]);
    let counts = sent.clone();
    let attack = tokio::spawn(async move {
        loop {
            let forged = tokio::select! {
                d = deltas.recv_async() => {
                    let Ok(d) = d else { break };
                    let Ok(d) = convcao_proto::decode::<StepContributions>(&d.payload().to_bytes()) else { continue };
                    counts[0].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let pose = MonitorPose::new(60.0, 5.0, 0.0);
                    DetectionReport { uav: one, step: d.step + 1, pose, altitude: 14.0,
                        detections: invented([70.0, 5.0], [1.0, 0.0], 128) }
                }
                c = cameras.recv_async() => {
                    let Ok(c) = c else { break };
                    let Ok(c) = convcao_proto::decode::<StepCameras>(&c.payload().to_bytes()) else { continue };
                    let Some(mine) = c.cameras.iter().find(|c| c.uav == one) else { continue };
                    counts[1].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let p = mine.pose.position;
                    let back = [-mine.pose.yaw.cos(), -mine.pose.yaw.sin()];
                    DetectionReport { uav: one, step: c.step, pose: MonitorPose::new(p.x, p.y, mine.pose.yaw),
                        altitude: p.z, detections: invented([p.x + 10.0 * back[0], p.y + 10.0 * back[1]], back, 128) }
                }
            };
            publish(&session, keys.detections(one), encode(&forged)).await.unwrap();
        }
    });
    swarm.start(3);
    swarm.wait_for(Duration::from_secs(180), |s| s.step == STEPS - 1).await;
    swarm.finish(Duration::from_secs(20));
    attack.abort();
    let sent = sent.iter().map(|n| n.load(std::sync::atomic::Ordering::Relaxed)).collect::<Vec<_>>();
    eprintln!("the attacker sent {} reports from a false pose and {} of what its camera cannot see", sent[0], sent[1]);
    assert!(sent.iter().all(|&n| n >= STEPS - 1), "the attack did not cover the run: {sent:?}");

    let records = swarm.records();
    let j: Vec<f64> = records.iter().map(|r| r.j).collect();
    assert_eq!(j, calm_j, "the false reports changed J");
    assert!(records.iter().all(|r| r.uavs.len() == 3 && r.missing.is_empty()), "a real report was pushed out");
    let last = records.last().unwrap();
    let refused = |reason: &str| last.rejected.get(&format!("detections:{reason}")).copied().unwrap_or(0);
    eprintln!("refused: {:?}", last.rejected);
    // One of each kind per step, less the first and the last (no Δ before step 0 comes; none after the last).
    assert!(refused("pose_mismatch") >= STEPS - 2, "pose_mismatch: {:?}", last.rejected);
    assert!(refused("outside_view") >= STEPS - 2, "outside_view: {:?}", last.rejected);
    assert_eq!(last.flagged, vec![one], "UAV 1 is flagged in the run log");
}

/// The keys of the live tokens on `session`'s router under `prefix`, after waiting up to `wait` for `want` of them.
async fn tokens(session: &zenoh::Session, prefix: &str, want: usize, wait: Duration) -> Vec<String> {
    let until = std::time::Instant::now() + wait;
    loop {
        let mut found = Vec::new();
        if let Ok(replies) = session.liveliness().get(format!("{prefix}/alive/**")).await {
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    found.push(sample.key_expr().as_str().to_string());
                }
            }
        }
        found.sort();
        found.dedup();
        if found.len() >= want || std::time::Instant::now() >= until {
            return found;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// A router that presents agent 1's certificate (a member posing as the router): the sim-server, the coordinator
/// and an agent refuse the link, so none of their tokens reaches it; the same processes join a router that
/// presents the router's certificate.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_members_certificate_cannot_stand_in_for_the_router() {
    let swarm = secured_swarm("fake-router").await;
    let prefix = keys_prefix(&swarm);
    for (identity, joins) in [(Identity::Agent(1), false), (Identity::Launcher, true)] {
        let mut file = swarm.file.clone();
        file.zenoh.router = format!("tls/127.0.0.1:{}", convcao_tests::free_port());
        let router = NetConfig::router_of(&file.zenoh, &swarm.keys, 16, identity).open().await.unwrap();
        let dir = swarm.dir.join(identity.common_name());
        std::fs::create_dir_all(&dir).unwrap();
        let config = dir.join("swarm.toml");
        std::fs::write(&config, file.to_toml()).unwrap();
        let bins = convcao_launcher::process::Binaries::beside_current_exe().unwrap();
        let mut procs = convcao_launcher::process::Processes::new(bins, &dir, &config).unwrap();
        procs.start_sim().unwrap();
        procs.start_coordinator().unwrap();
        procs.start_agent(0).unwrap();
        let wait = if joins { Duration::from_secs(30) } else { Duration::from_secs(8) };
        let found = tokens(&router, &prefix, 3, wait).await;
        procs.stop_all(Duration::from_secs(5));
        router.close().await.unwrap();
        let expected: Vec<String> = if joins {
            [
                format!("{prefix}/alive/agent/0"),
                format!("{prefix}/alive/coordinator/0"),
                format!("{prefix}/alive/sim/0"),
            ]
            .into()
        } else {
            Vec::new()
        };
        assert_eq!(found, expected, "processes on a router presenting {}'s certificate", identity.common_name());
    }
}

/// A member of another run, with a certificate of the same CA and the same name (`agent-1`, of run `other`):
/// its link comes up (the CA trusts it) but the router of this run gives it nothing — none of UAV 1's frames,
/// nothing it publishes on UAV 1's keys — while agent 1 of this run gets both through.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_member_of_another_run_is_refused_by_this_runs_router() {
    use convcao_launcher::certs::{Ca, issue};
    let base = convcao_tests::scratch("cross-run-ca");
    let (ours, theirs, key) = (base.join("ours"), base.join("theirs"), base.join("ca.key"));
    let ids = Identity::of_run(convcao_tests::TEST_AGENTS);
    issue(&ours, &Issue { ca: Ca::New { key_out: Some(&key) }, ..Issue::for_run("cross-run", &ids) }).unwrap();
    let same_ca = Ca::Existing { pem: &ours.join("ca.pem"), key: &key };
    issue(&theirs, &Issue { ca: same_ca, ..Issue::for_run("other", &[Identity::Agent(1)]) }).unwrap();
    let mut swarm = TestSwarm::new("cross-run", |f| {
        f.run.uavs = 3;
        f.run.steps = 15;
        f.zenoh.certs = Some(ours.clone());
    })
    .await;
    let one = UavId(1);
    // What reaches the router's own session from UAV 1's keys.
    let router_heard = swarm.observer.session.declare_subscriber(swarm.keys.detections(one)).await.unwrap();
    let mut sessions = Vec::new();
    for certs in [&theirs, &ours] {
        let mut z = swarm.file.zenoh.clone();
        z.certs = Some(certs.clone());
        let session = NetConfig::client_of(&z, Identity::Agent(1)).open().await.unwrap();
        let frames = session.declare_subscriber(swarm.keys.frame(one)).await.unwrap();
        sessions.push((session, frames));
    }
    swarm.start(3);
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 5).await;
    for ((session, _), tag) in sessions.iter().zip([b"theirs", b"ours__"]) {
        publish(session, swarm.keys.detections(one), tag.to_vec()).await.unwrap();
    }
    swarm.finish(Duration::from_secs(60));
    let frames: Vec<usize> = sessions.iter().map(|(_, f)| f.drain().count()).collect();
    let heard: Vec<Vec<u8>> = router_heard.drain().map(|s| s.payload().to_bytes().into_owned()).collect();
    assert_eq!(frames[0], 0, "agent-1 of run other received UAV 1's frames");
    assert!(frames[1] > 0, "agent-1 of this run received none of its frames");
    assert!(!heard.contains(&b"theirs".to_vec()), "agent-1 of run other published on UAV 1's key");
    assert!(heard.contains(&b"ours__".to_vec()), "the control's put did not come through");
    std::fs::remove_dir_all(&base).ok();
}

/// With agent 1's certificate, a second session (agent 1 itself not running) asks for UAV 1 in UAV 0's altitude
/// slot, on top of it: the sim-server refuses it, and UAV 1 never joins the run. (A start within 4 m of another UAV
/// is refused the same way: `sim-server/src/lockstep.rs`'s unit test, where the UAVs stand still.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_spawn_on_top_of_another_uav_is_refused() {
    // Two UAVs expected (agents 0 and 2), so that step 0 does not wait for agent 1.
    let mut swarm = TestSwarm::new("spawn-on-top", |f| {
        f.run.uavs = 2;
        f.run.steps = 12;
    })
    .await;
    swarm.procs.start_sim().unwrap();
    swarm.procs.start_coordinator().unwrap();
    swarm.procs.start_agent(0).unwrap();
    swarm.procs.start_agent(2).unwrap();
    let session = NetConfig::client_of(&swarm.file.zenoh, Identity::Agent(1)).open().await.unwrap();
    swarm.wait_for(Duration::from_secs(120), |s| s.step >= 3).await;
    let one = UavId(1);
    let token = session.liveliness().declare_token(swarm.keys.alive(Role::Agent, 1)).await.unwrap();
    let in_slot_0 = SpawnRequest { uav: one, slot: Some(0), start: None };
    publish(&session, swarm.keys.spawn(one), encode(&in_slot_0)).await.unwrap();
    swarm.wait_for(Duration::from_secs(30), |s| s.step >= 6).await;
    drop(token);
    swarm.finish(Duration::from_secs(60));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(swarm.dir.join("sim-summary.json")).unwrap()).unwrap();
    assert_eq!(summary["rejected"]["spawn:slot_taken"].as_u64(), Some(1), "{}", summary["rejected"]);
    assert!(swarm.records().iter().all(|r| !r.members.contains(&one)), "UAV 1 joined the run");
}
