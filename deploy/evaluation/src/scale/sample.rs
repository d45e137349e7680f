//! What a run's processes cost while it runs, from `/proc`: each process's peak resident memory, and the CPU
//! time each kind of process spent per step once the run is past its warm-up.

use convcao_launcher::outputs::phases::WARM_UP_STEPS;
use convcao_launcher::outputs::summary::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The run's cost by process kind (the executable's name; the launcher, which hosts the router, as
/// `launcher`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProcessCost {
    /// Largest resident memory seen, MB: the median over that kind's processes.
    pub rss_mb: BTreeMap<String, f64>,
    /// CPU time (user + system) per step, ms, all of that kind's processes together, over the steps between
    /// the first sample past the warm-up and the first sample that saw the last step: what a process does
    /// after the last step (the launcher's pictures and report) is not the steps' cost.
    pub cpu_ms_per_step: BTreeMap<String, f64>,
    /// Of all the host's CPU time over the same steps, the share the hypervisor gave to other guests (steal in
    /// `/proc/stat`): time the swarm was ready to run on cores this VM did not get, which the rate pays and the
    /// CPU-time ideal does not see. `None` where `/proc/stat` has no steal field.
    #[serde(default)]
    pub host_cpu_stolen: Option<f64>,
}

/// Whose processes to watch: those whose command line holds `marker` (the run's file), and the launcher.
pub struct Watch<'a> {
    pub marker: &'a str,
    pub launcher: u32,
    /// The sim-server's timeline, one line per step: the step clock of the CPU figures.
    pub timeline: PathBuf,
}

/// Every 100 ms until `done`, each watched process's resident memory and CPU time.
pub fn sample(watch: &Watch, done: &AtomicBool) -> ProcessCost {
    let ticks_per_s = clock_ticks_per_s();
    let mut peak: BTreeMap<u32, (String, f64)> = BTreeMap::new();
    // Per process, (steps, CPU ms) at its first sample past the warm-up and at its last (processes end at
    // different moments: each counts over its own span).
    type Reading = (u64, f64);
    let mut spans: BTreeMap<u32, (Reading, Reading)> = BTreeMap::new();
    let mut last_steps = 0;
    let mut host: Option<(HostCpu, HostCpu)> = None;
    while !done.load(Ordering::Relaxed) {
        let steps = count_lines(&watch.timeline);
        // Once the steps stop advancing, the readings stop too.
        let advanced = steps > last_steps;
        last_steps = last_steps.max(steps);
        if let Some(now) = (steps > WARM_UP_STEPS && advanced).then(host_cpu).flatten() {
            host.get_or_insert((now, now)).1 = now;
        }
        for (pid, kind, proc_dir) in watched(watch) {
            if let Some(mb) = rss_mb(&proc_dir) {
                let e = peak.entry(pid).or_insert((kind, 0.0));
                e.1 = e.1.max(mb);
            }
            if let Some(ms) = cpu_ms(&proc_dir, ticks_per_s)
                && steps > WARM_UP_STEPS
                && advanced
            {
                spans.entry(pid).or_insert(((steps, ms), (steps, ms))).1 = (steps, ms);
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut by_kind: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (kind, mb) in peak.values() {
        by_kind.entry(kind.clone()).or_default().push(*mb);
    }
    let rss_mb = by_kind.into_iter().map(|(k, v)| (k, Percentiles::of(v).median)).collect();
    let mut cpu_ms_per_step = BTreeMap::new();
    for (pid, ((s0, c0), (s1, c1))) in spans {
        let Some((kind, _)) = peak.get(&pid) else { continue };
        if s1 > s0 {
            *cpu_ms_per_step.entry(kind.clone()).or_insert(0.0) += (c1 - c0) / (s1 - s0) as f64;
        }
    }
    ProcessCost { rss_mb, cpu_ms_per_step, host_cpu_stolen: host.and_then(|(a, b)| stolen_share(a, b)) }
}

/// The host's CPU time stolen and in all, in clock ticks since boot (`/proc/stat`'s `cpu` line).
#[derive(Debug, Clone, Copy, PartialEq)]
struct HostCpu {
    steal: u64,
    total: u64,
}

fn host_cpu() -> Option<HostCpu> {
    parse_host_cpu(&std::fs::read_to_string("/proc/stat").ok()?)
}

/// `cpu  user nice system idle iowait irq softirq steal guest guest_nice`: guest time is already inside user
/// and nice, so the total is the first eight.
fn parse_host_cpu(stat: &str) -> Option<HostCpu> {
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    let ticks: Vec<u64> = line.split_whitespace().skip(1).map(|f| f.parse().ok()).collect::<Option<_>>()?;
    Some(HostCpu { steal: *ticks.get(7)?, total: ticks.iter().take(8).sum() })
}

fn stolen_share(from: HostCpu, to: HostCpu) -> Option<f64> {
    let total = to.total.checked_sub(from.total).filter(|t| *t > 0)?;
    Some(to.steal.saturating_sub(from.steal) as f64 / total as f64)
}

/// `(pid, kind, /proc/<pid>)` of the watched processes alive now.
fn watched(watch: &Watch) -> Vec<(u32, String, PathBuf)> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else { return out };
    for entry in entries.flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|p| p.parse::<u32>().ok()) else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmdline.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        let kind = if pid == watch.launcher {
            "launcher".to_string()
        } else if args.iter().any(|a| a == watch.marker) {
            Path::new(&args[0]).file_name().map_or("?".into(), |n| n.to_string_lossy().into_owned())
        } else {
            continue;
        };
        out.push((pid, kind, entry.path()));
    }
    out
}

