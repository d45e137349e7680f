//! The secured swarm against an outsider with a real second Zenoh session: without a certificate of the swarm's
//! CA it cannot connect; with agent 1's certificate it still cannot command UAV 2, tick, publish Δ, despawn a
//! UAV or declare another agent's token — each refused at the router, whose access-control log says so — and
//! the run's J sequence is that of the same run undisturbed.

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
    convcao_launcher::certs::issue(&foreign, "other", &[Identity::Agent(1)], &[]).unwrap();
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
