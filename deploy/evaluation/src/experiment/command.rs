//! `swarm experiment`: a named suite (the paper's evaluation, or a quick one) or a single condition, run
//! in-process and written out as per-run logs, CSVs, `summary.json`, the figures and `REPORT.md`.

use super::report::{self, ConditionRuns};
use super::suite::{self, Suite};
use super::{Condition, plots};
use super::{against, against_plot, reuse};
use anyhow::{Context, bail};
use convcao_agent::peers::Neighbourhood;
use convcao_in_process::Policy;
use convcao_run_file::SwarmFile;
use std::path::{Path, PathBuf};

/// What `swarm experiment` flies and where it writes (the command line's options, checked there).
#[derive(Debug, Clone)]
pub struct ExperimentOptions {
    /// A named suite, or …
    pub suite: Option<Suite>,
    /// … a single condition: this policy on `area` with `uavs` for `steps` over `seeds`.
    pub policy: Option<Policy>,
    pub area: u8,
    pub uavs: u32,
    pub steps: u64,
    pub seeds: Vec<u64>,
    /// The run file every run starts from (its [run] section is set per run); `None`: the defaults.
    pub config: Option<PathBuf>,
    /// Output directory; finished runs in it are not run again.
    pub out: PathBuf,
    /// An earlier suite's j.csv whose baselines' runs are taken once each one's first seed reproduces.
    pub reuse: Option<PathBuf>,
    /// An earlier experiment's j.csv (or its directory) to pair every condition's runs with, seed by seed.
    pub against: Option<PathBuf>,
    /// Over the run file's `[coordination]`: whose reports an agent scores with, and the radio range.
    pub neighbours: Option<Neighbourhood>,
    pub comm_range_m: Option<f64>,
    /// Worker threads, one run each at a time.
    pub workers: usize,
    pub quiet: bool,
}

/// A list of seeds as the command line gives it: `0,3,7` or `0..10` (end excluded).
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let seeds: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|e| format!("{a:?}: {e}"))?,
            b.trim().parse().map_err(|e| format!("{b:?}: {e}"))?,
        );
        if b <= a || b - a > 100_000 {
            return Err(format!("{s:?} is not a range of 1 to 100000 seeds"));
        }
        (a..b).collect()
    } else {
        s.split(',').map(|v| v.trim().parse::<u64>().map_err(|e| format!("{v:?}: {e}"))).collect::<Result<_, _>>()?
    };
    if seeds.is_empty() {
        return Err("no seed".into());
    }
    Ok(seeds)
}

