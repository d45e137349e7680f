//! The convergence test bed: how much of the reference optimum each method reaches, per seed, and the mean
//! J(k) curve. See `convcao_evaluation::testbed` for the problem.
//!
//! ```text
//! cargo run --release -p convcao-evaluation --example testbed -- --seeds 0..20 --csv jk.csv
//! ```

use clap::Parser;
use convcao_evaluation::testbed::{TestbedConfig, compare, standard_methods};
use std::ops::Range;
use std::process::ExitCode;

/// Runs the in-process convergence test bed (Algorithms 1 + 2 against baselines) and prints the per-seed table
/// of the fraction of the optimum reached (mean J of the last 50 steps ÷ optimum) and the mean J(k) curve.
#[derive(Parser)]
#[command(about, long_about = None)]
struct Cli {
    /// World seeds, as a half-open range A..B.
    #[arg(long, default_value = "0..20", value_parser = parse_range)]
    seeds: Range<u64>,
    /// Swarm size (and number of object clusters).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=64))]
    uavs: u64,
    /// Steps per run.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u64).range(60..=100_000))]
    steps: u64,
    /// Print the J(k) curve every this many steps.
    #[arg(long, default_value_t = 25)]
    every: usize,
    /// Also write the mean J(k)/optimum curves to this CSV file.
    #[arg(long)]
    csv: Option<std::path::PathBuf>,
    /// Print only one JSON object keyed by method name, each with the mean, min and max fraction of the
    /// optimum over the seeds (the shipped default under `"default"`).
    #[arg(long)]
    json: bool,
    /// Worker threads (the result does not depend on it).
    #[arg(long, default_value_t = std::thread::available_parallelism().map_or(1, |n| n.get()))]
    threads: usize,
}

fn parse_range(s: &str) -> Result<Range<u64>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("expected A..B, got {s:?}"))?;
    let (a, b): (u64, u64) =
        (a.parse().map_err(|e| format!("{a:?}: {e}"))?, b.parse().map_err(|e| format!("{b:?}: {e}"))?);
    if a >= b {
        return Err(format!("empty range {s:?}"));
    }
    Ok(a..b)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let config = TestbedConfig { uavs: cli.uavs as usize, steps: cli.steps, ..Default::default() };
    let seeds: Vec<u64> = cli.seeds.collect();
    eprintln!("test bed: {} UAVs, {} steps, {} seeds…", config.uavs, config.steps, seeds.len());
    let c = compare(config, &seeds, &standard_methods(config.steps), cli.threads);
    if cli.json {
        println!("{}", c.summary_json());
        return ExitCode::SUCCESS;
    }
    println!("fraction of the reference optimum (mean J of the last 50 steps / optimum):\n{}", c.table());
    println!("seeds short of the optimum, by band:\n{}", c.bands());
    println!("mean J(k) / optimum:\n{}", c.curve_table(cli.every));
    if let Some(path) = cli.csv {
        if let Err(e) = std::fs::write(&path, c.curves_csv()) {
            eprintln!("cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!("wrote {}", path.display());
    }
    ExitCode::SUCCESS
}
