//! `swarm experiment --against PATH`: this invocation's runs paired, seed by seed, with those of an earlier
//! experiment (its `j.csv`), so that a change is judged on the same worlds as what it is meant to beat.
//!
//! Final J is computed from the stored J(k) exactly as for this invocation's runs. A condition is paired with
//! the stored condition of the same id and length; a single condition with none of its id is paired with the
//! one other condition of the same area, swarm size and length (`convcao` against `stay`, say) when the file
//! holds exactly one. Besides the means, the comparison gives what a mean hides: on how many seeds the change
//! did better, the median of the per-seed ratios, and the two-sided sign test's p-value over the seeds that differ.

use super::report::{ConditionRuns, RunSummary, mean, median};
use super::reuse::Stored;
use serde::Serialize;
use std::collections::BTreeMap;

/// One condition of this invocation against its partner in the file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pairing {
    pub condition: String,
    pub against: String,
    /// Seeds both hold.
    pub pairs: usize,
    pub mean_final_j: f64,
    pub against_mean_final_j: f64,
    /// Seeds on which this condition's final J is higher / lower.
    pub better: usize,
    pub worse: usize,
    /// Median over the pairs of final J / the partner's final J.
    pub median_ratio: f64,
    /// Two-sided sign test over the `better + worse` seeds that differ: the chance of a split at least this
    /// uneven if either side were as likely to win.
    pub sign_test_p: f64,
    /// Every pair, by seed.
    pub seeds: Vec<SeedPair>,
}

/// One seed's final J here and in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedPair {
    pub seed: u64,
    pub final_j: f64,
    pub against_final_j: f64,
}

impl SeedPair {
    /// Whether this side won the seed (`Greater`), lost it or tied: what the sign test counts.
    pub fn outcome(&self) -> std::cmp::Ordering {
        self.final_j.partial_cmp(&self.against_final_j).unwrap_or(std::cmp::Ordering::Equal)
    }
}

impl std::fmt::Display for Pairing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The same id on both sides (a change against the default) is named once: the header names the file.
        if self.condition == self.against {
            write!(f, "{} against its runs there", self.condition)?;
        } else {
            write!(f, "{} against {}", self.condition, self.against)?;
        }
        write!(
            f,
            ": final J {:.2} against {:.2} over {} paired seeds, higher on {}, lower on {}, median ratio {:.3}, sign \
             test p = {}",
            self.mean_final_j,
            self.against_mean_final_j,
            self.pairs,
            self.better,
            self.worse,
            self.median_ratio,
            p_value(self.sign_test_p)
        )
    }
}

/// Three decimals, or two significant digits below 0.001 (a p of "0.000" says nothing).
pub(crate) fn p_value(p: f64) -> String {
    if p >= 0.001 { format!("{p:.3}") } else { format!("{p:.1e}") }
}

/// Each condition paired with its partner in `stored`; a condition without one is named, with its number of
/// steps, in the second list.
pub fn pair_all(conditions: &[ConditionRuns], stored: &Stored) -> (Vec<Pairing>, Vec<String>) {
    let single = conditions.len() == 1;
    let (mut paired, mut alone) = (Vec::new(), Vec::new());
    for c in conditions {
        match partner(c, stored, single).and_then(|id| pair(c, &id, stored)) {
            Some(p) => paired.push(p),
            None => alone.push(format!("{} ({} steps)", c.condition.id(), c.condition.steps)),
        }
    }
    (paired, alone)
}

/// The id of the stored condition `c` is compared with.
fn partner(c: &ConditionRuns, stored: &Stored, single: bool) -> Option<String> {
    let steps = c.condition.steps as usize;
    // Stored condition ids with runs of this length.
    let ids: std::collections::BTreeSet<&str> =
        stored.iter().filter(|(_, j)| j.len() == steps).map(|((id, _), _)| id.as_str()).collect();
    let own = c.condition.id();
    if ids.contains(own.as_str()) {
        return Some(own);
    }
    if !single {
        return None;
    }
    // `convcao-a3-n4` ends in `-a3-n4`: the same area and swarm size under another policy.
    let suffix = format!("-a{}-n{}", c.condition.area, c.condition.uavs);
    let mut same_world = ids.iter().filter(|id| id.ends_with(&suffix));
    match (same_world.next(), same_world.next()) {
        (Some(only), None) => Some((*only).to_owned()),
        _ => None,
    }
}

fn pair(c: &ConditionRuns, against: &str, stored: &Stored) -> Option<Pairing> {
    let theirs: BTreeMap<u64, f64> = stored
        .iter()
        .filter(|((id, _), j)| id == against && j.len() as u64 == c.condition.steps)
        .map(|((_, seed), j)| (*seed, RunSummary::from_j(*seed, j.clone()).final_j))
        .collect();
    let seeds: Vec<SeedPair> = c
        .runs
        .iter()
        .filter_map(|r| theirs.get(&r.seed).map(|&t| SeedPair { seed: r.seed, final_j: r.final_j, against_final_j: t }))
        .collect();
    if seeds.is_empty() {
        return None;
    }
    let count = |side| seeds.iter().filter(|s| s.outcome() == side).count();
    let (better, worse) = (count(std::cmp::Ordering::Greater), count(std::cmp::Ordering::Less));
    Some(Pairing {
        condition: c.condition.id(),
        against: against.to_owned(),
        pairs: seeds.len(),
        mean_final_j: mean(&seeds.iter().map(|s| s.final_j).collect::<Vec<_>>()),
        against_mean_final_j: mean(&seeds.iter().map(|s| s.against_final_j).collect::<Vec<_>>()),
        better,
        worse,
        median_ratio: median(seeds.iter().map(|s| s.final_j / s.against_final_j).collect()),
        sign_test_p: sign_test_p(better, worse),
        seeds,
    })
}