pub fn run(args: &ExperimentOptions) -> anyhow::Result<()> {
    let mut base = SwarmFile::load_or_default(args.config.as_deref())?;
    base.resolve_model_path()?;
    if let Some(n) = args.neighbours {
        base.coordination.neighbours = n;
    }
    if let Some(r) = args.comm_range_m {
        base.coordination.comm_range_m = Some(r);
    }
    let conditions = match (args.suite, args.policy) {
        (Some(suite), _) => suite.conditions(),
        (None, Some(policy)) => {
            vec![Condition::new(policy, args.area, args.uavs, args.steps, args.seeds.clone())]
        }
        (None, None) => bail!("give --suite or --policy"),
    };
    // Read first, so that a wrong path fails before hours of flying, not after.
    let against = args.against.as_deref().map(against_file).map(|p| reuse::read(&p).map(|s| (p, s))).transpose()?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let started = std::time::Instant::now();
    let (workers, progress) = (args.workers, !args.quiet);
    // The reused conditions' first seeds are flown in the same pool as everything else (longest first); the
    // check comes after, and a failed check leaves the other runs finished under --out for the next try.
    let (stored, reused) = match &args.reuse {
        Some(path) => plan_reuse(path, &conditions)?,
        None => (reuse::Stored::new(), Vec::new()),
    };
    if args.reuse.is_none() {
        refuse_resuming_reused(&args.out, &conditions)?;
    }
    let checks: Vec<Condition> =
        reused.iter().map(|c| Condition { seeds: c.seeds[..1].to_vec(), ..c.clone() }).collect();
    // Seeds of a reused condition that the file lacks (a suite given more seeds of a baseline) are flown here.
    let topped_up: Vec<Condition> = reused
        .iter()
        .map(|c| Condition { seeds: reuse::missing_seeds(c, &stored), ..c.clone() })
        .filter(|c| !c.seeds.is_empty())
        .collect();
    let flown: Vec<Condition> = conditions.iter().filter(|c| !reused.contains(c)).cloned().collect();
    let ran = suite::execute(&base, &[&flown[..], &checks[..], &topped_up[..]].concat(), &args.out, workers, progress)?;
    if let Some(path) = &args.reuse {
        reuse::check(&report::load(&args.out, &checks)?, &stored)
            .map_err(|e| anyhow::anyhow!("--reuse {}: {e}", path.display()))?;
        record_reused(&args.out, path, &reused)?;
    }
    let mut flown_runs = report::load(&args.out, &flown)?.into_iter();
    let mut topped_up_runs: std::collections::BTreeMap<String, ConditionRuns> =
        report::load(&args.out, &topped_up)?.into_iter().map(|r| (r.condition.id(), r)).collect();
    let all: Vec<ConditionRuns> = conditions
        .iter()
        .map(|c| {
            if !reused.contains(c) {
                return flown_runs.next();
            }
            let mut runs = reuse::runs_of(c, &stored);
            if let Some(flown_here) = topped_up_runs.remove(&c.id()) {
                runs.runs.extend(flown_here.runs);
                runs.runs.sort_by_key(|r| r.seed);
            }
            Some(runs)
        })
        .collect::<Option<_>>()
        .context("a condition's runs went missing")?;
    let note = args.reuse.as_ref().map(|path| reuse_note(path, &reused, &topped_up));
    write_results(&args.out, &all, args.suite.is_some(), note.as_deref())?;
    let total: usize = all.iter().map(|c| c.runs.len()).sum();
    let added: usize = topped_up.iter().map(|c| c.seeds.len()).sum();
    let taken: usize = reused.iter().map(|c| c.seeds.len()).sum::<usize>() - added;
    let reuse = if reused.is_empty() {
        String::new()
    } else {
        format!(", {taken} taken from the file, checked against {} of them flown here", checks.len())
    };
    let asked: usize = flown.iter().chain(&checks).chain(&topped_up).map(|c| c.seeds.len()).sum();
    println!(
        "{total} runs ({ran} run now, {} found finished{reuse}) in {:.0} s; results in {}",
        asked - ran,
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    if args.suite.is_none() {
        for c in &all {
            let (m, sd) = c.final_j();
            println!(
                "{}: final J {m:.2} ± {sd:.2} over {} runs, climb {:.2}",
                c.condition.id(),
                c.runs.len(),
                c.climb_ratio()
            );
        }
    }
    if let Some((path, stored)) = against {
        compare(&args.out, &path, &all, &stored)?;
    }
    Ok(())
}

/// `--against` names a j.csv or a directory holding one.
fn against_file(path: &Path) -> PathBuf {
    if path.is_dir() { path.join(reuse::FILE) } else { path.to_owned() }
}

/// Prints each condition against its runs in `path` and writes them to `against.json`, and the seeds' final J
/// to `against.png`.
fn compare(out: &Path, path: &Path, all: &[ConditionRuns], stored: &reuse::Stored) -> anyhow::Result<()> {
    let (paired, alone) = against::pair_all(all, stored);
    if !paired.is_empty() {
        println!("against {}:", path.display());
    }
    for p in &paired {
        println!("  {p}");
    }
    for id in &alone {
        eprintln!("--against {}: no runs there to pair {id} with", path.display());
    }
    let file = out.join("against.json");
    let json = serde_json::json!({ "against": path.display().to_string(), "pairings": paired, "unpaired": alone });
    std::fs::write(&file, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", file.display()))?;
    let (here, there) = (dir_name(out), dir_name(path.parent().unwrap_or(path)));
    if let Some(picture) = against_plot::picture(&paired, against_plot::Sides { here: &here, there: &there })? {
        let png = out.join("against.png");
        picture.save_png(&png).with_context(|| format!("cannot write {}", png.display()))?;
        println!("  seed by seed: {}", png.display());
    }
    if paired.is_empty() {
        bail!(
            "--against {}: none of these conditions has runs there of the same length (the same condition, or for a \
             single condition the one other policy on its area and swarm size)",
            path.display()
        );
    }
    Ok(())
}

/// A directory's own name for a picture's title (`out-base`, not `/tmp/sw/out-base`; for `.` or the parent of a
/// bare `j.csv`, the current directory's name), or the path as given where it has none (`/`).
fn dir_name(dir: &Path) -> String {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let full = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_owned());
    full.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Where an output directory records the conditions whose runs came from a `--reuse` file: they have no run
/// directory of their own past the first seed, so resuming without `--reuse` would fly all of them again.
const REUSE_RECORD: &str = "reused-from.txt";

/// Refuses to resume `out` without `--reuse` when the runs of a condition asked for again were taken from a
/// file (hours of flying a user did not ask for).
fn refuse_resuming_reused(out: &Path, conditions: &[Condition]) -> anyhow::Result<()> {
    let Ok(text) = std::fs::read_to_string(out.join(REUSE_RECORD)) else { return Ok(()) };
    let mut lines = text.lines();
    let from = lines.next().unwrap_or("");
    let ids: Vec<&str> = lines.collect();
    let taken: Vec<String> = conditions.iter().map(|c| c.id()).filter(|id| ids.contains(&id.as_str())).collect();
    if !taken.is_empty() {
        bail!(
            "{} holds the runs of {} taken from {from} (`--reuse`), not flown here: without it they would all be \
             flown again. Pass `--reuse {from}` again, or choose another --out",
            out.display(),
            taken.join(", ")
        );
    }
    Ok(())
}

/// Records, once their check has passed, the conditions this invocation took from `path`.
fn record_reused(out: &Path, path: &Path, reused: &[Condition]) -> anyhow::Result<()> {
    let record = out.join(REUSE_RECORD);
    let ids: Vec<String> = reused.iter().map(|c| c.id()).collect();
    std::fs::write(&record, format!("{}\n{}\n", path.display(), ids.join("\n")))
        .with_context(|| format!("cannot write {}", record.display()))
}

/// The stored runs of `path`, and the conditions it lets this experiment reuse (at least one).
fn plan_reuse(path: &Path, conditions: &[Condition]) -> anyhow::Result<(reuse::Stored, Vec<Condition>)> {
    let stored = reuse::read(path)?;
    let reused: Vec<Condition> = reuse::reusable(conditions, &stored).into_iter().cloned().collect();
    if reused.is_empty() {
        bail!("--reuse {}: it holds the first seed of none of these conditions' baselines", path.display());
    }
    let (n, plural) = (reused.len(), if reused.len() == 1 { "condition" } else { "conditions" });
    eprintln!("reusing {n} {plural} from {} once each one's first seed, flown again, gives the same J", path.display());
    Ok((stored, reused))
}

/// What REPORT.md says of the reused conditions, and of the seeds the file lacked and that were flown here.
fn reuse_note(path: &Path, reused: &[Condition], topped_up: &[Condition]) -> String {
    let ids: Vec<String> = reused.iter().map(|c| format!("`{}`", c.id())).collect();
    let mut note = format!(
        "The runs of {} were taken from an earlier suite's `{}` (`--reuse`) after each condition's first seed, flown \
         again by this code, gave the same J(k) at every step, bit for bit; only those check runs have logs under `runs/`.",
        ids.join(", "),
        path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
    );
    for c in topped_up {
        let seeds: Vec<String> = c.seeds.iter().map(u64::to_string).collect();
        note.push_str(&format!(
            " The file held no run of `{}` for seed{} {}: flown here, with their logs under `runs/`.",
            c.id(),
            if c.seeds.len() == 1 { "" } else { "s" },
            seeds.join(", ")
        ));
    }
    note
}

/// The CSVs, `summary.json`, the figures and (for a suite) `REPORT.md`.
fn write_results(out: &Path, all: &[ConditionRuns], suite: bool, reuse_note: Option<&str>) -> anyhow::Result<()> {
    let write = |name: &str, text: String| {
        std::fs::write(out.join(name), text).with_context(|| format!("cannot write {}", out.join(name).display()))
    };
    write("final.csv", report::final_csv(all))?;
    write("curves.csv", report::curves_csv(all))?;
    write(reuse::FILE, reuse::j_csv(all))?;
    let conditions: serde_json::Map<String, serde_json::Value> = all
        .iter()
        .map(|c| {
            let finals: serde_json::Map<String, serde_json::Value> =
                c.runs.iter().map(|r| (r.seed.to_string(), serde_json::json!(r.final_j))).collect();
            let (m, s) = c.final_j();
            (
                c.condition.id(),
                serde_json::json!({ "condition": c.condition, "final_j": finals, "mean_final_j": m, "std_final_j": s }),
            )
        })
        .collect();
    let mut summary = serde_json::to_value(report::area_figures(all))?;
    if let [only] = all {
        // A single condition: its final J per seed at the top.
        summary["final_j"] = only.runs.iter().map(|r| (r.seed.to_string(), serde_json::json!(r.final_j))).collect();
    }
    summary["conditions"] = serde_json::Value::Object(conditions);
    write("summary.json", serde_json::to_string_pretty(&summary)? + "\n")?;
    let figures = plots::all(out, all)?;
    if suite {
        write("REPORT.md", super::report_md::render(all, reuse_note, &figures))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_is_named_by_its_last_component_even_when_given_as_dot_or_empty() {
        assert_eq!(dir_name(Path::new("/no/such/out-base")), "out-base", "not there: named as given");
        let here = std::env::current_dir().unwrap();
        let own = here.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(dir_name(Path::new(".")), own);
        // The parent of a bare `j.csv` is the empty path.
        assert_eq!(dir_name(Path::new("j.csv").parent().unwrap()), own);
        assert_eq!(dir_name(Path::new("/")), "/");
    }
}
