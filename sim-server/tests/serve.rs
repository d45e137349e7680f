//! The sim-server process over real Zenoh on loopback: it spawns a UAV, serves its frame and state, refuses
//! bad commands with a reason and a count, and steps only when the live UAV has commanded.

use convcao_process::net::{Mode, NetConfig};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{PoseCommand, SensorFrame, SpawnRequest, Tick, UavState};
use convcao_proto::{MonitorPose, PROTOCOL_VERSION, UavId, decode, encode};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Kills the server if the test fails half-way.
struct Server(Option<Child>);

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

type Samples = zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// Every wait of this test is bounded: a regression fails it instead of hanging it.
const WAIT: Duration = Duration::from_secs(20);

/// The next message on `subscriber`, decoded, or a failure naming `what` after [`WAIT`].
async fn next<M: convcao_proto::Message>(subscriber: &Samples, what: &str) -> M {
    let sample = tokio::time::timeout(WAIT, subscriber.recv_async())
        .await
        .unwrap_or_else(|_| panic!("no {what} within {WAIT:?}"))
        .unwrap();
    decode::<M>(&sample.payload().to_bytes()).unwrap_or_else(|e| panic!("an invalid {what}: {e}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serves_a_uav_in_lockstep_and_refuses_bad_commands() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let child = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["serve", "--insecure", "--run", "serve-test", "--seed", "1", "--listen", &endpoint])
        .args(["--width", "64", "--height", "48"])
        .args(["--expect-uavs", "1", "--step-timeout-ms", "10000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("sim-server starts");
    let mut server = Server(Some(child));

    let config = NetConfig { mode: Mode::Peer, connect: vec![endpoint], ..Default::default() }.zenoh().unwrap();
    let session = zenoh::open(config).await.unwrap();
    let keys = Keys::new(&RunName::new("serve-test").unwrap());
    let me = UavId(7);
    let _token = session.liveliness().declare_token(keys.alive(Role::Agent, me.0)).await.unwrap();
    let ticks = session.declare_subscriber(keys.tick()).await.unwrap();
    let frames = session.declare_subscriber(keys.frame(me)).await.unwrap();
    let states = session.declare_subscriber(keys.state(me)).await.unwrap();

    // Ask for a UAV until the server counts it live (the request may race the connection).
    let spawn = encode(&SpawnRequest { uav: me, slot: Some(2), start: None });
    let asked = std::time::Instant::now();
    let tick = loop {
        assert!(asked.elapsed() < WAIT, "the server never counted the UAV live");
        session.put(keys.spawn(me), spawn.clone()).await.unwrap();
        if let Ok(Ok(sample)) = tokio::time::timeout(Duration::from_millis(500), ticks.recv_async()).await {
            let tick = decode::<Tick>(&sample.payload().to_bytes()).unwrap();
            if tick.live.contains(&me) {
                break tick;
            }
        }
    };
    let frame = loop {
        let f: SensorFrame = next(&frames, "frame").await;
        if f.step == tick.step {
            break f;
        }
    };
    assert_eq!((frame.uav, frame.intrinsics.width, frame.intrinsics.height), (me, 64, 48));
    assert!(frame.depth.iter().any(|d| *d > 0.0));
    let state = loop {
        let s: UavState = next(&states, "state").await;
        if s.step == tick.step {
            break s;
        }
    };
    assert_eq!(state.altitude, 15.0, "slot 2 flies at 14 + 2 · 0.5 m");

    // Garbage of every kind on the command keys: none of it may move the world.
    let command = |uav: UavId, target: MonitorPose| encode(&PoseCommand { uav, step: tick.step, target });
    let mut wrong_version = command(me, state.pose);
    wrong_version[2..4].copy_from_slice(&(PROTOCOL_VERSION + 9).to_le_bytes());
    let nan = command(me, MonitorPose { x: f64::NAN, ..state.pose });
    for (key, bytes) in [
        (keys.command(me), vec![0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4, 5]),
        (keys.command(me), wrong_version),
        (keys.command(me), nan),
        (keys.command(me), command(UavId(8), state.pose)),
        (keys.command(UavId(99)), command(UavId(99), state.pose)),
        (keys.command(me), command(me, MonitorPose::new(1e5, 0.0, 0.0))),
    ] {
        session.put(key, bytes).await.unwrap();
    }
    // Nothing advanced: the live UAV has not commanded yet.
    assert!(
        tokio::time::timeout(Duration::from_millis(700), ticks.recv_async()).await.is_err(),
        "stepped without a command"
    );

    let target = MonitorPose::new(state.pose.x + 2.0, state.pose.y, state.pose.yaw + 0.1);
    session.put(keys.command(me), command(me, target)).await.unwrap();
    let after: Tick = next(&ticks, "tick").await;
    assert_eq!(after.step, tick.step + 1);
    let moved = loop {
        let s: UavState = next(&states, "state").await;
        if s.step == after.step {
            break s;
        }
    };
    assert!(moved.pose.planar_distance(&target) < 0.1, "flew to {:?}, wanted {target:?}", moved.pose);

    // Stop it as Ctrl-C would and read its summary.
    let mut child = server.0.take().unwrap();
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let output = tokio::time::timeout(
        WAIT,
        tokio::task::spawn_blocking(move || {
            let _ = child.wait();
            let mut out = String::new();
            std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
            out
        }),
    )
    .await
    .expect("the server stops on SIGINT")
    .unwrap();
    let summary: serde_json::Value = serde_json::from_str(&output).expect("a JSON summary on stdout");
    let rejected = &summary["rejected"];
    for reason in [
        "command:bad_magic",
        "command:version",
        "command:invalid",
        "command:uav_mismatch",
        "command:unknown_uav",
        "command:out_of_world",
    ] {
        assert!(rejected[reason].as_u64().unwrap_or(0) >= 1, "{reason} not counted: {rejected}");
    }
    assert_eq!(summary["timed_out_steps"], 0);
    let _ = session.close().await;
}

#[test]
fn a_plain_tcp_endpoint_is_refused_without_insecure() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .args(["serve", "--run", "serve-test", "--listen", &endpoint])
        .output()
        .expect("sim-server runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("is not secured") && stderr.contains("--insecure"), "{stderr}");
}
