//! The swarm's OS processes: started with the run's file and their own log under the run directory, stopped
//! with SIGTERM and, past a grace period, SIGKILL. Dropping a [`Processes`] stops whatever is still running.
//!
//! Each child runs in a process group of its own (a Ctrl-C at the terminal reaches the launcher, which stops
//! them in order) and dies with the launcher: the kernel sends it SIGKILL when the launcher's thread that
//! started it ends, a SIGKILL of the launcher included (Linux `PR_SET_PDEATHSIG`), so no orphan keeps
//! reconnecting to the next run's router.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Where the three binaries are.
#[derive(Debug, Clone)]
pub struct Binaries {
    pub sim: PathBuf,
    pub coordinator: PathBuf,
    pub agent: PathBuf,
}

impl Binaries {
    /// The Rerun viewer process (`convcao-view`), beside the others; only `--rerun` and `--save` need it.
    pub fn viewer(&self) -> PathBuf {
        self.agent.with_file_name("convcao-view")
    }

    /// The binaries in `dir` (a cargo profile directory such as `target/release`).
    pub fn in_dir(dir: &Path) -> anyhow::Result<Self> {
        let b = Self { sim: dir.join("sim-server"), coordinator: dir.join("coordinator"), agent: dir.join("agent") };
        for p in [&b.sim, &b.coordinator, &b.agent] {
            if !p.is_file() {
                anyhow::bail!(
                    "{} is missing: build the swarm with `cargo build --release --bins` (deploy/scripts/swarm.sh does)",
                    p.display()
                );
            }
        }
        Ok(b)
    }

    /// Beside the running executable, or in the profile directory above it (test executables live in
    /// `target/<profile>/deps`).
    pub fn beside_current_exe() -> anyhow::Result<Self> {
        let exe = std::env::current_exe()?;
        let dir = exe.parent().ok_or_else(|| anyhow::anyhow!("the executable has no directory"))?;
        Self::in_dir(dir).or_else(|e| match dir.parent() {
            Some(up) => Self::in_dir(up).map_err(|_| e),
            None => Err(e),
        })
    }
}

/// The run's processes by name ("sim-server", "coordinator", "agent-3").
pub struct Processes {
    bins: Binaries,
    dir: PathBuf,
    config: PathBuf,
    children: BTreeMap<String, Child>,
    /// The run's router is plain `tcp/`: every child is told so (`--insecure`), as each refuses one otherwise.
    insecure: bool,
}

