//! From the runs to the figures people quote: per condition the final J (mean ± std over runs of the mean J
//! over the last [`FINAL_STEPS`] steps), the climb (last 50 over first 10 steps) and the steps to reach 90 % of
//! the final value; per area the paired ratios of ConvCAO to each baseline (medians of per-seed ratios). Every
//! run of a condition is counted; nothing is filtered.

use super::suite::finished;
use super::{Condition, FINAL_STEPS};
use anyhow::Context;
use convcao_coordinator::runlog::StepRecord;
use convcao_in_process::Policy;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Steps over which the climb's start is measured.
pub const FIRST_STEPS: usize = 10;

/// One finished run, reduced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub seed: u64,
    pub j: Vec<f64>,
    pub final_j: f64,
    pub first_j: f64,
    /// The last 100 poses of every UAV (x, y), for the density figure.
    pub late_poses: Vec<(f64, f64)>,
}

pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

fn std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
}

impl RunSummary {
    pub fn of(seed: u64, records: &[StepRecord]) -> Self {
        let late_from = records.len().saturating_sub(100);
        Self {
            late_poses: records[late_from..].iter().flat_map(|r| r.uavs.iter().map(|u| (u.pose.x, u.pose.y))).collect(),
            ..Self::from_j(seed, records.iter().map(|r| r.j).collect())
        }
    }

    /// A run known only by its J(k) (one reused from an earlier suite): no poses.
    pub fn from_j(seed: u64, j: Vec<f64>) -> Self {
        let tail = |n: usize| &j[j.len().saturating_sub(n)..];
        Self {
            seed,
            final_j: mean(tail(FINAL_STEPS)),
            first_j: mean(&j[..j.len().min(FIRST_STEPS)]),
            late_poses: Vec::new(),
            j,
        }
    }
}

/// A condition's runs.
#[derive(Debug, Clone)]
pub struct ConditionRuns {
    pub condition: Condition,
    pub runs: Vec<RunSummary>,
}

impl ConditionRuns {
    /// Mean and standard deviation of J(k) over the runs, per step.
    pub fn band(&self) -> Vec<(f64, f64)> {
        let steps = self.runs.iter().map(|r| r.j.len()).min().unwrap_or(0);
        (0..steps)
            .map(|k| {
                let v: Vec<f64> = self.runs.iter().map(|r| r.j[k]).collect();
                (mean(&v), std_dev(&v))
            })
            .collect()
    }

    pub fn final_j(&self) -> (f64, f64) {
        let v: Vec<f64> = self.runs.iter().map(|r| r.final_j).collect();
        (mean(&v), std_dev(&v))
    }

    /// The first step at which the 10-step moving mean of the mean curve reaches 90 % of its final value.
    pub fn steps_to_90pct(&self) -> Option<usize> {
        let curve: Vec<f64> = self.band().into_iter().map(|(m, _)| m).collect();
        let target = 0.9 * mean(&curve[curve.len().saturating_sub(FINAL_STEPS)..]);
        (0..curve.len()).find(|&k| mean(&curve[k.saturating_sub(9)..=k]) >= target)
    }

    /// Median over seeds of the last-50 over first-10 ratio.
    pub fn climb_ratio(&self) -> f64 {
        median(self.runs.iter().map(|r| r.final_j / r.first_j).collect())
    }

    fn by_seed(&self) -> BTreeMap<u64, f64> {
        self.runs.iter().map(|r| (r.seed, r.final_j)).collect()
    }
}

/// Median over the seeds both ran of final J(a) / final J(b), with the number of pairs.
pub fn paired_ratio(a: &ConditionRuns, b: &ConditionRuns) -> (f64, usize) {
    let (a, b) = (a.by_seed(), b.by_seed());
    let ratios: Vec<f64> = a.iter().filter_map(|(s, x)| b.get(s).map(|y| x / y)).collect();
    let n = ratios.len();
    (median(ratios), n)
}

/// Reads every finished run of `conditions` under `out`; a condition with a missing run is an error.
pub fn load(out: &Path, conditions: &[Condition]) -> anyhow::Result<Vec<ConditionRuns>> {
    conditions
        .iter()
        .map(|c| {
            let runs = c
                .seeds
                .iter()
                .map(|&s| {
                    finished(out, c, s)
                        .map(|records| RunSummary::of(s, &records))
                        .with_context(|| format!("run {} seed {s} has not finished", c.id()))
                })
                .collect::<anyhow::Result<_>>()?;
            Ok(ConditionRuns { condition: c.clone(), runs })
        })
        .collect()
}

