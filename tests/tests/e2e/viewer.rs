//! A short secured run recorded for Rerun (`swarm run --save`), and the same run replayed from its directory
//! (`swarm view DIR --save`), each read back with the Rerun SDK for Python of the same version: the entity
//! paths are there, every step is on the timeline, and J at every step is the run log's, bit for bit.

use convcao_tests::{binary, repo};
use std::path::{Path, PathBuf};
use std::process::Command;

const STEPS: u64 = 25;

fn scratch() -> PathBuf {
    convcao_tests::scratch("view-record")
}

fn swarm() -> PathBuf {
    binary("swarm")
}

/// What the Rerun SDK reads in `rrd` (deploy/scripts/read-rrd.py).
fn read_back(rrd: &Path) -> serde_json::Value {
    let setup = Command::new("bash").arg(repo().join("deploy/scripts/setup-rerun.sh")).output().unwrap();
    assert!(setup.status.success(), "setup-rerun.sh: {}", String::from_utf8_lossy(&setup.stderr));
    let pythonpath = String::from_utf8(setup.stdout).unwrap().trim().to_string();
    let out = Command::new("python3")
        .arg(repo().join("deploy/scripts/read-rrd.py"))
        .arg(rrd)
        .env("PYTHONPATH", pythonpath)
        .output()
        .unwrap();
    assert!(out.status.success(), "read-rrd.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// J of every step, from the run log.
fn logged_j(run: &Path) -> Vec<f64> {
    std::fs::read_to_string(run.join("run.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["j"].as_f64().unwrap())
        .collect()
}

fn check(read: &serde_json::Value, j: &[f64], with_frames: bool) {
    assert_eq!(read["rerun_version"], "0.36.3");
    let entities: Vec<&str> = read["entities"].as_array().unwrap().iter().map(|e| e.as_str().unwrap()).collect();
    let mut expected = vec![
        "/world/city/solids",
        "/world/city/blocks",
        "/world/area",
        "/world/uav/0",
        "/world/uav/1",
        "/world/uav/0/camera",
        "/world/detections/uav-0",
        "/world/objects",
        "/metrics/J",
        "/metrics/unique_objects",
        "/metrics/delta/uav-1",
        "/metrics/own_score/uav-0",
        "/events",
        "/world/uav/1/camera/rgb",
    ];
    if with_frames {
        expected.extend(["/world/uav/0/camera/depth", "/world/uav/0/camera/detections"]);
    }
    for e in expected {
        assert!(entities.contains(&e), "{e} missing from {entities:?}");
    }
    let statics: Vec<&str> = read["static"].as_array().unwrap().iter().map(|e| e.as_str().unwrap()).collect();
    assert!(statics.contains(&"/world/city/solids") && !statics.contains(&"/metrics/J"), "{statics:?}");
    let series = read["series"]["/metrics/J"].as_object().unwrap();
    assert_eq!(series.len(), j.len(), "one J per step on the timeline");
    for (k, logged) in j.iter().enumerate() {
        assert_eq!(series[&k.to_string()].as_f64(), Some(*logged), "J at step {k}");
    }
}

#[test]
fn a_recorded_run_and_its_replay_read_back_with_every_step_and_the_logged_j() {
    let _turn = convcao_tests::take_turn();
    let dir = scratch();
    let port = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).unwrap().port();
    let file = dir.join("swarm.toml");
    let toml =
        format!("[run]\nname = \"view\"\nuavs = 2\nsteps = {STEPS}\n\n[zenoh]\nrouter = \"tls/127.0.0.1:{port}\"\n");
    std::fs::write(&file, toml).unwrap();
    let run = dir.join("run");
    let status = Command::new(swarm())
        .args(["run", "--quiet", "--save", "run.rrd", "--config"])
        .arg(&file)
        .arg("--out")
        .arg(&run)
        .current_dir(repo())
        .status()
        .unwrap();
    assert!(status.success(), "swarm run failed; logs in {}", run.join("logs").display());
    let j = logged_j(&run);
    assert_eq!(j.len() as u64, STEPS);
    check(&read_back(&run.join("run.rrd")), &j, true);

    let replayed = dir.join("replay.rrd");
    let status = Command::new(swarm()).arg("view").arg(&run).arg("--save").arg(&replayed).status().unwrap();
    assert!(status.success());
    check(&read_back(&replayed), &j, true);
    std::fs::remove_dir_all(&dir).unwrap();
}
