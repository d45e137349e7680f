//! `REPORT.md`, generated from the runs: the conditions, the final J of each, the paired ratios beside the
//! paper's own figures, and the figures.

use super::FINAL_STEPS;
use super::report::{ConditionRuns, area_figures};
use convcao_in_process::Policy;
use std::fmt::Write;

/// The paper's own figures (RA-L 2020, area #1, 4 UAVs): J from about 25 to about 47 over 200 steps
/// (Fig. 3), 47.64 against the semi-exhaustive search's 50.97 (Fig. 4).
const PAPER: &str = "The paper (area #1, 4 UAVs, its CityEnv in AirSim): J climbs from about 25 to about 47 over 200 \
steps (Fig. 3, \"acceptable\" by step 50) and ends at 47.64 against 50.97 for the semi-exhaustive search, a ratio of \
0.935 (Fig. 4). It gives no figure for a stay or random-walk baseline.";

/// What it took to make the swarm learn in the city, and why (see `ContributionConfig`'s and `CaoParams`'
/// defaults). The development seeds are apart from the reported ones.
const CHANGES: &str = "## What it took to learn\n\n\
In the paper's own form (\"paper's form\" above: J_cf,i from UAV i's previous detections, Δ_i divided by \
max(‖W·Δx_i‖, ε = 0.05), T = 30, ρ = 3.5 m) the swarm climbs in this city, but less and more slowly than it \
can. Five things held it back, each measured on development seeds from 100 up (never the seeds reported here), \
4 UAVs, 200 steps, mean final J:\n\n\
1. **The counterfactual is biased by motion.** An object UAV i saw at k−1 has moved by k, so its stale detection \
matches nobody and J_cf,i counts the object twice. The marginal difference Δ_i = m_i(k) − m_i(k−1), \
m_i = J − J_−i (same-time scores only), has no stale match. Area #1, seeds 100–107: 51.5 → 57.5.\n\
2. **Dividing by the step norm amplifies noise.** A UAV that barely moved (held, or a tiny step) has its Δ \
multiplied by up to 1/ε = 20, and J_i = Σ Δ_i accumulates it. Undivided, the marginal difference telescopes: \
J_i(k) = m_i(k) + const, UAV i's own marginal contribution measured where it is now, so nothing accumulates. \
Both together: 63.4.\n\
3. **T = 30 samples of a noisy objective are few.** With J_i now a direct, noisy measurement, a window of 60 \
averages twice the samples: 68.6. T = 90 gave no more (68.9); a 20° yaw step, a quadratic basis and 80 \
candidates were tried and did worse.\n\
4. **A 3.5 m stride is short for areas 120–270 m across.** With the richer city (below), measured again on \
seeds 100–115: ρ = 5 m raised area #1 from 68.6 to 71.6 and area #3 from 57.3 to 60.9, and left area #2 within \
its noise (99.6 → 97.6); ρ = 4.5 m and 60 candidates did no better. The airframe flies 4 m from rest in a 2 s \
step, so the longest early strides (5.5 m) carry into the next step.\n\
5. **A cubic of 20 terms fitted to about as many noisy samples interpolates the noise.** With the ridge λ fixed \
at a numerical safeguard (10⁻⁶), J dipped between steps 10 and 25 on every area while the window filled (area #3, \
seeds 100–131: mean J 44.3 at step 8, 41.2 at step 20). λ chosen at every decision by generalised \
cross-validation over λ/n ∈ 10⁻⁶…10³ (the constant unpenalised) removed the dip and kept the ascent: area #3 \
59.19 → 62.34 (22 of 32 seeds better), and on seeds 100–123 area #1 67.53 → 77.02, area #2 95.03 → 100.63. A \
fixed λ = 0.01 removed the dip but flattened the ascent (57.44; λ = 1: 56.28); with GCV, T = 90 (62.48), m = 80 \
(60.99), ρ = 6.5 m (61.31), a quadratic basis (58.97) and sin/cos yaw (59.41) did no better. On the seeds \
reported here, against the previous flight of this suite with the fixed ridge: area #1 72.10 → \
77.96 (29 of 40 seeds better), #2 105.42 → 107.42 (23 of 40), #3 60.07 → 60.81 (21 of 40).\n\n\
These are the defaults (`[coordinator] counterfactual = \"marginal_difference\"`, `[coordinator.delta] mode = \
\"undivided\"`, `[algorithm] window = 60`, `step_m = 5.0`, `ridge_selection = \"gcv\"`); the paper's form stays selectable and is flown \
above on the same seeds. The city changed before any of this: area #1 had no parked vehicle and nothing standing \
still, so nothing could be learned there; kerbside parking and people standing at bus stops, shop fronts and in \
courtyards made about 60 % of its objects still. Area #3, the semi-urban district, then still had only 28 % (its \
climb was 1.27); parking along its streets and residents in their front gardens now make it about 60 % too.\n\n\
## Beyond the paper\n\n\
One mechanism is on by default, `[algorithm.relocation]`: a UAV whose marginal contribution m_i stays at or below \
0.1 of the swarm's mean share for 10 steps, while no other UAV contributes less, flies at full stride to the point \
of the area farthest from the other UAVs' camera footprints and resumes Algorithm 2 with α(k) reset once it sees \
ground of its own. It is the remedy for the paper's one failure on the synthetic test bed (two UAVs on one hot \
spot, another unseen; see the README): there it lifts the mean fraction of the optimum from 0.68 to 0.96. In this \
city it almost never fires — the four UAVs' shares stay between about 0.5 and 1.5, at or below 0.1 in under 1 % \
of UAV-steps — and on development seeds 100–115 it left the mean final J where it was (68.2 / 100.1 / 60.8 \
against 67.5 / 100.1 / 60.8 without it). The other mechanisms measured there stay off; changes of the mean \
final J on areas #1 / #2 / #3 against that default, same seeds: the redundancy term (λ = 0.1: −1 % / −1 % / \
+0.5 %; λ = 0.3: about the same), the trust region (−11 % / −12 % / −18 %), recency weights γ = 0.97 (+5 % / 0 % \
/ −5 %), γ = 0.97 with a quadratic basis (+11 % / +2 % / −4 %), a quadratic basis alone (+8 % / +1 % / 0 %, but \
per-seed median ratios 1.06 / 0.98 / 0.99), a relocation threshold of 0.4 (no change on most seeds), a linear basis \
(T = 20: −2 % / −8 % / −8 %; T = 60: −11 % / −23 % / −15 %), and a \
view model that scored candidates by the UAV's own detections of the last 5 steps they would keep in frame \
unseen by the others (weight 1: +2 % / −3 % / +0.5 %; weight 3: +2 % / −1 % / −7 %; removed). What \
separates ConvCAO from the semi-exhaustive search in this city is how fast and how high one UAV climbs its own \
noisy objective, not UAVs wasted on shared ground.\n\n\
### Area #3: what else was tried\n\n\
Area #3, the weakest, on development seeds 100–131 (4 UAVs, 200 steps, mean final J over the 32 seeds; none \
kept). First with the defaults of the time, a fixed ridge (59.19), then with the ridge chosen by GCV, the default \
(62.34; the same to two decimals on three machines). \"Better\" counts the seeds on which the change beat the \
default, where it was counted.\n\n\
| change | mean final J | default | better |\n\
| --- | --- | --- | --- |\n\
| ρ = 6.5 m | 59.66 | 59.19 | |\n\
| α(k) = 1 throughout | 58.12 | 59.19 | |\n\
| ψ̄ = 15° | 59.50 | 59.19 | |\n\
| T = 90 | 58.88 | 59.19 | |\n\
| m = 80 candidates | 58.32 | 59.19 | |\n\
| samples weighted by their distance from the current pose, exp(−d²/2h²): h = 10 m / 20 m / 15 m with T = 120 | \
59.48 / 58.26 / 58.02 | 59.19 | |\n\
| optimism in the choice, Ĵ_i + κ × the fit's standard error: κ = 0.3 / 1 | 58.44 / 54.91 | 59.19 | |\n\
| a Δ over still objects only (m_i counting objects some UAV saw within 1.5 m / 3 m at k−1) | 55.90 / 53.81 | \
59.19 | |\n\
| α(k) = 1.1 − k/200 / 1.1 − k/240 | 62.33 / 59.54 | 62.34 | |\n\
| α(k) = 1.1 − k/600 / 1.1 throughout | 62.81 / 60.95 | 62.34 | 16 / 32 |\n\
| m = 20 / 10 / 60 candidates | 61.87 / 60.94 / 60.34 | 62.34 | 12 / 32 with m = 60 |\n\
| ψ̄ = 20° | 62.85 | 62.34 | 18 / 32 (median ratio 1.016) |\n\
| ψ̄ = 30° | 62.51 | 62.34 | 19 / 32 (1.008) |\n\
| ψ̄ = 20° with α(k) = 1.1 − k/600 | 62.75 | 62.34 | 18 / 32 (1.006) |\n\
| ρ = 6.5 m with ψ̄ = 20° | 62.45 | 62.34 | 14 / 32 |\n\
| offsets uniform in the radius | 62.40 | 62.34 | |\n\
| T = 45 | 62.49 | 62.34 | |\n\
| a term linear in each sample's age in the fit, so that drift of m_i over the window (a linear trend in time \
explains 11 % of its variance within 60 steps of a UAV that stays put) is not read as a slope in the pose | 60.21 \
| 62.34 | 11 / 32 |\n\
| a ridge that grows with the monomial's degree, λ·c^(d−1): c = 10 / 3 / 0.3 | 61.29 / 60.72 / 58.66 | 62.34 | |\n\
| holding the pose when the fit rates it above every candidate | 61.37 | 62.34 | |\n\
| kernel ridge regression instead of the cubic (a linear trend plus a Gaussian bump per sample, λ and the length \
scale by GCV): 1, 2 or 4 steps / 3, 6 or 12 steps | 60.50 / 59.64 | 62.34 | |\n\
| samples freed of the traffic's noise by waiting one step: UAV i's marginal at k−1 over the objects some detection \
of step k confirms (same class within 1.5 m / 3 m), paired with x_i(k−1); the same delay with nothing filtered | \
59.91 / 60.34; 59.81 | 62.34 | |\n\
| the pose in φ by the point L metres ahead along the camera's heading (the camera looks 45° down and sees objects \
up to about 100 m ahead, so a yaw change moves what it sees more than a stride does): L = 14 m (where the optical \
axis meets the ground) / 25 m | 61.66 / 60.89 | 62.34 | 16 / 32, 15 / 32 |\n\
| persistence: Ĵ_i + κ × (the candidate's offset · the direction of the last move) / the stride, κ = 0.3 / 1 | \
61.52 / 59.49 | 62.34 | 12 / 32, 9 / 32 |\n\
| the fit on prewhitened samples, for noise that persists from step to step (least squares for AR(1) noise: \
J_i(ℓ) − a·J_i(ℓ−1) on φ(x_i(ℓ)) − a·φ(x_i(ℓ−1))): a = 0.3 / 0.6 / 0.85 | 63.32 / 62.32 / 61.35 | 62.34 | \
15 / 32, 14 / 32, 16 / 32 |\n\
| the mean of the 5 candidates the fit rates highest instead of the best one (the argmax of a noisy fit picks \
its noise) | 59.45 | 62.34 | 12 / 32 |\n\
| the basis's degree chosen with λ at every decision by the same GCV (linear, quadratic or cubic, the least \
score) | 60.73 | 62.34 | 12 / 32 |\n\
| the counterfactual \"had UAV i stayed where it was, at time k\": Δ_i = J(k) − J_cf,i(k), the score with i's \
detections replaced by those of step k that x_i(k−1) frames too and those of step k−1 that x_i(k) no longer frames, so that traffic \
moving where the two views overlap cancels out of Δ_i (the camera's frustum, no occlusion); the same with objects \
seen from both poses at their old confidence | 50.54 / 51.31 | 62.34 | |\n\
| J_i(k) = (1 − β)·m_i(k) + β·(J_i(k−1) + Δ_i(k)) with the Δ_i of the row above, a filter between the marginal \
contribution (β = 0, the default) and the sum of those Δ_i (β = 1): β = 0.5 / 0.8 | 60.70 / 59.79 | 62.34 | |\n\
| yaw's scale in φ halved / doubled against the window's spread of headings (the ridge then weighs turning less \
/ more than moving) | 61.76 / 61.78 | 62.34 | |\n\
| m_i split in two, each fitted with its own GCV ridge and the two fits summed, so that the traffic's noise can \
be smoothed more than the parked cars' signal: the still part over detections with one of the same class at k−1 \
within 1.5 m, or none within 12 m (an object nobody saw before counts as still), the rest moving; the same with \
only the 1.5 m match still | 61.83 / 60.87 | 62.34 | 19 / 32 (median ratio 1.019), 13 / 32 |\n\
| the traffic's realised share of m_i replaced by its expected share, in UAV i's own agent: where its depth image \
showed the same ground (4 m cells, below 3 m) at k−1 and k, the confidence R(k) of its detections with none of \
their class within 1.5 m at k−1 (a quarter to a third of all its detections' confidence) replaced by E(k), the \
mean confidence of such detections each of those cells carried over every step the UAV saw it twice in a row: \
the sample m_i(k) − R(k) + E(k); the same with 8 m cells | 61.12 / 60.41 | 62.34 | 11 / 32, 11 / 32 |\n\
| GCV's charge for the fit's effective parameters scaled, GCV(λ) = RSS / (1 − γ·df/n)² (noise that persists \
from step to step makes plain GCV choose too little smoothing; γ = 1.4 is Kim and Gu's modified GCV): \
γ = 1.4 / 2 / 0.7 | 61.32 / 61.06 / 60.36 | 62.34 | 10 / 32, 12 / 32, 11 / 32 |\n\
| the frame's own layout as a hint, from one image at one time and so free of the traffic's change: Ĵ_i(c) + w × \
(the confidence of UAV i's detections in the outer quarters of its image, left minus right, times the candidate's \
turn and its sideways step; in the far minus the near part of the image, times its step forward; the slopes \
regressed on the default's logs, where the layout explains 3 % of the next step's change of m_i): w = 1 / 3 / 10 \
| 62.25 / 62.37 / 57.34 | 62.34 | 15 / 32, 18 / 32, 9 / 32 |\n\n\
Thirty-two seeds resolve about ±2 % of the mean; nothing since the GCV ridge moved it by more than that in the \
right direction. The seed counts say the same: over 32 paired seeds the two-sided sign test reaches p = 0.05 at 22 \
seeds one way (p = 0.02 at 23), and of the changes above only persistence with κ = 1 (better on 9 of 32, \
p = 0.02), GCV with γ = 1.4 (10 of 32, p = 0.05) and the layout's hint with w = 10 (9 of 32, p = 0.02) are \
that clear, and all three are worse; every other count, 11 to 19 of 32, has p ≥ 0.11 (`swarm experiment --against` \
prints the test for a change). The one-step delay costs 4 % where what its filter removes was worth under 1 %: the freshest \
sample, at the pose the candidates are drawn around, is what the choice leans on, and a bias towards the last \
direction (persistence) costs as much as it weighs. Averaging the best candidates took the mean flight per step \
from 2.6 to 1.9 m. The view-swapped Δ_i, summed, drifts: what it misses (objects the old pose could not see behind \
a house, confidence that changed with the viewpoint, stale detections where the view was lost) accumulates in J_i \
with every stride, where the marginal contribution is measured afresh at every step.\n\n\
Why area #3 stops short, measured on the same seeds. **The traffic's motion, not the search.** With `[sim] \
frozen_traffic = true` (every vehicle and person stays where it stood at step 0: the same objects, none moving), \
ConvCAO ends at 71.85 instead of 62.34 (27 of 32 seeds higher), 1.89 × staying put instead of 1.68 (medians of \
the per-seed ratios; stay itself 38.09 against 37.42), and climbs 1.69 instead of 1.46, while the semi-exhaustive \
search gains nothing from it (seeds 100–103, 80 steps, J over steps 30–79: 64.24 frozen, 65.43 moving). The search \
is the same in both worlds; what differs is the noise: objects driving into and out of one UAV's view change its \
m_i from step to step by about as much as a stride does (standard deviation 1.03 for a UAV that stays put). \
**The UAVs gain where they are.** Over 200 steps a UAV flies 527 m on average and ends a median 31 m from where it \
began, hardly farther than the random walk's 29 m (508 m flown): it gains by placing and turning its camera within \
a few strides (those that turned more gained more: the gain in m_i correlates 0.43 with the net yaw change, 0.28 \
with the net displacement), and with the traffic frozen it gains more while moving less (28 m). **No common noise \
to subtract.** With the UAVs staying put (seeds 100–115), the step-to-step changes of the four m_i are \
uncorrelated (mean pairwise correlation 0.007), and their lag-1 autocorrelation is −0.17 where \
noise independent from sample to sample would give −0.5: most of it persists from one step to the next, so a \
window of T samples averages it down less than T suggests, and prewhitening the fit for it (the last row above) \
did not help either. **Nor can a map of what a UAV saw stand in for the fit.** In the logs of seeds 100–103 (offline), \
of the still objects a UAV had seen (at one place on two steps) that its camera's frustum at its next pose took in \
(within 100 m, occlusion not modelled), it detected 31 % there (24 % within 40 m), and the change of that map's \
value from one pose to the next correlates 0.31 with the change of m_i: without the houses and trees in front of \
them, a map of points predicts a view poorly.\n\n\
`[algorithm] preset = \"paper\"` selects the paper's method \
(Algorithms 1 and 2) in one line.";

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
    for area in 1..=3u8 {
        if let (Some(convcao), Some(semi)) = (of(Policy::ConvCao, area), of(Policy::SemiExhaustive, area)) {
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
        format!(
            "The climb rewards a slow start as much as a high end. The semi-exhaustive search, which ends above \
             ConvCAO on every area, climbs less: {}. The more a method gains within its first ten steps, the lower \
             its climb, however high it ends.",
            rows.join("; ")
        )
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.2}"))
}