/// Two-sided exact binomial test of `wins` against `losses` at p = ½: P(a split at least as uneven).
pub fn sign_test_p(wins: usize, losses: usize) -> f64 {
    let n = wins + losses;
    if n == 0 {
        return 1.0;
    }
    let k = wins.min(losses);
    // ln C(n, i) built up term by term; the tail Σ_{i ≤ k} C(n, i) / 2^n, doubled.
    let ln_half_n = n as f64 * std::f64::consts::LN_2;
    let mut ln_c = 0.0;
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            ln_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_c - ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Condition;
    use convcao_in_process::Policy;

    fn runs(policy: Policy, finals: &[(u64, f64)]) -> ConditionRuns {
        let condition = Condition::new(policy, 3, 4, 60, finals.iter().map(|f| f.0).collect());
        ConditionRuns { condition, runs: finals.iter().map(|&(s, j)| RunSummary::from_j(s, vec![j; 60])).collect() }
    }

    fn store(stored: &mut Stored, id: &str, finals: &[(u64, f64)], steps: usize) {
        for &(s, j) in finals {
            stored.insert((id.to_owned(), s), vec![j; steps]);
        }
    }

    #[test]
    fn small_p_values_keep_their_digits() {
        assert_eq!(p_value(0.1104), "0.110");
        assert_eq!(p_value(2.0 / 1024.0), "0.002");
        assert_eq!(p_value(4.66e-10), "4.7e-10");
    }

    #[test]
    fn the_sign_test_matches_the_binomial_tails() {
        assert!((sign_test_p(10, 0) - 2.0 / 1024.0).abs() < 1e-12);
        assert!((sign_test_p(0, 10) - 2.0 / 1024.0).abs() < 1e-12);
        // P(X ≤ 1) for n = 10: (1 + 10) / 1024, doubled.
        assert!((sign_test_p(9, 1) - 22.0 / 1024.0).abs() < 1e-12);
        assert_eq!(sign_test_p(5, 5), 1.0);
        assert_eq!(sign_test_p(0, 0), 1.0);
        // Large n stays finite and small: 900 of 1000.
        let p = sign_test_p(900, 100);
        assert!(p > 0.0 && p < 1e-100, "{p}");
    }

    #[test]
    fn a_condition_is_paired_seed_by_seed_with_the_same_condition() {
        let mine = runs(Policy::ConvCao, &[(1, 12.0), (2, 9.0), (3, 20.0), (4, 10.0)]);
        let mut stored = Stored::new();
        store(&mut stored, "convcao-a3-n4", &[(1, 10.0), (2, 10.0), (3, 10.0), (9, 50.0)], 60);
        store(&mut stored, "stay-a3-n4", &[(1, 1.0)], 60);
        let (paired, alone) = pair_all(&[mine], &stored);
        assert!(alone.is_empty());
        let p = &paired[0];
        assert_eq!((p.against.as_str(), p.pairs, p.better, p.worse), ("convcao-a3-n4", 3, 2, 1));
        assert!((p.mean_final_j - 41.0 / 3.0).abs() < 1e-12 && (p.against_mean_final_j - 10.0).abs() < 1e-12);
        assert!((p.median_ratio - 1.2).abs() < 1e-12);
        assert!((sign_test_p(2, 1) - p.sign_test_p).abs() < 1e-15 && p.sign_test_p == 1.0);
        assert!(
            p.to_string()
                .starts_with("convcao-a3-n4 against its runs there: final J 13.67 against 10.00 over 3 paired"),
            "{p}"
        );
    }

    #[test]
    fn a_single_condition_falls_back_to_the_one_other_policy_on_its_world() {
        let mine = runs(Policy::ConvCao, &[(1, 12.0)]);
        let mut stored = Stored::new();
        store(&mut stored, "stay-a3-n4", &[(1, 6.0)], 60);
        store(&mut stored, "stay-a1-n4", &[(1, 1.0)], 60);
        store(&mut stored, "random-walk-a3-n4", &[(1, 1.0)], 200);
        let (paired, _) = pair_all(std::slice::from_ref(&mine), &stored);
        assert_eq!(paired[0].against, "stay-a3-n4");
        assert_eq!(paired[0].median_ratio, 2.0);
        // Two candidates of the same length: ambiguous, so not paired.
        store(&mut stored, "random-walk-a3-n4", &[(1, 3.0)], 60);
        let (paired, alone) = pair_all(std::slice::from_ref(&mine), &stored);
        assert!(paired.is_empty());
        assert_eq!(alone, vec!["convcao-a3-n4 (60 steps)".to_owned()]);
        // Within a suite only the same condition counts.
        let (paired, alone) = pair_all(&[mine.clone(), runs(Policy::Stay, &[(1, 2.0)])], &stored);
        assert_eq!(paired.len(), 1);
        assert_eq!(paired[0].condition, "stay-a3-n4");
        assert_eq!(alone, vec!["convcao-a3-n4 (60 steps)".to_owned()]);
    }

    #[test]
    fn runs_of_another_length_or_no_shared_seed_are_not_paired() {
        let mine = runs(Policy::ConvCao, &[(1, 12.0)]);
        let mut stored = Stored::new();
        store(&mut stored, "convcao-a3-n4", &[(1, 10.0)], 200);
        assert!(pair_all(std::slice::from_ref(&mine), &stored).0.is_empty());
        store(&mut stored, "convcao-a3-n4", &[(2, 10.0)], 60);
        assert!(pair_all(std::slice::from_ref(&mine), &stored).0.is_empty());
    }
}
