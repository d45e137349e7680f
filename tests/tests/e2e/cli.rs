//! The `swarm` and `agent` binaries' own checks, as a user meets them: bad files and arguments are refused
//! before anything starts, with the field or argument named.

use convcao_tests::{binary, scratch};
use std::path::PathBuf;
use std::process::Command;

fn run(program: &str, args: &[&str]) -> (bool, String) {
    let out = Command::new(program).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn swarm(args: &[&str]) -> (bool, String) {
    run(binary("swarm").to_str().unwrap(), args)
}

fn agent_bin() -> PathBuf {
    binary("agent")
}

#[test]
fn a_bad_coordinator_section_stops_the_run_before_any_process_starts() {
    for (name, section, field) in [
        ("radius", "[coordinator.score]\nmatch_radius_m = -1.0\n", "coordinator.score.match_radius_m"),
        (
            "epsilon",
            "[coordinator.delta]\nmode = \"norm_divided\"\nyaw_weight_m_per_rad = 20.0\nepsilon = 0.0\n",
            "coordinator.delta.epsilon",
        ),
        ("margin", "[constraints]\narea_margin_m = -1.0\n", "constraints.area_margin_m"),
        ("warmup", "[sim]\nwarmup_steps = 1000000\n", "sim.warmup_steps"),
        ("range", "[coordination]\ncomm_range_m = -5.0\n", "coordination.comm_range_m"),
    ] {
        let dir = scratch(name);
        let file = dir.join("swarm.toml");
        std::fs::write(&file, section).unwrap();
        let out = dir.join("run");
        let (ok, err) = swarm(&["run", "--config", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        assert!(!ok, "{name}: the run was not refused");
        assert!(err.contains(field), "{name}: the error does not name {field}: {err}");
        assert!(!out.exists(), "{name}: the run directory was made, so something started");
    }
}

#[test]
fn the_agent_refuses_a_bad_file_naming_the_field() {
    let dir = scratch("agent");
    let file = dir.join("swarm.toml");
    std::fs::write(&file, "[localise]\nmin_pixels = 0\n").unwrap();
    let (ok, err) = run(agent_bin().to_str().unwrap(), &["run", "--id", "0", "--config", file.to_str().unwrap()]);
    assert!(!ok && err.contains("localise.min_pixels"), "{err}");
    let (ok, err) = run(agent_bin().to_str().unwrap(), &["run", "--id", "70000"]);
    assert!(!ok && err.contains("--id"), "{err}");
}

#[test]
fn a_missing_runtime_says_what_to_run() {
    let dir = scratch("ort");
    let out = dir.join("eval");
    let (ok, err) = swarm(&[
        "eval-detector",
        "--seeds",
        "1",
        "--frames",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--onnxruntime",
        "/nope/libonnxruntime.so",
    ]);
    assert!(!ok);
    assert!(
        err.contains("bash deploy/scripts/setup-onnxruntime.sh") && err.contains("/nope/libonnxruntime.so"),
        "{err}"
    );
}

#[test]
fn bad_arguments_are_refused() {
    let (ok, err) = swarm(&["eval-detector", "--seeds", "x", "--out", "/tmp/x"]);
    assert!(!ok && err.contains("--seeds"), "{err}");
    let (ok, err) = swarm(&["eval-detector", "--seeds", "1", "--out", "/tmp/x", "--threads", "0"]);
    assert!(!ok && err.contains("threads"), "{err}");
    let (ok, err) = swarm(&["replay", "/nonexistent-run"]);
    assert!(!ok && err.contains("not a run directory"), "{err}");
}

#[test]
fn every_process_refuses_a_plain_tcp_router_unless_told_it_is_insecure() {
    let dir = scratch("plain-tcp");
    let file = dir.join("swarm.toml");
    std::fs::write(&file, "[zenoh]\nrouter = \"tcp/127.0.0.1:9\"\n").unwrap();
    let config = file.to_str().unwrap();
    for (program, args) in [
        (agent_bin(), vec!["run", "--id", "0", "--config", config]),
        (binary("coordinator"), vec!["--config", config]),
        (binary("sim-server"), vec!["run", "--config", config]),
        (binary("swarm"), vec!["router", "--config", config]),
    ] {
        let name = program.file_name().unwrap().to_string_lossy().into_owned();
        let out = Command::new(&program).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains("is not secured") && err.contains("--insecure"), "{name} does not say why: {err}");
    }
    // Told so, the agent goes past the check (and fails on the detector this file names, which is missing).
    std::fs::write(&file, "[zenoh]\nrouter = \"tcp/127.0.0.1:9\"\n[detector]\nmodel = \"/nonexistent.onnx\"\n")
        .unwrap();
    let (ok, err) = run(agent_bin().to_str().unwrap(), &["run", "--id", "0", "--config", config, "--insecure"]);
    assert!(!ok && !err.contains("is not secured") && err.contains("nonexistent"), "{err}");
}
