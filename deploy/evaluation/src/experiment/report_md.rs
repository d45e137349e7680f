//! `REPORT.md`, generated from the runs and nothing else: the conditions, the final J of each, the paired ratios,
//! the sentences that read them, and the figures. How the defaults were chosen, and what was tried on
//! development seeds, is hand-written in `docs/EXPERIMENTS.md`, not here: a report states what its runs measured.

use super::FINAL_STEPS;
use super::report::{ConditionRuns, area_figures, paired_ratio};
use convcao_in_process::Policy;
use std::fmt::Write;

/// What the climb rewards, from the runs: the semi-exhaustive search's own climb beside ConvCAO's, per area
/// (4 UAVs), with the share of its final J each reaches over its first 10 steps. `None` without a
/// semi-exhaustive run.
fn climb_note(all: &[ConditionRuns]) -> Option<String> {
    let of = |policy: Policy, area: u8| {
        all.iter().find(|c| c.condition.policy == policy && c.condition.area == area && c.condition.uavs == 4)
    };
    // The first 10 steps' mean J as a share of the final J, both averaged over the runs.
    let start = |c: &ConditionRuns| {
        let n = c.runs.len().max(1) as f64;
        let first = c.runs.iter().map(|r| r.first_j).sum::<f64>() / n;
        100.0 * first / c.final_j().0
    };
    let mut rows = Vec::new();
    let (mut above, mut flatter) = (0, 0);
    for area in 1..=3u8 {
        if let (Some(convcao), Some(semi)) = (of(Policy::ConvCao, area), of(Policy::SemiExhaustive, area)) {
            above += usize::from(semi.final_j().0 > convcao.final_j().0);
            flatter += usize::from(semi.climb_ratio() < convcao.climb_ratio());
            rows.push(format!(
                "#{area}: {:.2} against ConvCAO's {:.2} (its first 10 steps at {:.0} % of its final J, ConvCAO's at \
                 {:.0} %)",
                semi.climb_ratio(),
                convcao.climb_ratio(),
                start(semi),
                start(convcao)
            ));
        }
    }
    (!rows.is_empty()).then(|| {
        let n = rows.len();
        format!(
            "The climb divides by a run's own start. Of the {n} area(s) where both flew, the semi-exhaustive search \
             ends above ConvCAO on {above} and climbs less on {flatter}: {}. A method that gains more within its \
             first ten steps has a lower climb for the same end.",
            rows.join("; ")
        )
    })
}

/// The limited-communication table: per area and swarm size, the decentralised swarm's final J at each radio
/// range against the central swarm's on the same seeds, and the range below which it loses more than 5 %.
/// `None` without radio-range conditions.
fn comm_range_section(all: &[ConditionRuns]) -> Option<String> {
    let decentralised = |c: &&ConditionRuns| c.condition.policy == Policy::ConvCaoDecentralised;
    let mut cells: Vec<(u8, u32)> = all
        .iter()
        .filter(decentralised)
        .filter(|c| c.condition.comm_range_m.is_some())
        .map(|c| (c.condition.area, c.condition.uavs))
        .collect();
    cells.sort();
    cells.dedup();
    if cells.is_empty() {
        return None;
    }
    let mut s = String::from(
        "## Limited communication\n\nNo coordinator: every agent scores its own Δ_i from the reports of the UAVs whose \
         detections can match its own, and hears nothing of a UAV beyond the radio range R. Each cell: mean final J, \
         and the median per-seed ratio to the central swarm on the same seeds.\n\n| area | UAVs | central |",
    );
    let mut ranges: Vec<u32> = all.iter().filter_map(|c| c.condition.comm_range_m).collect();
    ranges.sort();
    ranges.dedup();
    ranges.reverse();
    for r in &ranges {
        let _ = write!(s, " R = {r} m |");
    }
    s.push_str(" unlimited | loses > 5 % below |\n|");
    s.push_str(&" --- |".repeat(ranges.len() + 5));
    s.push('\n');
    let mut sentences = Vec::new();
    for (area, uavs) in cells {
        let here = |c: &&ConditionRuns| c.condition.area == area && c.condition.uavs == uavs;
        let Some(central) = all.iter().filter(here).find(|c| c.condition.policy == Policy::ConvCao) else { continue };
        let at = |r: Option<u32>| all.iter().filter(here).filter(decentralised).find(|c| c.condition.comm_range_m == r);
        let cell = |c: Option<&ConditionRuns>| {
            c.map_or("—".to_string(), |c| {
                let (ratio, n) = paired_ratio(c, central);
                format!("{:.2} ({ratio:.2}, {n} seeds)", c.final_j().0)
            })
        };
        let _ = write!(s, "| #{area} | {uavs} | {:.2} |", central.final_j().0);
        for r in &ranges {
            let _ = write!(s, " {} |", cell(at(Some(*r))));
        }
        // The smallest range from which on every wider one keeps at least 95 % of the central J.
        let mut keeps = None;
        for r in &ranges {
            match at(Some(*r)) {
                Some(c) if paired_ratio(c, central).0 >= 0.95 => keeps = Some(*r),
                _ => break,
            }
        }
        let threshold = match keeps {
            Some(r) if Some(&r) == ranges.last() => format!("below {r} m at most"),
            Some(r) => format!("{r} m"),
            None => format!("every range up to {} m", ranges.first().copied().unwrap_or(0)),
        };
        let _ = writeln!(s, " {} | {threshold} |", cell(at(None)));
        sentences.push(format!("area #{area} with {uavs} UAVs: {threshold}"));
    }
    let _ = writeln!(s, "\nWhere the swarm loses more than 5 % of the central J: {}.\n", sentences.join("; "));
    Some(s)
}