/// `reuse_note`: how runs taken from an earlier suite were checked (`swarm experiment --reuse`).
pub fn render(all: &[ConditionRuns], reuse_note: Option<&str>) -> String {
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
    if let Some(note) = climb_note(all) {
        let _ = writeln!(s, "{note}\n");
    }
    let _ = writeln!(s, "{PAPER}\n");
    let _ = writeln!(s, "{CHANGES}\n");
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
        ("fig3-areas.png", "J(k) of ConvCAO on areas #1–#3, mean ± std over runs (the paper's Fig. 3)"),
        ("fig4-baselines.png", "ConvCAO against the semi-exhaustive search, random walk and stay (Fig. 4)"),
        ("fig5-density.png", "Where the UAVs spent their last 100 steps, all runs (Fig. 5)"),
        ("fig6-sizes.png", "J(k) over area #1 for each swarm size (Fig. 6)"),
        ("fig7-violin.png", "J over the last 100 steps per swarm size (Fig. 7)"),
    ] {
        let _ = writeln!(s, "![{caption}]({file})\n\n*{caption}.*\n");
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
        let condition = Condition { policy, area: 2, uavs: 4, steps: 200, seeds: vec![0] };
        ConditionRuns { condition, runs: vec![RunSummary::from_j(0, j)] }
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
    }
}
