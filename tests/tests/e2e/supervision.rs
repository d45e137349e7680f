//! The launcher as its user's shell sees it: `swarm run` killed with SIGKILL takes every process of the run with
//! it, and a run whose agents all die ends with a non-zero exit and a message that says so, not a success —
//! naming each agent that failed and why.

use convcao_tests::{binary, free_port, scratch};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `swarm run` of a long run on a port of its own, `extra` TOML appended to the run's file.
fn launch(dir: &Path, name: &str, uavs: u32, extra: &str) -> Child {
    let file = dir.join("swarm.toml");
    let text = format!(
        "[run]\nname = \"{name}\"\nuavs = {uavs}\nsteps = 100000\n\n[zenoh]\nrouter = \"tls/127.0.0.1:{}\"\n\n{extra}",
        free_port()
    );
    std::fs::write(&file, text).unwrap();
    let out = dir.join("run");
    Command::new(binary("swarm"))
        .args(["run", "--config", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Lines in the run log so far.
fn logged_steps(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("run").join("run.jsonl")).map_or(0, |t| t.lines().count())
}

fn wait_for_steps(dir: &Path, launcher: &mut Child, steps: usize) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while logged_steps(dir) < steps {
        assert!(launcher.try_wait().unwrap().is_none(), "the launcher ended before step {steps}");
        assert!(Instant::now() < deadline, "no {steps} steps in 120 s; logs in {}", dir.display());
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// One process's parent pid and state letter, from /proc; `None` once it is gone.
fn stat(pid: u32) -> Option<(u32, char)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // pid (comm) state ppid …; comm may hold spaces, so split after its closing parenthesis.
    let rest = &text[text.rfind(')')? + 2..];
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.chars().next()?;
    Some((fields.next()?.parse().ok()?, state))
}

/// The processes whose parent is `parent`.
fn children_of(parent: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&pid| stat(pid).is_some_and(|(ppid, _)| ppid == parent))
        .collect()
}

/// Still running: present and not a zombie waiting to be reaped.
fn running(pid: u32) -> bool {
    stat(pid).is_some_and(|(_, state)| state != 'Z' && state != 'X')
}

fn command_line(pid: u32) -> String {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
        .unwrap_or_default()
}

#[test]
fn a_killed_launcher_leaves_no_process_of_its_run() {
    let _turn = convcao_tests::take_turn();
    let dir = scratch("sigkill");
    let mut launcher = launch(&dir, "sigkill", 2, "");
    wait_for_steps(&dir, &mut launcher, 3);
    let children = children_of(launcher.id());
    assert_eq!(children.len(), 4, "sim-server, coordinator and two agents: {children:?}");
    launcher.kill().unwrap(); // SIGKILL: no handler of the launcher runs
    launcher.wait().unwrap();
    let killed = Instant::now();
    while children.iter().any(|&c| running(c)) && killed.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let gone_s = killed.elapsed().as_secs_f64();
    let left: Vec<String> = children.iter().filter(|&&c| running(c)).map(|&c| command_line(c)).collect();
    for &c in &children {
        if running(c) {
            let _ = Command::new("kill").args(["-KILL", &c.to_string()]).status();
        }
    }
    assert!(left.is_empty(), "still running {gone_s:.1} s after the launcher's SIGKILL: {left:?}");
    eprintln!("every child gone {gone_s:.2} s after the launcher's SIGKILL");
    assert!(gone_s < 2.0, "the children took {gone_s:.2} s to go");
}

#[test]
fn a_run_whose_agents_all_die_fails_and_says_why() {
    let _turn = convcao_tests::take_turn();
    let dir = scratch("empty");
    let mut launcher = launch(&dir, "empty", 2, "[timeouts]\nempty_ms = 3000\n");
    wait_for_steps(&dir, &mut launcher, 3);
    let agents: Vec<u32> =
        children_of(launcher.id()).into_iter().filter(|&c| command_line(c).contains("/agent run")).collect();
    assert_eq!(agents.len(), 2, "two agent processes");
    for a in &agents {
        Command::new("kill").args(["-KILL", &a.to_string()]).status().unwrap();
    }
    let killed = Instant::now();
    let deadline = killed + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = launcher.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "the launcher still runs 60 s after every agent died");
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = launcher.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("the launcher ended {:.1} s after the agents: {status}\n{err}", killed.elapsed().as_secs_f64());
    assert!(!status.success(), "a run nobody flew to its end was reported as a success");
    assert!(err.contains("no live agent"), "the message does not say why: {err}");
    assert!(
        err.contains("2 agent(s) of this launcher failed") && err.contains("agent-0 (signal: 9"),
        "the message does not name the killed agents: {err}"
    );
    let steps = logged_steps(&dir);
    assert!((3..100_000).contains(&steps), "{steps} steps logged");
}

/// Until this was handled, agents that could not start left the user with the sim-server's "no live agent" a
/// minute later and nothing about the agents; the launcher now warns as each one fails and names the reason.
#[test]
fn agents_that_cannot_start_are_named_with_their_reason() {
    let _turn = convcao_tests::take_turn();
    let dir = scratch("badmodel");
    let model = dir.join("garbage.onnx");
    std::fs::write(&model, b"not an ONNX graph").unwrap();
    let card = Path::new(env!("CARGO_MANIFEST_DIR")).join("../agent/models/simdet-v1.json");
    std::fs::copy(card, dir.join("garbage.json")).unwrap();
    let extra =
        format!("[detector]\nmodel = \"{}\"\n\n[timeouts]\nstart_ms = 5000\nempty_ms = 2000\n", model.display());
    let launcher = launch(&dir, "badmodel", 2, &extra);
    let out = launcher.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a run whose agents never started was reported as a success");
    assert!(err.contains("an agent failed: agent: cannot load the detector"), "no warning as they failed: {err}");
    for id in 0..2 {
        assert!(err.contains(&format!("agent-{id} (exit status: 1)")), "agent {id} is not named: {err}");
    }
    assert!(err.contains("not a loadable ONNX model"), "the reason is not given: {err}");
}
