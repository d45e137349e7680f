//! The harness of the end-to-end tests: a run directory, the run's file, the router (the test process itself,
//! as the launcher would be) and the real sim-server, coordinator and agent processes, each test on a port the
//! system gives it and a run name of its own, so that suites and other programs on the machine never collide.
//! The binaries are those cargo built beside the test executable.

use convcao_coordinator::runlog::{RunLog, StepRecord};
use convcao_launcher::certs::Issue;
use convcao_launcher::observer::{Observer, StepSeen};
use convcao_launcher::process::{Binaries, Processes};
use convcao_process::security::Identity;
use convcao_proto::keys::{Keys, RunName};
use convcao_run_file::SwarmFile;
use std::path::PathBuf;

/// Agents a test run has certificates for.
pub const TEST_AGENTS: u32 = 16;
use std::time::{Duration, Instant};

/// The end-to-end tests run in one binary, whose test threads would otherwise fly several swarms at once on a
/// 2-core host and turn its timing into flakiness: every test that runs processes holds a turn for its duration
/// ([`take_turn`]), so they take turns as they did in binaries of their own. A test may hold several (two swarms
/// at once, say): turns are counted per test thread. The guard is `Send`, so it can be held across `.await`.
pub struct Turn(());

/// The thread whose test holds the turn, and how many guards it holds.
static HOLDER: std::sync::Mutex<Option<(std::thread::ThreadId, usize)>> = std::sync::Mutex::new(None);
static FREED: std::sync::Condvar = std::sync::Condvar::new();

/// Waits for this test's turn to run processes.
pub fn take_turn() -> Turn {
    let me = std::thread::current().id();
    // A test that panicked while holding its turn still frees it (Drop), so a poisoned lock holds a valid state.
    let mut holder = HOLDER.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        match *holder {
            None => {
                *holder = Some((me, 1));
                return Turn(());
            }
            Some((id, ref mut n)) if id == me => {
                *n += 1;
                return Turn(());
            }
            Some(_) => holder = FREED.wait(holder).unwrap_or_else(|e| e.into_inner()),
        }
    }
}

impl Drop for Turn {
    fn drop(&mut self) {
        let mut holder = HOLDER.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, n)) = holder.as_mut() {
            *n -= 1;
            if *n == 0 {
                *holder = None;
                FREED.notify_all();
            }
        }
    }
}

pub struct TestSwarm {
    pub dir: PathBuf,
    pub file: SwarmFile,
    pub keys: Keys,
    pub procs: Processes,
    pub observer: Observer,
    _turn: Turn,
}

impl TestSwarm {
    /// A fresh run directory, the run's file (defaults, then `tweak`), the router on a free port; no process yet.
    /// Secured like `swarm run`: certificates for the launcher, the sim, the coordinator and agents 0..16, unless
    /// `tweak` sets a `tcp/` router (only the scheme is taken from it).
    pub async fn new(name: &str, tweak: impl FnOnce(&mut SwarmFile)) -> Self {
        let turn = take_turn();
        let dir = scratch(name);
        let mut file = SwarmFile::default();
        file.run.name = name.to_string();
        tweak(&mut file);
        let scheme = if file.zenoh.router.starts_with("tcp/") { "tcp" } else { "tls" };
        if scheme == "tls" && file.zenoh.certs.is_none() {
            let certs = dir.join("certs");
            let ids = Identity::of_run(TEST_AGENTS);
            convcao_launcher::certs::issue(&certs, &Issue::for_run(name, &ids)).expect("certificates");
            file.zenoh.certs = Some(certs);
        }
        let keys = Keys::new(&RunName::new(name).unwrap());
        // A port is free when the system hands it out; another program may take it before the router binds,
        // so a failed bind is tried again on a new port.
        let mut tries = 0;
        let observer = loop {
            file.zenoh.router = format!("{scheme}/127.0.0.1:{}", free_port());
            match Observer::open(&file.zenoh, &keys, Some(Identity::Launcher), false).await {
                Ok(o) => break o,
                Err(e) if tries < 5 => {
                    tries += 1;
                    eprintln!("router on {}: {e:#}; trying another port", file.zenoh.router);
                }
                Err(e) => panic!("no router after {tries} ports: {e:#}"),
            }
        };
        file.validate().expect("the test's run file is valid");
        let config = dir.join("swarm.toml");
        std::fs::write(&config, file.to_toml()).unwrap();
        let bins = Binaries::beside_current_exe().expect("the swarm's binaries (cargo test --workspace builds them)");
        for binary in [&bins.sim, &bins.coordinator, &bins.agent] {
            if let Some(source) = stale_source(binary) {
                panic!(
                    "{} is older than {}, which it is built from: these tests would run what the code used to be. \
                     Build the binaries first (`cargo build --workspace --bins`; `cargo test --workspace` does)",
                    binary.display(),
                    source.display()
                );
            }
        }
        let procs = Processes::new(bins, &dir, &config).unwrap().insecure(scheme == "tcp");
        Self { dir, file, keys, procs, observer, _turn: turn }
    }

    /// Starts the sim-server, the coordinator and agents `0..agents`.
    pub fn start(&mut self, agents: u32) {
        self.procs.start_sim().unwrap();
        self.procs.start_coordinator().unwrap();
        for id in 0..agents {
            self.procs.start_agent(id).unwrap();
        }
    }