impl Processes {
    /// `dir` is the run directory (logs go to `dir/logs`), `config` the run's file.
    pub fn new(bins: Binaries, dir: &Path, config: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir.join("logs"))?;
        std::fs::create_dir_all(dir.join("agents"))?;
        Ok(Self {
            bins,
            dir: dir.to_path_buf(),
            config: config.to_path_buf(),
            children: BTreeMap::new(),
            insecure: false,
        })
    }

    /// The run is knowingly insecure (a plain `tcp/` router): its processes are started with `--insecure`.
    pub fn insecure(mut self, insecure: bool) -> Self {
        self.insecure = insecure;
        self
    }

    fn spawn(&mut self, name: &str, program: &Path, args: &[String]) -> std::io::Result<()> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("logs").join(format!("{name}.log")))?;
        let mut command = Command::new(program);
        tie_to_launcher(&mut command);
        // Last, after the subcommand whose option it is.
        let insecure = self.insecure.then_some("--insecure");
        let child = command
            .args(args)
            .args(insecure)
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .env("RUST_LOG", std::env::var("RUST_LOG").unwrap_or_else(|_| "info,zenoh=warn,ort=warn".into()))
            .spawn()?;
        self.children.insert(name.to_string(), child);
        Ok(())
    }

    fn config_arg(&self) -> String {
        self.config.display().to_string()
    }

    pub fn start_sim(&mut self) -> std::io::Result<()> {
        let summary = self.dir.join("sim-summary.json").display().to_string();
        let timeline = self.dir.join("sim-steps.jsonl").display().to_string();
        let args = vec![
            "run".into(),
            "--config".into(),
            self.config_arg(),
            "--summary".into(),
            summary,
            "--timeline".into(),
            timeline,
        ];
        self.spawn("sim-server", &self.bins.sim.clone(), &args)
    }

    pub fn start_coordinator(&mut self) -> std::io::Result<()> {
        let log = self.dir.join("run.jsonl").display().to_string();
        let args = vec!["--config".into(), self.config_arg(), "--log".into(), log];
        self.spawn("coordinator", &self.bins.coordinator.clone(), &args)
    }

    /// The decentralised swarm's recorder: the coordinator's binary, read-only (`--record`), writing the run log.
    pub fn start_recorder(&mut self) -> std::io::Result<()> {
        let log = self.dir.join("run.jsonl").display().to_string();
        let args = vec!["--config".into(), self.config_arg(), "--log".into(), log, "--record".into()];
        self.spawn("recorder", &self.bins.coordinator.clone(), &args)
    }

    pub fn start_agent(&mut self, id: u32) -> std::io::Result<()> {
        let log = self.dir.join("agents").join(format!("agent-{id}.jsonl")).display().to_string();
        let args = vec![
            "run".into(),
            "--id".into(),
            id.to_string(),
            "--config".into(),
            self.config_arg(),
            "--log".into(),
            log,
        ];
        self.spawn(&format!("agent-{id}"), &self.bins.agent.clone(), &args)
    }

    /// The run's viewer (`convcao-view live`), with where its recording goes (`--save FILE`, `--spawn`).
    pub fn start_viewer(&mut self, sink: &[String]) -> std::io::Result<()> {
        let viewer = self.bins.viewer();
        if !viewer.is_file() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} is missing: build it with `cargo build --release --bins`", viewer.display()),
            ));
        }
        let mut args = vec!["live".into(), "--config".into(), self.config_arg()];
        args.extend(sink.iter().cloned());
        self.spawn("viewer", &viewer, &args)
    }

    pub fn pid(&self, name: &str) -> Option<u32> {
        self.children.get(name).map(Child::id)
    }

    /// Sends a signal ("TERM", "KILL", "INT") to one process.
    pub fn signal(&mut self, name: &str, signal: &str) -> std::io::Result<()> {
        let Some(pid) = self.pid(name) else { return Ok(()) };
        Command::new("kill").arg(format!("-{signal}")).arg(pid.to_string()).status().map(|_| ())
    }

    /// SIGKILL, and reaps it.
    pub fn kill(&mut self, name: &str) -> std::io::Result<()> {
        if let Some(mut c) = self.children.remove(name) {
            c.kill()?;
            c.wait()?;
        }
        Ok(())
    }

    /// The exit status, if the process has ended (it is then forgotten).
    pub fn exited(&mut self, name: &str) -> Option<ExitStatus> {
        let status = self.children.get_mut(name)?.try_wait().ok().flatten()?;
        self.children.remove(name);
        Some(status)
    }

    /// The agents that have ended since the last call, with their exit status (they are then forgotten).
    pub fn ended_agents(&mut self) -> Vec<(String, ExitStatus)> {
        let agents: Vec<String> = self.children.keys().filter(|n| n.starts_with("agent-")).cloned().collect();
        agents.into_iter().filter_map(|n| self.exited(&n).map(|s| (n, s))).collect()
    }

    pub fn running(&mut self) -> Vec<String> {
        let names: Vec<String> = self.children.keys().cloned().collect();
        names
            .into_iter()
            .filter(|n| self.children.get_mut(n).is_some_and(|c| c.try_wait().ok().flatten().is_none()))
            .collect()
    }

    /// Waits up to `timeout` for every process to end by itself; returns those still running.
    pub fn wait_all(&mut self, timeout: Duration) -> Vec<String> {
        let deadline = Instant::now() + timeout;
        loop {
            let running = self.running();
            if running.is_empty() || Instant::now() >= deadline {
                return running;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// SIGTERM to all, SIGKILL to those still running after `grace`.
    pub fn stop_all(&mut self, grace: Duration) {
        for name in self.running() {
            let _ = self.signal(&name, "TERM");
        }
        for name in self.wait_all(grace) {
            let _ = self.kill(&name);
        }
        for (_, mut c) in std::mem::take(&mut self.children) {
            let _ = c.wait();
        }
    }
}

/// Puts the child in its own process group and has the kernel kill it when the launcher dies.
fn tie_to_launcher(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    let launcher = std::process::id();
    command.process_group(0);
    // SAFETY: between fork and exec the closure only makes two async-signal-safe system calls.
    unsafe {
        command.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died before the prctl took effect: then nobody would kill this child.
            if libc::getppid() as u32 != launcher {
                return Err(std::io::Error::other("the launcher is gone"));
            }
            Ok(())
        });
    }
}

impl Drop for Processes {
    fn drop(&mut self) {
        self.stop_all(Duration::from_secs(3));
    }
}
