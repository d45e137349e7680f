//! The runs of an earlier suite kept for conditions a change cannot touch, so that trying a change to ConvCAO
//! costs its own runs, not the baselines' again (the semi-exhaustive search alone is 85 % of the paper suite).
//!
//! Every suite writes [`FILE`]: each run's J(k), exactly (the shortest decimals that read back to the same
//! `f64`). `swarm experiment --reuse FILE` takes a condition's runs from it only after flying the condition's
//! first seed again and finding the same J(k) bit for bit; one differing step refuses the whole reuse, naming
//! the condition, because the code then flies that condition differently and every stored run of it is stale.

use super::Condition;
use super::report::{ConditionRuns, RunSummary};
use anyhow::{Context, bail};
use convcao_in_process::Policy;
use std::collections::BTreeMap;
use std::path::Path;

/// The runs' J(k), one line per run: `condition,seed,j` with the J values separated by `;`.
pub const FILE: &str = "j.csv";

/// The policies whose conditions `--reuse` takes from the file when it holds all their seeds: every baseline,
/// and ConvCAO in the paper's form (the check flies each again once, so a change that reaches them is caught).
pub const REUSABLE: [Policy; 4] = [Policy::Stay, Policy::RandomWalk, Policy::SemiExhaustive, Policy::ConvCaoPaper];

/// Stored J(k) by (condition id, seed).
pub type Stored = BTreeMap<(String, u64), Vec<f64>>;

/// [`FILE`]'s text for `all`.
pub fn j_csv(all: &[ConditionRuns]) -> String {
    let mut out = String::from("condition,seed,j\n");
    for c in all {
        for r in &c.runs {
            let j: Vec<String> = r.j.iter().map(|v| format!("{v:?}")).collect();
            out.push_str(&format!("{},{},{}\n", c.condition.id(), r.seed, j.join(";")));
        }
    }
    out
}

/// Reads [`FILE`]; a malformed line is an error that names it.
pub fn read(path: &Path) -> anyhow::Result<Stored> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse(&text).with_context(|| format!("{} is not a {FILE} of `swarm experiment`", path.display()))
}

fn parse(text: &str) -> anyhow::Result<Stored> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, "condition,seed,j")) => {}
        other => bail!("line 1 is {:?}, not the header condition,seed,j", other.map(|(_, l)| l)),
    }
    let mut stored = Stored::new();
    for (i, line) in lines {
        let n = i + 1;
        let mut fields = line.splitn(3, ',');
        let (Some(condition), Some(seed), Some(j)) = (fields.next(), fields.next(), fields.next()) else {
            bail!("line {n}: not three fields");
        };
        if condition.is_empty() || !condition.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            bail!("line {n}: {condition:?} is not a condition id");
        }
        let seed: u64 = seed.parse().with_context(|| format!("line {n}: seed {seed:?}"))?;
        let j: Vec<f64> = j
            .split(';')
            .map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .with_context(|| format!("line {n}: J values must be finite numbers separated by ';'"))?;
        if stored.insert((condition.to_owned(), seed), j).is_some() {
            bail!("line {n}: {condition} seed {seed} appears twice");
        }
    }
    Ok(stored)
}

/// The conditions of `conditions` whose runs `stored` can give: a baseline's whose first seed (the one the check
/// flies again) it holds with the right number of steps. Its other seeds come from `stored` where it holds them
/// and are flown where it does not ([`missing_seeds`]), so that a suite given more seeds of a baseline flies
/// only those.
pub fn reusable<'a>(conditions: &'a [Condition], stored: &Stored) -> Vec<&'a Condition> {
    conditions
        .iter()
        .filter(|c| REUSABLE.contains(&c.policy))
        .filter(|c| c.seeds.first().is_some_and(|&s| holds(stored, c, s)))
        .collect()
}

/// The seeds of `condition` that `stored` does not hold with the condition's number of steps.
pub fn missing_seeds(condition: &Condition, stored: &Stored) -> Vec<u64> {
    condition.seeds.iter().copied().filter(|&s| !holds(stored, condition, s)).collect()
}

fn holds(stored: &Stored, condition: &Condition, seed: u64) -> bool {
    held(stored, condition, seed).is_some()
}

/// The stored J(k) of `condition` for `seed`, when it is a whole run of the condition's steps.
fn held<'a>(stored: &'a Stored, condition: &Condition, seed: u64) -> Option<&'a Vec<f64>> {
    stored.get(&(condition.id(), seed)).filter(|j| j.len() as u64 == condition.steps)
}