/// One sentence per area reading its row of the table: where ConvCAO ends, against each baseline it was flown
/// with, on how many paired seeds.
fn area_sentences(all: &[ConditionRuns]) -> Vec<String> {
    area_figures(all)
        .into_iter()
        .map(|(area, f)| {
            let mut against = Vec::new();
            for (policy, ratio, what) in [
                (Policy::Stay, f.ratio_vs_stay, "staying put"),
                (Policy::RandomWalk, f.ratio_vs_random_walk, "the random walk"),
                (Policy::ConvCaoPaper, f.ratio_vs_paper_form, "its paper form"),
            ] {
                if let (Some(r), Some(n)) = (ratio, f.pairs.get(policy.name())) {
                    against.push(format!("{r:.2} × {what} ({n} seeds)"));
                }
            }
            if let (Some(r), Some(n)) = (f.ratio_vs_semi_exhaustive, f.pairs.get(Policy::SemiExhaustive.name())) {
                against.push(format!("{r:.2} of the semi-exhaustive search ({n} seeds)"));
            }
            let reached = f
                .steps_to_90pct
                .map_or(String::new(), |k| format!(", and its mean curve reaches 90 % of it by step {k}"));
            let against = if against.is_empty() { String::new() } else { format!(": {}", against.join(", ")) };
            format!(
                "- Area #{area}: ConvCAO ends at a final J of {:.2} ± {:.2} over {} runs{reached}{against}.",
                f.convcao_final_j, f.convcao_final_j_std, f.runs
            )
        })
        .collect()
}

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.2}"))
}