    /// The decentralised swarm: the sim-server, the recorder (no coordinator) and agents `0..agents`.
    pub fn start_decentralised(&mut self, agents: u32) {
        self.procs.start_sim().unwrap();
        self.procs.start_recorder().unwrap();
        for id in 0..agents {
            self.procs.start_agent(id).unwrap();
        }
    }

    /// The next published step for which `until` holds, or a panic after `timeout` naming what was running.
    pub async fn wait_for(&mut self, timeout: Duration, mut until: impl FnMut(&StepSeen) -> bool) -> StepSeen {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Some(s) = self.observer.next_step(Duration::from_millis(100)).await
                && until(&s)
            {
                return s;
            }
        }
        panic!("no such step within {timeout:?}; running: {:?}; logs in {}", self.procs.running(), self.dir.display());
    }

    /// Waits for the processes to end by themselves (the run's last step), up to `timeout`.
    pub fn finish(&mut self, timeout: Duration) {
        let left = self.procs.wait_all(timeout);
        assert!(left.is_empty(), "still running after the run: {left:?}; logs in {}", self.dir.display());
    }

    pub fn records(&self) -> Vec<StepRecord> {
        RunLog::read(&self.dir.join("run.jsonl")).expect("run log")
    }

    /// One agent's log lines.
    pub fn agent_lines(&self, id: u32) -> Vec<serde_json::Value> {
        let path = self.dir.join("agents").join(format!("agent-{id}.jsonl"));
        std::fs::read_to_string(path).unwrap_or_default().lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
    }
}

/// A program of the workspace (`swarm`, `agent`, `convcao-view`, …) as `cargo test --workspace` built it, beside
/// the test executable; a panic when it is missing or older than its sources.
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable");
    // Test executables live in `target/<profile>/deps`, the programs one directory up.
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let path = dir.join(name);
    assert!(path.is_file(), "{} is missing: build the workspace first (`cargo test --workspace` does)", path.display());
    if let Some(source) = stale_source(&path) {
        panic!(
            "{} is older than {}: build it first (`cargo build --workspace --bins`)",
            path.display(),
            source.display()
        );
    }
    path
}

/// The repository's root.
pub fn repo() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One test's directory, `target/<profile>/e2e/<name>`: emptied when the test starts and left when it ends, so a
/// failed test's run directory is there to read and nothing piles up in the system's temporary directory.
pub fn scratch(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>").join("e2e").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// A TCP port on loopback that nothing listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port").port()
}

/// Mean of the J of `records[range]`.
pub fn mean_j(records: &[StepRecord]) -> f64 {
    records.iter().map(|r| r.j).sum::<f64>() / records.len().max(1) as f64
}

/// A source file newer than `binary`, from the list cargo wrote beside it (`<binary>.d`); `None` when there is
/// none, or no list. `cargo test -p convcao-tests` alone does not rebuild the sim-server, coordinator and agent.
pub fn stale_source(binary: &std::path::Path) -> Option<PathBuf> {
    let built = std::fs::metadata(binary).and_then(|m| m.modified()).ok()?;
    let info = std::fs::read_to_string(binary.with_extension("d")).ok()?;
    let (_, sources) = info.lines().next()?.split_once(": ")?;
    // Spaces inside a path are written as `\ `.
    let sources = sources.replace("\\ ", "\u{0}");
    sources
        .split_whitespace()
        .map(|p| PathBuf::from(p.replace('\u{0}', " ")))
        .find(|source| std::fs::metadata(source).and_then(|m| m.modified()).is_ok_and(|changed| changed > built))
}

#[cfg(test)]
mod tests {
    use super::{stale_source, take_turn};

    #[test]
    fn a_test_may_hold_several_turns_and_others_wait_until_it_frees_them_all() {
        let first = take_turn();
        let second = take_turn();
        let (tx, rx) = std::sync::mpsc::channel();
        let other = std::thread::spawn(move || {
            let _turn = take_turn();
            tx.send(()).unwrap();
        });
        drop(first);
        assert!(rx.recv_timeout(std::time::Duration::from_millis(200)).is_err(), "one turn still held");
        drop(second);
        rx.recv_timeout(std::time::Duration::from_secs(5)).expect("the other test's turn");
        other.join().unwrap();
    }
    use std::time::{Duration, SystemTime};

    #[test]
    fn a_binary_older_than_one_of_its_sources_is_found_stale() {
        let dir = std::env::temp_dir().join(format!("convcao-stale-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("with space")).unwrap();
        let (binary, old, new) = (dir.join("agent"), dir.join("old.rs"), dir.join("with space/new.rs"));
        let set = |path: &std::path::Path, age_s: u64| {
            let file = std::fs::File::create(path).unwrap();
            file.set_modified(SystemTime::now() - Duration::from_secs(age_s)).unwrap();
        };
        set(&old, 300);
        set(&binary, 200);
        set(&new, 100);
        let escaped = new.display().to_string().replace(' ', "\\ ");
        std::fs::write(dir.join("agent.d"), format!("{}: {} {escaped}\n", binary.display(), old.display())).unwrap();
        assert_eq!(stale_source(&binary), Some(new.clone()), "the source changed after the build");
        set(&binary, 0);
        assert_eq!(stale_source(&binary), None, "rebuilt since");
        std::fs::remove_file(dir.join("agent.d")).unwrap();
        set(&binary, 200);
        assert_eq!(stale_source(&binary), None, "no dep-info: nothing to compare with");
        std::fs::remove_dir_all(&dir).ok();
    }
}