/// The check: `fresh`, each a reusable condition's first seed flown again, must equal the stored J(k) bit for
/// bit. Returns the refusal for every condition that does not.
pub fn check(fresh: &[ConditionRuns], stored: &Stored) -> Result<(), String> {
    let mut differing = Vec::new();
    for c in fresh {
        for r in &c.runs {
            let Some(before) = stored.get(&(c.condition.id(), r.seed)) else { continue };
            let (id, seed) = (c.condition.id(), r.seed);
            match before.iter().zip(&r.j).position(|(a, b)| a.to_bits() != b.to_bits()) {
                Some(k) => differing.push(format!("{id} seed {seed}: J({k}) = {} now, {} stored", r.j[k], before[k])),
                None if before.len() != r.j.len() => {
                    differing.push(format!("{id} seed {seed}: {} steps now, {} stored", r.j.len(), before.len()))
                }
                None => {}
            }
        }
    }
    if differing.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "the stored runs are stale, this code flies them differently (run without --reuse):\n  {}",
            differing.join("\n  ")
        ))
    }
}

/// `condition`'s runs from `stored` (no poses: the density figure draws ConvCAO's runs only).
pub fn runs_of(condition: &Condition, stored: &Stored) -> ConditionRuns {
    let runs = condition
        .seeds
        .iter()
        .filter_map(|&seed| held(stored, condition, seed).map(|j| RunSummary::from_j(seed, j.clone())))
        .collect();
    ConditionRuns { condition: condition.clone(), runs }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn condition(policy: Policy, seeds: Vec<u64>, steps: u64) -> Condition {
        Condition::new(policy, 1, 4, steps, seeds)
    }

    #[test]
    fn j_reads_back_bit_for_bit() {
        let j = vec![0.1 + 0.2, 41.50865951828658, 1e-300, 12345.678901234567, 0.0];
        let c = ConditionRuns {
            condition: condition(Policy::Stay, vec![7], 5),
            runs: vec![RunSummary::from_j(7, j.clone())],
        };
        let stored = parse(&j_csv(&[c])).unwrap();
        let back = &stored[&("stay-a1-n4".to_owned(), 7)];
        assert!(back.iter().zip(&j).all(|(a, b)| a.to_bits() == b.to_bits()), "{back:?} != {j:?}");
    }

    #[test]
    fn a_malformed_file_is_refused_with_its_line() {
        for (text, says) in [
            ("seed,j\n", "line 1"),
            ("condition,seed,j\nstay-a1-n4,x,1;2\n", "line 2: seed"),
            ("condition,seed,j\nstay-a1-n4,0,1;NaN\n", "line 2: J values"),
            ("condition,seed,j\nstay-a1-n4,0,1;;2\n", "line 2: J values"),
            ("condition,seed,j\nstay a1,0,1\n", "line 2: \"stay a1\""),
            ("condition,seed,j\nstay-a1-n4,0\n", "line 2: not three"),
            ("condition,seed,j\nstay-a1-n4,0,1\nstay-a1-n4,0,2\n", "line 3: stay-a1-n4 seed 0 appears twice"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text:?} gave {e:?}");
        }
    }

    #[test]
    fn baselines_are_reused_from_their_first_seed_and_the_seeds_the_file_lacks_are_named() {
        let mut stored = Stored::new();
        for s in 0..3 {
            stored.insert(("stay-a1-n4".to_owned(), s), vec![1.0; 5]);
            stored.insert(("convcao-a1-n4".to_owned(), s), vec![1.0; 5]);
        }
        let conditions = [
            condition(Policy::Stay, vec![0, 1, 2], 5),
            condition(Policy::ConvCao, vec![0, 1, 2], 5),
            condition(Policy::RandomWalk, vec![0], 5),
        ];
        let ids: Vec<String> = reusable(&conditions, &stored).iter().map(|c| c.id()).collect();
        assert_eq!(ids, ["stay-a1-n4"]);
        let more = condition(Policy::Stay, vec![0, 1, 2, 3, 4], 5);
        assert_eq!(reusable(std::slice::from_ref(&more), &stored).len(), 1, "more seeds than the file holds");
        assert_eq!(missing_seeds(&more, &stored), [3, 4]);
        assert_eq!(runs_of(&more, &stored).runs.iter().map(|r| r.seed).collect::<Vec<_>>(), [0, 1, 2]);
        assert!(reusable(&[condition(Policy::Stay, vec![3, 0], 5)], &stored).is_empty(), "the first seed is missing");
        assert!(reusable(&[condition(Policy::Stay, vec![0], 6)], &stored).is_empty(), "the steps differ");
        stored.insert(("stay-a1-n4".to_owned(), 3), vec![1.0; 4]);
        assert_eq!(missing_seeds(&more, &stored), [3, 4], "a stored run of other steps is flown again");
    }

    #[test]
    fn one_differing_step_refuses_the_reuse() {
        let mut stored = Stored::new();
        stored.insert(("stay-a1-n4".to_owned(), 0), vec![1.0, 2.0, 3.0]);
        let fresh = |j: Vec<f64>| ConditionRuns {
            condition: condition(Policy::Stay, vec![0], 3),
            runs: vec![RunSummary::from_j(0, j)],
        };
        assert!(check(&[fresh(vec![1.0, 2.0, 3.0])], &stored).is_ok());
        let e = check(&[fresh(vec![1.0, 2.0 + 1e-12, 3.0])], &stored).unwrap_err();
        assert!(e.contains("stay-a1-n4 seed 0: J(1)"), "{e}");
    }
}
