//! The agent binary's own checks, as a user meets them.

use std::process::Command;

fn agent(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_agent")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_missing_runtime_says_what_to_run() {
    let dir = std::env::temp_dir().join(format!("convcao-cli-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let (ok, err) = agent(&[
        "eval-detector",
        "--seeds",
        "1",
        "--frames",
        "1",
        "--out",
        out,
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
    let (ok, err) = agent(&["eval-detector", "--seeds", "x", "--out", "/tmp/x"]);
    assert!(!ok && err.contains("--seeds"), "{err}");
    let (ok, err) = agent(&["eval-detector", "--seeds", "1", "--out", "/tmp/x", "--threads", "0"]);
    assert!(!ok && err.contains("threads"), "{err}");
}
