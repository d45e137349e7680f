//! `against.png`, beside `against.json`: for each paired condition, every seed as a point, its final J in the
//! earlier experiment across and in this one up, over the diagonal of no change. Green above it (higher here),
//! red below, grey on it: what the sign test counts, and how far each seed moved, at a glance.

use super::against::{Pairing, SeedPair, p_value};
use convcao_plot::chart::{Chart, grid, nice_ticks};
use convcao_sim_server::image_io::Canvas;

const HIGHER: [u8; 3] = [30, 140, 60];
const LOWER: [u8; 3] = [200, 40, 40];
const TIE: [u8; 3] = [120, 120, 120];
const DIAGONAL: [u8; 3] = [90, 90, 90];
const PANEL: (u32, u32) = (640, 520);

/// What the panels call the two experiments, e.g. their output directories' names: a change flown against the
/// default has the same condition id on both sides, and only where each was flown tells them apart.
#[derive(Debug, Clone, Copy)]
pub struct Sides<'a> {
    /// This invocation's runs, drawn up.
    pub here: &'a str,
    /// The earlier runs, drawn across.
    pub there: &'a str,
}

/// One panel per pairing, two to a row; `None` when nothing was paired.
pub fn picture(pairings: &[Pairing], sides: Sides) -> Option<Canvas> {
    let panels: Vec<Canvas> = pairings.iter().filter(|p| !p.seeds.is_empty()).map(|p| panel(p, sides)).collect();
    (!panels.is_empty()).then(|| grid(panels, 2))
}

fn panel(p: &Pairing, sides: Sides) -> Canvas {
    let (lo, top) = axes(&p.seeds);
    let title = title(p, sides);
    let x_label = format!("final J, sign test p = {}, median ratio {:.3}", p_value(p.sign_test_p), p.median_ratio);
    let mut chart = Chart::new(PANEL.0, PANEL.1, &title, &x_label, "J", (lo, top), (lo, top), true);
    let ties = p.pairs - p.better - p.worse;
    let (higher, lower, tied) =
        (format!("higher on {}", p.better), format!("lower on {}", p.worse), format!("tied on {ties}"));
    // The legend first: seeds above the diagonal at the low end fall in its corner and stay visible.
    chart.legend(&[(&higher, HIGHER), (&lower, LOWER), (&tied, TIE)]);
    chart.line(&[(lo, lo), (top, top)], DIAGONAL, 1);
    for s in &p.seeds {
        chart.dot(s.against_final_j, s.final_j, 4.0, colour(s));
    }
    chart.into_canvas()
}

/// Which runs are up and which across: the two experiments, and the conditions too where they differ.
fn title(p: &Pairing, sides: Sides) -> String {
    if p.condition == p.against {
        format!("{}: {} (up) against {} (across)", p.condition, sides.here, sides.there)
    } else {
        format!("{} {} (up) against {} {} (across)", sides.here, p.condition, sides.there, p.against)
    }
}

/// The range both axes share, so that the diagonal is y = x: a little below the least final J (not below 0) up
/// to the round tick the chart puts above the greatest.
fn axes(seeds: &[SeedPair]) -> (f64, f64) {
    let values = seeds.iter().flat_map(|s| [s.final_j, s.against_final_j]);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let margin = ((hi - lo) * 0.05).max(0.5);
    let (lo, hi) = ((lo - margin).max(0.0), hi + margin);
    (lo, *nice_ticks(lo, hi).last().expect("at least two ticks"))
}

fn colour(s: &SeedPair) -> [u8; 3] {
    match s.outcome() {
        std::cmp::Ordering::Greater => HIGHER,
        std::cmp::Ordering::Less => LOWER,
        std::cmp::Ordering::Equal => TIE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(final_j: f64, against_final_j: f64) -> SeedPair {
        SeedPair { seed: 0, final_j, against_final_j }
    }

    fn pairing(seeds: &[SeedPair]) -> Pairing {
        Pairing {
            condition: "convcao-a3-n4".into(),
            against: "stay-a3-n4".into(),
            pairs: seeds.len(),
            mean_final_j: 0.0,
            against_mean_final_j: 0.0,
            better: seeds.iter().filter(|s| s.final_j > s.against_final_j).count(),
            worse: seeds.iter().filter(|s| s.final_j < s.against_final_j).count(),
            median_ratio: 1.0,
            sign_test_p: 1.0,
            seeds: seeds.to_vec(),
        }
    }

    #[test]
    fn a_seed_is_coloured_by_the_side_that_won_it() {
        assert_eq!(colour(&pair(40.0, 10.0)), HIGHER);
        assert_eq!(colour(&pair(10.0, 40.0)), LOWER);
        assert_eq!(colour(&pair(25.0, 25.0)), TIE);
    }

    #[test]
    fn both_axes_share_one_range_that_holds_every_final_j_and_stays_at_or_above_zero() {
        let seeds = [pair(61.3, 37.4), pair(75.0, 52.0), pair(48.2, 29.9)];
        let (lo, top) = axes(&seeds);
        assert!(lo < 29.9 && lo > 25.0 && (75.0..=100.0).contains(&top), "{lo} {top}");
        assert_eq!(axes(&[pair(0.2, 0.1)]).0, 0.0);
        // All seeds equal: still a range, not a point.
        let (lo, top) = axes(&[pair(5.0, 5.0)]);
        assert!(top > lo && lo < 5.0 && top > 5.0);
    }

    const SIDES: Sides = Sides { here: "out-psi20", there: "out-base" };

    #[test]
    fn one_panel_per_pairing_two_to_a_row() {
        let p = pairing(&[pair(40.0, 10.0), pair(20.0, 60.0)]);
        let c = picture(&[p.clone(), p.clone(), p], SIDES).unwrap();
        assert_eq!((c.width, c.height), (2 * PANEL.0, 2 * PANEL.1));
        assert!(picture(&[], SIDES).is_none());
        assert!(picture(&[pairing(&[])], SIDES).is_none());
    }

    #[test]
    fn the_title_names_the_experiments_and_the_conditions_only_where_they_differ() {
        let mut p = pairing(&[pair(40.0, 10.0)]);
        assert_eq!(title(&p, SIDES), "out-psi20 convcao-a3-n4 (up) against out-base stay-a3-n4 (across)");
        p.against = p.condition.clone();
        assert_eq!(title(&p, SIDES), "convcao-a3-n4: out-psi20 (up) against out-base (across)");
    }
}