fn count_lines(path: &Path) -> u64 {
    std::fs::read(path).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count() as u64)
}

/// VmRSS of /proc/<pid>, MB.
fn rss_mb(proc_dir: &Path) -> Option<f64> {
    let status = std::fs::read_to_string(proc_dir.join("status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// utime + stime of /proc/<pid>/stat, ms.
fn cpu_ms(proc_dir: &Path, ticks_per_s: f64) -> Option<f64> {
    let stat = std::fs::read_to_string(proc_dir.join("stat")).ok()?;
    // The command name (field 2) may hold spaces: count fields after its closing parenthesis.
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let (user, system): (f64, f64) = (fields.get(11)?.parse().ok()?, fields.get(12)?.parse().ok()?);
    Some((user + system) * 1e3 / ticks_per_s)
}

fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf only reads a system constant.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if ticks > 0 { ticks as f64 } else { 100.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    #[test]
    fn the_hosts_stolen_share_is_read_from_proc_stat() {
        let a = parse_host_cpu("cpu  100 0 20 800 10 0 5 65 0 0\ncpu0 50 0 10 400 5 0 2 30 0 0\n").unwrap();
        assert_eq!(a, HostCpu { steal: 65, total: 1000 });
        let b = parse_host_cpu("cpu  250 0 50 950 10 0 5 135 40 0\n").unwrap();
        // 400 ticks later, 70 of them stolen; the guest column is not added again.
        assert!((stolen_share(a, b).unwrap() - 70.0 / 400.0).abs() < 1e-12);
        assert_eq!(stolen_share(a, a), None, "no time passed");
        assert_eq!(parse_host_cpu("cpu  1 2 3 4\n"), None, "a kernel without the steal field");
        assert_eq!(parse_host_cpu("intr 1 2\n"), None);
        // This host's own file parses.
        assert!(host_cpu().is_some_and(|h| h.total > 0));
    }

    #[test]
    fn the_runs_processes_are_found_by_their_run_file_and_their_cpu_counted_per_step() {
        let dir = std::env::temp_dir().join(format!("convcao-scale-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let marker = dir.join("swarm.toml").display().to_string();
        let timeline = dir.join("sim-steps.jsonl");
        // A busy marked process, and a "timeline" that gains a line every 50 ms.
        let busy = "i=0; while [ $i -lt 1000000 ]; do i=$((i+1)); done";
        let mut child = Command::new("sh").args(["-c", busy, &marker]).spawn().unwrap();
        let done = AtomicBool::new(false);
        let watch = Watch { marker: &marker, launcher: u32::MAX, timeline: timeline.clone() };
        let cost = std::thread::scope(|s| {
            let sampler = s.spawn(|| sample(&watch, &done));
            let mut lines = String::new();
            while child.try_wait().unwrap().is_none() {
                lines.push_str("{}\n");
                std::fs::write(&timeline, &lines).unwrap();
                std::thread::sleep(Duration::from_millis(50));
            }
            done.store(true, Ordering::Relaxed);
            sampler.join().unwrap()
        });
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(cost.rss_mb.get("sh").is_some_and(|mb| *mb > 0.0), "{cost:?}");
        assert_eq!(cost.rss_mb.len(), 1, "only the marked process: {cost:?}");
        // The loop keeps a core busy: CPU time is counted for it (how much per "step" depends on how loaded the
        // machine is, so only its presence is asserted).
        let cpu = cost.cpu_ms_per_step.get("sh").copied().unwrap_or(0.0);
        assert!(cpu > 0.0 && cpu.is_finite(), "{cost:?}");
    }

    #[test]
    fn work_after_the_last_step_is_not_counted_as_the_steps_cost() {
        let dir = std::env::temp_dir().join(format!("convcao-scale-after-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let marker = dir.join("swarm.toml").display().to_string();
        let timeline = dir.join("sim-steps.jsonl");
        // One process, idle while the steps run, then busy after the last one (like the launcher drawing its
        // pictures): it waits for the file `<marker>.go`.
        let script = "while [ ! -e \"$0.go\" ]; do sleep 0.02; done; i=0; while [ $i -lt 300000 ]; do i=$((i+1)); done";
        let mut child = Command::new("sh").args(["-c", script, &marker]).spawn().unwrap();
        let done = AtomicBool::new(false);
        let watch = Watch { marker: &marker, launcher: u32::MAX, timeline: timeline.clone() };
        let cost = std::thread::scope(|s| {
            let sampler = s.spawn(|| sample(&watch, &done));
            let mut lines = String::new();
            for _ in 0..(WARM_UP_STEPS + 20) {
                lines.push_str("{}\n");
                std::fs::write(&timeline, &lines).unwrap();
                std::thread::sleep(Duration::from_millis(30));
            }
            std::fs::write(format!("{marker}.go"), "").unwrap();
            child.wait().unwrap();
            done.store(true, Ordering::Relaxed);
            sampler.join().unwrap()
        });
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(cost.rss_mb.contains_key("sh"), "the process was watched: {cost:?}");
        // Its busy loop came after the last step: none of it is a step's cost.
        let cpu = cost.cpu_ms_per_step.get("sh").copied().unwrap_or(0.0);
        assert!(cpu < 2.0, "{cost:?}");
    }
}
