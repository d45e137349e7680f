//! `convcao-view --help` names its two modes, and a replay of a directory that is no run is refused with the
//! reason. (Also what makes `cargo test` build the viewer, which the end-to-end tests in `tests/` run.)

use std::process::Command;

#[test]
fn the_help_names_both_modes_and_a_directory_without_a_run_is_refused() {
    let help = Command::new(env!("CARGO_BIN_EXE_convcao-view")).arg("--help").output().unwrap();
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("live") && text.contains("replay"), "{text}");
    let dir = std::env::temp_dir().join(format!("convcao-view-norun-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = std::env::temp_dir().join(format!("convcao-view-norun-{}.rrd", std::process::id()));
    let replay = Command::new(env!("CARGO_BIN_EXE_convcao-view"))
        .args(["replay", dir.to_str().unwrap(), "--save", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!replay.status.success(), "replayed a directory that holds no run");
    assert!(
        String::from_utf8_lossy(&replay.stderr).contains("swarm.toml"),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}