/// `reuse_note`: how runs taken from an earlier suite were checked (`swarm experiment --reuse`).
/// `figures`: the figure files the runs allowed ([`super::plots::all`]).
pub fn render(all: &[ConditionRuns], reuse_note: Option<&str>, figures: &[&str]) -> String {
    let mut s = String::new();
    let runs: usize = all.iter().map(|c| c.runs.len()).sum();
    let _ = writeln!(s, "# The swarm in the city: ConvCAO against its baselines\n");
    let _ = writeln!(
        s,
        "Generated by `swarm experiment` from {runs} runs (every run counted, none filtered). Each run is one seed: \
         its city, traffic and the UAVs' random start poses inside the area; every policy flies the same seeds, so \
         the ratios below are paired. Final J is the mean J over the last {FINAL_STEPS} steps of a run; the climb is \
         that over the mean of its first 10 steps; steps to 90 % is the first step at which the 10-step moving mean \
         of the mean curve reaches 90 % of its final value. The worlds differ from the paper's (a procedural CPU city \
         and a detector trained on it, not AirSim's CityEnv and YOLOv3), so compare ratios, not absolute J.\n"
    );
    if let Some(note) = reuse_note {
        let _ = writeln!(s, "{note}\n");
    }
    let _ = writeln!(s, "## Per area, 4 UAVs\n");
    let _ = writeln!(
        s,
        "| area | runs | ConvCAO final J | stay | random walk | semi-exhaustive | paper's form | ConvCAO / stay | ConvCAO / random walk | ConvCAO / semi-exhaustive | ConvCAO / paper's form | climb | steps to 90 % |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (area, f) in area_figures(all) {
        let pairs = |p: Policy| f.pairs.get(p.name()).map_or(String::new(), |n| format!(" ({n} seeds)"));
        let _ = writeln!(
            s,
            "| #{area} | {} | {:.2} ± {:.2} | {} | {} | {} | {} | {}{} | {}{} | {}{} | {}{} | {:.2} | {} |",
            f.runs,
            f.convcao_final_j,
            f.convcao_final_j_std,
            opt(f.stay_final_j),
            opt(f.random_walk_final_j),
            opt(f.semi_exhaustive_final_j),
            opt(f.paper_form_final_j),
            opt(f.ratio_vs_stay),
            pairs(Policy::Stay),
            opt(f.ratio_vs_random_walk),
            pairs(Policy::RandomWalk),
            opt(f.ratio_vs_semi_exhaustive),
            pairs(Policy::SemiExhaustive),
            opt(f.ratio_vs_paper_form),
            pairs(Policy::ConvCaoPaper),
            f.climb_ratio,
            f.steps_to_90pct.map_or("—".into(), |k| k.to_string()),
        );
    }
    let _ = writeln!(s, "\nRatios are medians of per-seed ratios; baselines' columns are their mean final J.\n");
    for line in area_sentences(all) {
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s);
    if let Some(note) = climb_note(all) {
        let _ = writeln!(s, "{note}\n");
    }
    if let Some(section) = comm_range_section(all) {
        s.push_str(&section);
    }
    let _ = writeln!(s, "## Every condition\n");
    let _ = writeln!(s, "| condition | policy | area | UAVs | steps | runs | final J, mean ± std | climb |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for c in all {
        let (m, sd) = c.final_j();
        let k = &c.condition;
        let _ = writeln!(
            s,
            "| `{}` | {} | #{} | {} | {} | {} | {m:.2} ± {sd:.2} | {:.2} |",
            k.id(),
            k.policy.label(),
            k.area,
            k.uavs,
            k.steps,
            c.runs.len(),
            c.climb_ratio()
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (file, caption) in [
        ("fig3-areas.png", "Fig. 3: the three operational areas over the city of seed 0"),
        ("fig4-convergence.png", "Fig. 4: J(k) of ConvCAO on areas #1–#3, mean ± std over runs"),
        (
            "fig5-baselines.png",
            "Fig. 5: ConvCAO against the semi-exhaustive search, its paper form, the random walk and stay",
        ),
        ("fig6-density.png", "Fig. 6: where the UAVs spent their last 100 steps, all runs"),
        ("fig7-sizes.png", "Fig. 7: J(k) over area #1 for each swarm size, mean ± std over runs"),
        ("fig8-violin.png", "Fig. 8: J over the last 100 steps of every run, per swarm size"),
        (
            "fig9-comm-range.png",
            "Limited communication: the decentralised swarm's final J against the radio range between UAVs",
        ),
    ] {
        if figures.contains(&file) {
            let _ = writeln!(s, "![{caption}]({file})\n\n*{caption}.*\n");
        }
    }
    let _ = writeln!(
        s,
        "Data: `final.csv` (one line per run), `curves.csv` (mean and std of J per condition and step), `j.csv` (every run's J(k), exactly: what `--reuse` reads), `summary.json`; per-run logs under `runs/` (each replays with `swarm replay`)."
    );

    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Condition;
    use crate::experiment::report::RunSummary;

    /// J rising linearly from `start` to `end` over 200 steps.
    fn ramp(policy: Policy, start: f64, end: f64) -> ConditionRuns {
        let j: Vec<f64> = (0..200).map(|k| start + (end - start) * k as f64 / 199.0).collect();
        let condition = Condition::new(policy, 2, 4, 200, vec![0]);
        ConditionRuns { condition, runs: vec![RunSummary::from_j(0, j)] }
    }

    #[test]
    fn the_report_states_only_what_its_runs_measured() {
        let convcao = ramp(Policy::ConvCao, 50.0, 100.0);
        let stay = ramp(Policy::Stay, 50.0, 50.0);
        let report = render(&[convcao.clone(), stay], None, &["fig4-convergence.png"]);
        let final_j = convcao.final_j().0;
        // ConvCAO's last 50 of a ramp from 50 to 100 over 200 steps, against 50 throughout.
        let ratio = final_j / 50.0;
        assert!(
            report.contains(&format!(
                "- Area #2: ConvCAO ends at a final J of {final_j:.2} ± 0.00 over 1 runs, and its mean curve reaches 90 % \
                 of it by step"
            )) && report.contains(&format!("{ratio:.2} × staying put (1 seeds)")),
            "{report}"
        );
        assert!(
            report.contains("fig4-convergence.png") && !report.contains("fig5-baselines.png"),
            "only the figures drawn"
        );
        for foreign in ["development seeds", "the paper (area #1", "47.64", "What it took"] {
            assert!(!report.contains(foreign), "{foreign:?} is not of these runs");
        }
    }

    #[test]
    fn the_climb_note_sets_the_yardstick_s_climb_beside_convcao_s() {
        let convcao = ramp(Policy::ConvCao, 50.0, 100.0);
        let semi = ramp(Policy::SemiExhaustive, 90.0, 110.0);
        assert_eq!(climb_note(std::slice::from_ref(&convcao)), None, "no semi-exhaustive run, nothing to compare");
        let note = climb_note(&[convcao.clone(), semi.clone()]).expect("a note");
        let climb = |c: &ConditionRuns| format!("{:.2}", c.climb_ratio());
        assert!(note.contains(&format!("#2: {} against ConvCAO's {}", climb(&semi), climb(&convcao))), "{note}");
        // The first 10 steps' mean over the last 50's: 90.45 / 107.54 and 51.13 / 93.84.
        assert!(note.contains("at 84 % of its final J, ConvCAO's at 54 %"), "{note}");
        assert!(note.contains("Of the 1 area(s) where both flew, the semi-exhaustive search ends above ConvCAO on 1 and climbs less on 1"), "{note}");
    }

    #[test]
    fn the_comm_range_table_names_the_range_below_which_the_swarm_loses_five_percent() {
        let flat = |policy, r: Option<u32>, j: f64| {
            let mut c = ramp(policy, j, j);
            c.condition.comm_range_m = r;
            c
        };
        assert_eq!(comm_range_section(&[flat(Policy::ConvCao, None, 100.0)]), None, "no radio range flown");
        let all = [
            flat(Policy::ConvCao, None, 100.0),
            flat(Policy::ConvCaoDecentralised, None, 99.0),
            flat(Policy::ConvCaoDecentralised, Some(160), 98.0),
            flat(Policy::ConvCaoDecentralised, Some(80), 96.0),
            flat(Policy::ConvCaoDecentralised, Some(40), 90.0),
            flat(Policy::ConvCaoDecentralised, Some(20), 97.0),
        ];
        let section = comm_range_section(&all).expect("a section");
        assert!(section.contains("| R = 160 m | R = 80 m | R = 40 m | R = 20 m | unlimited |"), "{section}");
        // 40 m loses 10 %: the range is 80 m, though 20 m happens to do better again.
        assert!(
            section.contains("| #2 | 4 | 100.00 | 98.00 (0.98, 1 seeds) | 96.00 (0.96, 1 seeds) | 90.00"),
            "{section}"
        );
        assert!(section.contains("area #2 with 4 UAVs: 80 m"), "{section}");
    }
}
