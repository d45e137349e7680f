//! Comparing methods over many seeds: the per-seed table and the mean J(k) curve.

use super::{Method, TestbedConfig, World, reference_optimum, run};
use std::fmt::Write;

/// Steps at the end of a run whose mean J is compared with the optimum.
pub const TAIL_STEPS: usize = 50;

/// One seed's optimum and, per method, the fraction of it reached.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedRow {
    pub seed: u64,
    pub optimum: f64,
    pub fractions: Vec<f64>,
}

/// The outcome of [`compare`].
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub methods: Vec<String>,
    pub rows: Vec<SeedRow>,
    /// Per method, mean over seeds of J(k)/optimum.
    pub curves: Vec<Vec<f64>>,
}

/// Runs every method on every seed, seeds spread over `threads` threads (the result does not depend on it).
pub fn compare(config: TestbedConfig, seeds: &[u64], methods: &[(&str, Method)], threads: usize) -> Comparison {
    let threads = threads.clamp(1, seeds.len().max(1));
    let one = |seed: u64| -> (SeedRow, Vec<Vec<f64>>) {
        let world = World::generate(config, seed);
        let optimum = reference_optimum(&world);
        let runs: Vec<_> = methods.iter().map(|(_, p)| run(&world, *p)).collect();
        let fractions = runs.iter().map(|r| r.tail_mean(TAIL_STEPS) / optimum).collect();
        let curves = runs.iter().map(|r| r.j.iter().map(|j| j / optimum).collect()).collect();
        (SeedRow { seed, optimum, fractions }, curves)
    };
    let mut results: Vec<(SeedRow, Vec<Vec<f64>>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let mine: Vec<u64> = seeds.iter().copied().skip(t).step_by(threads).collect();
                s.spawn(move || mine.into_iter().map(one).collect::<Vec<_>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("test-bed thread panicked")).collect()
    });
    results.sort_by_key(|(row, _)| seeds.iter().position(|&s| s == row.seed));
    let steps = config.steps as usize;
    let mut curves = vec![vec![0.0; steps]; methods.len()];
    for (_, per_method) in &results {
        for (acc, curve) in curves.iter_mut().zip(per_method) {
            for (a, v) in acc.iter_mut().zip(curve) {
                *a += v / results.len() as f64;
            }
        }
    }
    Comparison {
        methods: methods.iter().map(|(n, _)| n.to_string()).collect(),
        rows: results.into_iter().map(|(row, _)| row).collect(),
        curves,
    }
}

impl Comparison {
    fn column(&self, p: usize) -> impl Iterator<Item = f64> + '_ {
        self.rows.iter().map(move |r| r.fractions[p])
    }

    pub fn mean(&self, p: usize) -> f64 {
        self.column(p).sum::<f64>() / self.rows.len().max(1) as f64
    }

    pub fn min(&self, p: usize) -> f64 {
        self.column(p).fold(f64::INFINITY, f64::min)
    }

    pub fn max(&self, p: usize) -> f64 {
        self.column(p).fold(f64::NEG_INFINITY, f64::max)
    }

    /// `{"<method>": {"mean": …, "min": …, "max": …}, …}`: each method's fraction of the optimum over the seeds.
    pub fn summary_json(&self) -> String {
        let map: serde_json::Map<String, serde_json::Value> = (0..self.methods.len())
            .map(|p| {
                let stats = serde_json::json!({ "mean": self.mean(p), "min": self.min(p), "max": self.max(p) });
                (self.methods[p].clone(), stats)
            })
            .collect();
        serde_json::Value::Object(map).to_string()
    }

    /// Per method, the seeds that fall short: below 0.6 of the optimum (the ≈ 0.45 band: a hot spot unseen and
    /// a UAV wasted) and within [0.6, 0.9) (the ≈ 0.75 band), one line per method.
    pub fn bands(&self) -> String {
        let mut out = String::new();
        for (p, name) in self.methods.iter().enumerate() {
            let seeds = |lo: f64, hi: f64| -> Vec<String> {
                self.rows.iter().filter(|r| (lo..hi).contains(&r.fractions[p])).map(|r| r.seed.to_string()).collect()
            };
            let _ = writeln!(
                out,
                "{name:>10}: < 0.6 [{}]  0.6–0.9 [{}]",
                seeds(f64::MIN, 0.6).join(" "),
                seeds(0.6, 0.9).join(" ")
            );
        }
        out
    }

    /// The per-seed table with mean, min and max rows.
    pub fn table(&self) -> String {
        let mut out = format!("{:>5} {:>8}", "seed", "optimum");
        for name in &self.methods {
            let _ = write!(out, " {name:>9}");
        }
        out.push('\n');
        for row in &self.rows {
            let _ = write!(out, "{:>5} {:>8.3}", row.seed, row.optimum);
            for f in &row.fractions {
                let _ = write!(out, " {f:>9.3}");
            }
            out.push('\n');
        }
        for (label, stat) in [("mean", Self::mean as fn(&Self, usize) -> f64), ("min", Self::min), ("max", Self::max)] {
            let _ = write!(out, "{label:>5} {:>8}", "");
            for p in 0..self.methods.len() {
                let _ = write!(out, " {:>9.3}", stat(self, p));
            }
            out.push('\n');
        }
        out
    }

    /// The mean J(k)/optimum every `every` steps, and at the last step.
    pub fn curve_table(&self, every: usize) -> String {
        let steps = self.curves.first().map_or(0, Vec::len);
        let mut out = format!("{:>5}", "k");
        for name in &self.methods {
            let _ = write!(out, " {name:>9}");
        }
        out.push('\n');
        let mut ks: Vec<usize> = (0..steps).step_by(every.max(1)).collect();
        if steps > 0 && ks.last() != Some(&(steps - 1)) {
            ks.push(steps - 1);
        }
        for k in ks {
            let _ = write!(out, "{k:>5}");
            for c in &self.curves {
                let _ = write!(out, " {:>9.3}", c[k]);
            }
            out.push('\n');
        }
        out
    }

    /// The curves as CSV: `k,<method>,…`.
    pub fn curves_csv(&self) -> String {
        let mut out = format!("k,{}\n", self.methods.join(","));
        for k in 0..self.curves.first().map_or(0, Vec::len) {
            let values: Vec<String> = self.curves.iter().map(|c| format!("{:.5}", c[k])).collect();
            let _ = writeln!(out, "{k},{}", values.join(","));
        }
        out
    }
}
