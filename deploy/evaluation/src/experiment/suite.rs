//! Suites of conditions, and running them: every (condition, seed) run on one of two worker threads (each
//! with its own detector session), the longest first, with a progress bar. A run leaves
//! `runs/<condition>/seed-<s>/run.jsonl` and `swarm.toml` (replayable with `swarm replay`); a run whose log is
//! complete is not run again, so an interrupted suite resumes where it stopped — provided it was flown from the
//! run file the suite would fly it with now; a run flown from another (another `--config`, a default changed
//! since) stops the suite with the first difference, rather than mixing its result with the new ones.

use super::Condition;
use anyhow::{Context, anyhow, bail};
use convcao_coordinator::runlog::{RunLog, StepRecord};
use convcao_in_process::{Policy, SharedDetector, fly};
use convcao_run_file::SwarmFile;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::mpsc;

/// The named suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suite {
    /// The paper's evaluation: areas #1–#3 with 4 UAVs over 200 steps, 40 seeds for ConvCAO, stay, random
    /// walk and ConvCAO in the paper's form; semi-exhaustive on 10 seeds of each area; 2, 3, 5 and 6 UAVs over
    /// area #1 on 20 seeds.
    Paper,
    /// Every figure and the report in a few minutes: the same conditions on 2 seeds and 40 steps
    /// (semi-exhaustive on one seed of area #1).
    Quick,
    /// Limited communication: the decentralised swarm with radio ranges of 20, 40, 80 and 160 m and unlimited,
    /// against the central swarm on the same seeds: 4 and 8 UAVs over areas #1 and #2, 20 seeds, 200 steps.
    CommRange,
}

/// The radio ranges of [`Suite::CommRange`], metres.
pub const COMM_RANGES_M: [u32; 4] = [20, 40, 80, 160];

impl std::str::FromStr for Suite {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Suite::Paper),
            "quick" => Ok(Suite::Quick),
            "comm-range" => Ok(Suite::CommRange),
            _ => Err(format!("{s:?} is not a suite: paper, quick or comm-range")),
        }
    }
}

impl Suite {
    pub fn conditions(self) -> Vec<Condition> {
        let (steps, seeds, semi, sizes) = match self {
            Suite::Paper => (200, 40, [10, 10, 10], 20),
            Suite::Quick => (40, 2, [1, 0, 0], 2),
            Suite::CommRange => return comm_range_conditions(),
        };
        let mut out = Vec::new();
        for area in 1..=3u8 {
            for policy in [Policy::ConvCao, Policy::Stay, Policy::RandomWalk, Policy::ConvCaoPaper] {
                out.push(Condition::new(policy, area, 4, steps, (0..seeds).collect()));
            }
            let n = semi[area as usize - 1];
            if n > 0 {
                out.push(Condition::new(Policy::SemiExhaustive, area, 4, steps, (0..n).collect()));
            }
        }
        let sizes_flown = if self == Suite::Paper { vec![2, 3, 5, 6] } else { vec![2, 3] };
        for uavs in sizes_flown {
            out.push(Condition::new(Policy::ConvCao, 1, uavs, steps, (0..sizes).collect()));
        }
        out
    }
}

fn comm_range_conditions() -> Vec<Condition> {
    let seeds: Vec<u64> = (0..20).collect();
    let mut out = Vec::new();
    for area in [1, 2] {
        for uavs in [4, 8] {
            out.push(Condition::new(Policy::ConvCao, area, uavs, 200, seeds.clone()));
            out.push(Condition::new(Policy::ConvCaoDecentralised, area, uavs, 200, seeds.clone()));
            for r in COMM_RANGES_M {
                let limited = Condition::new(Policy::ConvCaoDecentralised, area, uavs, 200, seeds.clone());
                out.push(Condition { comm_range_m: Some(r), ..limited });
            }
        }
    }
    out
}

/// One run to do.
#[derive(Debug, Clone)]
struct Job {
    condition: Condition,
    seed: u64,
}

impl Job {
    /// Renders and detections per step, for ordering the longest first.
    fn cost(&self) -> u64 {
        let per_step = if self.condition.policy == Policy::SemiExhaustive { 61 } else { 1 };
        per_step * self.condition.uavs as u64 * self.condition.steps
    }
}

/// Where a run's files are.
pub fn run_dir(out: &Path, condition: &Condition, seed: u64) -> PathBuf {
    out.join("runs").join(condition.id()).join(format!("seed-{seed}"))
}

/// The run file of one run: `base` with the condition's area, swarm size, steps and the seed.
pub fn run_file(base: &SwarmFile, condition: &Condition, seed: u64) -> SwarmFile {
    let mut file = base.clone();
    file.run.name = format!("{}-s{seed}", condition.id());
    file.run.area = condition.area;
    file.run.uavs = condition.uavs;
    file.run.steps = condition.steps;
    file.run.seed = seed;
    match condition.policy {
        Policy::ConvCaoPaper => {
            file.coordinator = convcao_score::ContributionConfig::paper();
            file.algorithm = convcao_agent::CaoParams::paper();
        }
        Policy::ConvCaoDecentralised => file.coordination.mode = convcao_agent::peers::CoordinationMode::Decentralised,
        _ => {}
    }
    if let Some(r) = condition.comm_range_m {
        file.coordination.comm_range_m = Some(r as f64);
    }
    file
}

