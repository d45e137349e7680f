//! `swarm --help` names every command a user can run, and an unknown one is refused with the list. (Also what
//! makes `cargo test` build the `swarm` binary, which the end-to-end tests in `tests/` run.)

use std::process::Command;

#[test]
fn the_help_lists_every_command_and_an_unknown_one_is_refused() {
    let help = Command::new(env!("CARGO_BIN_EXE_swarm")).arg("--help").output().unwrap();
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    for command in [
        "run",
        "default-config",
        "certs",
        "router",
        "bench-scale",
        "zenohd-config",
        "bundle",
        "replay",
        "report",
        "view",
        "eval-detector",
        "experiment",
    ] {
        assert!(text.lines().any(|l| l.trim_start().starts_with(command)), "{command} missing from:\n{text}");
    }
    let wrong = Command::new(env!("CARGO_BIN_EXE_swarm")).arg("fly").output().unwrap();
    assert_eq!(wrong.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("unrecognized subcommand 'fly'"));
}
