//! `against.png`, beside `against.json`: for each paired condition, every seed as a point, its final J in the
//! earlier experiment across and in this one up, over the diagonal of no change. Green above it (higher here),
//! red below, grey on it: what the sign test counts, and how far each seed moved, at a glance.

use super::against::{Pairing, SeedPair, p_value};
use convcao_plot::RGBColor;
use convcao_plot::chart::{Axis, LineChart, Series};
use convcao_plot::figure::{Image, PlotResult, grid_size, panels, render};

const HIGHER: RGBColor = RGBColor(30, 140, 60);
const LOWER: RGBColor = RGBColor(200, 40, 40);
const TIE: RGBColor = RGBColor(120, 120, 120);
const DIAGONAL: RGBColor = RGBColor(90, 90, 90);
const PANEL: (u32, u32) = (560, 540);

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
pub fn picture(pairings: &[Pairing], sides: Sides) -> PlotResult<Option<Image>> {
    let shown: Vec<&Pairing> = pairings.iter().filter(|p| !p.seeds.is_empty()).collect();
    if shown.is_empty() {
        return Ok(None);
    }
    let (w, h) = grid_size(shown.len(), 2, PANEL);
    render(w, h, |area| {
        for (p, cell) in shown.iter().zip(panels(area, shown.len(), 2)) {
            panel(p, sides).draw(&cell)?;
        }
        Ok(())
    })
    .map(Some)
}

fn panel(p: &Pairing, sides: Sides) -> LineChart {
    let (lo, top) = axes(&p.seeds);
    let ties = p.pairs - p.better - p.worse;
    let test = format!("no change (sign test p = {}, median ratio {:.3})", p_value(p.sign_test_p), p.median_ratio);
    let x = Axis::new(format!("final J, {} (across)", sides.there), (lo, top));
    let y = Axis::new(format!("final J, {} (up)", sides.here), (lo, top));
    let of = |o: std::cmp::Ordering| -> Vec<(f64, f64)> {
        p.seeds.iter().filter(|s| s.outcome() == o).map(|s| (s.against_final_j, s.final_j)).collect()
    };
    LineChart::new(title(p, sides), x, y)
        .series(Series::line(test, DIAGONAL, vec![(lo, lo), (top, top)]).width(1))
        .series(Series::dots(format!("higher on {}", p.better), HIGHER, of(std::cmp::Ordering::Greater), 4))
        .series(Series::dots(format!("lower on {}", p.worse), LOWER, of(std::cmp::Ordering::Less), 4))
        .series(Series::dots(format!("tied on {ties}"), TIE, of(std::cmp::Ordering::Equal), 4))
}

/// Which runs are up and which across: the two experiments, and the conditions too where they differ.
fn title(p: &Pairing, sides: Sides) -> String {
    if p.condition == p.against {
        format!("{}, {} against {}", p.condition, sides.here, sides.there)
    } else {
        format!("{} {} against {} {}", sides.here, p.condition, sides.there, p.against)
    }
}

/// The range both axes share, so that the diagonal is y = x: a little below the least final J (not below 0) to
/// a little above the greatest.
fn axes(seeds: &[SeedPair]) -> (f64, f64) {
    let values = seeds.iter().flat_map(|s| [s.final_j, s.against_final_j]);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let margin = ((hi - lo) * 0.05).max(0.5);
    ((lo - margin).max(0.0), hi + margin)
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
    fn every_seed_is_a_dot_coloured_by_the_side_that_won_it() {
        let chart = panel(&pairing(&[pair(40.0, 10.0), pair(10.0, 40.0), pair(25.0, 25.0)]), SIDES);
        let dots: Vec<(RGBColor, &Vec<(f64, f64)>)> = chart.series[1..].iter().map(|s| (s.color, &s.points)).collect();
        assert_eq!(dots, [(HIGHER, &vec![(10.0, 40.0)]), (LOWER, &vec![(40.0, 10.0)]), (TIE, &vec![(25.0, 25.0)])]);
        let labels: Vec<_> = chart.series.iter().filter_map(|s| s.label.clone()).collect();
        assert_eq!(
            labels,
            ["no change (sign test p = 1.000, median ratio 1.000)", "higher on 1", "lower on 1", "tied on 1"]
        );
    }

    #[test]
    fn both_axes_share_one_range_that_holds_every_final_j_and_stays_at_or_above_zero() {
        let seeds = [pair(61.3, 37.4), pair(75.0, 52.0), pair(48.2, 29.9)];
        let (lo, top) = axes(&seeds);
        assert!(lo < 29.9 && lo > 25.0 && (75.0..=80.0).contains(&top), "{lo} {top}");
        assert_eq!(axes(&[pair(0.2, 0.1)]).0, 0.0);
        // All seeds equal: still a range, not a point.
        let (lo, top) = axes(&[pair(5.0, 5.0)]);
        assert!(top > lo && lo < 5.0 && top > 5.0);
    }

    const SIDES: Sides = Sides { here: "out-psi20", there: "out-base" };

    #[test]
    fn one_panel_per_pairing_two_to_a_row() {
        let p = pairing(&[pair(40.0, 10.0), pair(20.0, 60.0)]);
        let c = picture(&[p.clone(), p.clone(), p], SIDES).unwrap().unwrap();
        assert_eq!((c.width, c.height), (2 * PANEL.0, 2 * PANEL.1));
        assert!(picture(&[], SIDES).unwrap().is_none());
        assert!(picture(&[pairing(&[])], SIDES).unwrap().is_none());
    }

    #[test]
    fn the_title_names_the_experiments_and_the_conditions_only_where_they_differ() {
        let mut p = pairing(&[pair(40.0, 10.0)]);
        assert_eq!(title(&p, SIDES), "out-psi20 convcao-a3-n4 against out-base stay-a3-n4");
        p.against = p.condition.clone();
        assert_eq!(title(&p, SIDES), "convcao-a3-n4, out-psi20 against out-base");
    }
}