/// The records of a finished run, if its log is complete.
pub fn finished(out: &Path, condition: &Condition, seed: u64) -> Option<Vec<StepRecord>> {
    let records = RunLog::read(&run_dir(out, condition, seed).join("run.jsonl")).ok()?;
    (records.len() as u64 == condition.steps).then_some(records)
}

/// Whether the run is finished under `out`, flown from the run file `base` gives it; an error if it was flown
/// from another file.
fn finished_from(out: &Path, base: &SwarmFile, condition: &Condition, seed: u64) -> anyhow::Result<bool> {
    if finished(out, condition, seed).is_none() {
        return Ok(false);
    }
    let expected = run_file(base, condition, seed);
    let path = run_dir(out, condition, seed).join("swarm.toml");
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let stored: SwarmFile = convcao_process::config::parse(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if stored != expected {
        let now = expected.to_toml();
        let difference = text
            .lines()
            .zip(now.lines())
            .find(|(then, now)| then != now)
            .map_or_else(|| "in their length".to_string(), |(then, now)| format!("`{then}` there, `{now}` now"));
        bail!(
            "{} was flown from another run file than this suite flies (first difference: {difference}); delete \
             that run or choose another --out",
            path.parent().unwrap_or(out).display()
        );
    }
    Ok(true)
}

/// Runs every run of `conditions` not already finished under `out`, on `workers` threads; returns how many
/// it ran.
pub fn execute(
    base: &SwarmFile,
    conditions: &[Condition],
    out: &Path,
    workers: usize,
    progress: bool,
) -> anyhow::Result<usize> {
    for c in conditions {
        run_file(base, c, c.seeds.first().copied().unwrap_or(0))
            .validate()
            .with_context(|| format!("condition {}", c.id()))?;
    }
    let mut jobs = Vec::new();
    for c in conditions {
        for &seed in &c.seeds {
            if !finished_from(out, base, c, seed)? {
                jobs.push(Job { condition: c.clone(), seed });
            }
        }
    }
    let total: u64 = conditions.iter().map(|c| c.seeds.len() as u64).sum();
    let done_before = total - jobs.len() as u64;
    jobs.sort_by_key(|j| std::cmp::Reverse(j.cost()));
    let work: u64 = jobs.iter().map(Job::cost).sum();
    let bar = if progress { ProgressBar::new(work.max(1)) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] [{bar:40}] {percent}%  eta {eta}  {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    let mut finished_runs = done_before;
    bar.set_message(format!("{finished_runs}/{total} runs"));
    let queue = Mutex::new(jobs.into_iter().collect::<VecDeque<_>>());
    let (tx, rx) = mpsc::channel::<(Job, anyhow::Result<()>)>();
    std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..workers.max(1) {
            let (tx, queue) = (tx.clone(), &queue);
            scope.spawn(move || {
                let detector = match SharedDetector::load(base) {
                    Ok(d) => d,
                    Err(e) => {
                        if let Some(job) = queue.lock().expect("queue").pop_front() {
                            let _ = tx.send((job, Err(e)));
                        }
                        return;
                    }
                };
                loop {
                    let Some(job) = queue.lock().expect("queue").pop_front() else { return };
                    let result = one(base, &job, out, &detector);
                    let failed = result.is_err();
                    if tx.send((job, result)).is_err() || failed {
                        return;
                    }
                }
            });
        }
        drop(tx);
        for (job, result) in rx {
            if let Err(e) = result {
                queue.lock().expect("queue").clear();
                bar.abandon();
                return Err(e.context(format!("run {} seed {}", job.condition.id(), job.seed)));
            }
            finished_runs += 1;
            bar.inc(job.cost());
            bar.set_message(format!("{finished_runs}/{total} runs"));
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    if finished_runs != total {
        bail!("{} of {total} runs did not finish", total - finished_runs);
    }
    Ok((total - done_before) as usize)
}

/// One run, its log written whole (to a temporary file first, so that a log that exists is complete).
fn one(base: &SwarmFile, job: &Job, out: &Path, detector: &SharedDetector) -> anyhow::Result<()> {
    let file = run_file(base, &job.condition, job.seed);
    let records = fly(&file, job.condition.policy, detector)?;
    let dir = run_dir(out, &job.condition, job.seed);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(dir.join("swarm.toml"), file.to_toml())?;
    let mut text = String::new();
    for r in &records {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    let partial = dir.join("run.jsonl.partial");
    std::fs::write(&partial, text).with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, dir.join("run.jsonl"))?;
    Ok(())
}