/// The figures of one area, as `summary.json` keys them.
#[derive(Debug, Clone, Serialize)]
pub struct AreaFigures {
    pub convcao_final_j: f64,
    pub convcao_final_j_std: f64,
    pub stay_final_j: Option<f64>,
    pub random_walk_final_j: Option<f64>,
    pub semi_exhaustive_final_j: Option<f64>,
    /// ConvCAO in the paper's own form (the previous default).
    pub paper_form_final_j: Option<f64>,
    pub ratio_vs_paper_form: Option<f64>,
    pub ratio_vs_stay: Option<f64>,
    pub ratio_vs_random_walk: Option<f64>,
    pub ratio_vs_semi_exhaustive: Option<f64>,
    /// Seeds behind each paired ratio.
    pub pairs: BTreeMap<String, usize>,
    pub climb_ratio: f64,
    pub steps_to_90pct: Option<usize>,
    pub runs: usize,
    pub steps: u64,
}

/// Per area (`"1"`, `"2"`, `"3"`), the figures of the 4-UAV conditions.
pub fn area_figures(all: &[ConditionRuns]) -> BTreeMap<String, AreaFigures> {
    let mut out = BTreeMap::new();
    for area in 1..=3u8 {
        let find = |p: Policy| {
            all.iter().find(|c| c.condition.area == area && c.condition.uavs == 4 && c.condition.policy == p)
        };
        let Some(cao) = find(Policy::ConvCao) else { continue };
        let mut pairs = BTreeMap::new();
        let mut ratio = |p: Policy| {
            find(p).map(|b| {
                let (r, n) = paired_ratio(cao, b);
                pairs.insert(p.name().to_string(), n);
                r
            })
        };
        let (vs_stay, vs_random, vs_semi) =
            (ratio(Policy::Stay), ratio(Policy::RandomWalk), ratio(Policy::SemiExhaustive));
        let vs_paper = ratio(Policy::ConvCaoPaper);
        let (m, s) = cao.final_j();
        out.insert(
            area.to_string(),
            AreaFigures {
                convcao_final_j: m,
                convcao_final_j_std: s,
                stay_final_j: find(Policy::Stay).map(|c| c.final_j().0),
                random_walk_final_j: find(Policy::RandomWalk).map(|c| c.final_j().0),
                semi_exhaustive_final_j: find(Policy::SemiExhaustive).map(|c| c.final_j().0),
                paper_form_final_j: find(Policy::ConvCaoPaper).map(|c| c.final_j().0),
                ratio_vs_paper_form: vs_paper,
                ratio_vs_stay: vs_stay,
                ratio_vs_random_walk: vs_random,
                ratio_vs_semi_exhaustive: vs_semi,
                pairs,
                climb_ratio: cao.climb_ratio(),
                steps_to_90pct: cao.steps_to_90pct(),
                runs: cao.runs.len(),
                steps: cao.condition.steps,
            },
        );
    }
    out
}

/// `final.csv`: one line per run.
pub fn final_csv(all: &[ConditionRuns]) -> String {
    let mut s = String::from("condition,policy,area,uavs,steps,seed,final_j,first_j\n");
    for c in all {
        for r in &c.runs {
            let k = &c.condition;
            s.push_str(&format!(
                "{},{},{},{},{},{},{:.4},{:.4}\n",
                k.id(),
                k.policy.name(),
                k.area,
                k.uavs,
                k.steps,
                r.seed,
                r.final_j,
                r.first_j
            ));
        }
    }
    s
}

/// `curves.csv`: per condition and step, the mean and standard deviation of J over the runs.
pub fn curves_csv(all: &[ConditionRuns]) -> String {
    let mut s = String::from("condition,step,mean_j,std_j,runs\n");
    for c in all {
        for (k, (m, sd)) in c.band().iter().enumerate() {
            s.push_str(&format!("{},{k},{m:.4},{sd:.4},{}\n", c.condition.id(), c.runs.len()));
        }
    }
    s
}
