use super::*;
use crate::constraints::{ConstraintConfig, ObstacleMap};
use convcao_proto::OperationalArea;

fn area() -> OperationalArea {
    OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 }
}

fn constraints<'a>(
    area: &'a OperationalArea,
    obstacles: &'a ObstacleMap,
    others: &'a [MonitorPose],
) -> Constraints<'a> {
    Constraints { config: ConstraintConfig::default(), area, obstacles, altitude_m: 14.0, others }
}

/// On a smooth objective with its peak at (20, 10), yaw 1 rad, Algorithm 2 with exact undivided Δ climbs to it.
#[test]
fn climbs_a_smooth_objective() {
    let peak = MonitorPose::new(20.0, 10.0, 1.0);
    let objective =
        |p: &MonitorPose| -(p.planar_distance(&peak) / 10.0).powi(2) - 2.0 * p.yaw_difference(&peak).powi(2);
    let (area, obstacles) = (area(), ObstacleMap::new());
    let mut cao = Cao::new(CaoParams::paper(), 3).unwrap();
    let mut pose = MonitorPose::new(-20.0, -15.0, -2.0);
    let start = pose.planar_distance(&peak);
    let mut previous = None;
    for _ in 0..300 {
        let j = objective(&pose);
        cao.observe(pose, previous.map(|pj| j - pj));
        previous = Some(j);
        pose = cao.decide(pose, &constraints(&area, &obstacles, &[])).target;
    }
    assert!(pose.planar_distance(&peak) < 0.1 * start, "ended {:.1} m from the peak", pose.planar_distance(&peak));
    assert!(pose.yaw_difference(&peak).abs() < 0.2, "yaw off by {:.2} rad", pose.yaw_difference(&peak));
}

#[test]
fn same_seed_same_decisions_other_seed_other_decisions() {
    let (area, obstacles) = (area(), ObstacleMap::new());
    let run = |seed| {
        let mut cao = Cao::new(CaoParams::paper(), seed).unwrap();
        let mut pose = MonitorPose::new(0.0, 0.0, 0.0);
        let mut out = Vec::new();
        for i in 0..40 {
            cao.observe(pose, (i > 0).then(|| (pose.x * 0.1).sin()));
            pose = cao.decide(pose, &constraints(&area, &obstacles, &[])).target;
            out.push(pose);
        }
        out
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn candidates_respect_alpha_and_hold_when_boxed_in() {
    let (area, obstacles) = (area(), ObstacleMap::new());
    let mut cao = Cao::new(CaoParams::paper(), 1).unwrap();
    let here = MonitorPose::new(0.0, 0.0, 0.0);
    cao.observe(here, None);
    let d = cao.decide(here, &constraints(&area, &obstacles, &[]));
    assert!((d.alpha - 1.1).abs() < 1e-12);
    assert!(d.target.planar_distance(&here) <= 3.5 * 1.1 + 1e-9);
    assert!(d.target.yaw_difference(&here).abs() <= 11f64.to_radians() + 1e-9);
    assert_eq!(d.valid, 40);
    // UAVs all around, so that every reachable point is within the 3 m separation of one of them.
    let ring: Vec<MonitorPose> = (0..12)
        .map(|i| {
            let a = i as f64 * std::f64::consts::PI / 6.0;
            MonitorPose::new(2.0 * a.cos(), 2.0 * a.sin(), 0.0)
        })
        .chain([here])
        .collect();
    let d = cao.decide(here, &constraints(&area, &obstacles, &ring));
    assert!(d.held);
    assert_eq!(d.target, here);
    assert_eq!(d.valid, 0);
    assert_eq!(d.rejected, vec![(Violation::TooCloseToUav, 40)]);
}

#[test]
fn stays_inside_the_area_while_pushed_outwards() {
    // The objective grows without bound outwards; the UAV must stop at the margin.
    let area = OperationalArea::Circle { center: [0.0, 0.0], radius: 30.0 };
    let obstacles = ObstacleMap::new();
    let mut cao = Cao::new(CaoParams::paper(), 5).unwrap();
    let mut pose = MonitorPose::new(0.0, 0.0, 0.0);
    let mut previous: Option<f64> = None;
    for _ in 0..200 {
        let j = pose.x;
        cao.observe(pose, previous.map(|p| j - p));
        previous = Some(j);
        pose = cao.decide(pose, &constraints(&area, &obstacles, &[])).target;
        assert!(area.contains_with_margin(pose.x, pose.y, 1.0 - 1e-9));
    }
    assert!(pose.x > 25.0, "should press against the boundary, got x = {:.1}", pose.x);
}

#[test]
fn observe_ignores_missing_and_non_finite_deltas() {
    let mut cao = Cao::new(CaoParams::paper(), 0).unwrap();
    let p = MonitorPose::new(1.0, 2.0, 0.0);
    assert!(!cao.observe(p, Some(1.0)), "a Δ before the anchor sample has nothing to add to");
    assert!(cao.observe(p, None));
    assert!(cao.observe(p, Some(0.5)));
    assert!(!cao.observe(p, None));
    assert!(!cao.observe(p, Some(f64::NAN)));
    assert!(cao.observe(p, Some(0.25)));
    assert_eq!((cao.local_objective(), cao.samples()), (0.75, 3));
    for _ in 0..100 {
        cao.observe(p, Some(0.0));
    }
    assert_eq!(cao.samples(), 30, "window holds T samples");
}

#[test]
fn bad_parameters_name_the_field() {
    let mut p = CaoParams::paper();
    p.candidates = 0;
    assert_eq!(Cao::new(p, 0).unwrap_err().field, "candidates");
    let mut p = CaoParams::paper();
    p.alpha = AlphaSchedule::Paper { start: 1.1, period: 300.0, floor: 0.0 };
    assert_eq!(Cao::new(p, 0).unwrap_err().field, "alpha");
    let mut p = CaoParams::paper();
    p.ridge = f64::NAN;
    assert_eq!(Cao::new(p, 0).unwrap_err().field, "ridge");
    assert!(CaoParams::authors_code(300).validate().is_ok());
}

#[test]
fn ridge_selection_reads_from_a_file_and_refuses_unknown_names() {
    let p: CaoParams = convcao_process::config::parse("ridge_selection = \"gcv\"\n").unwrap();
    assert_eq!(p.ridge_selection, RidgeSelection::Gcv);
    assert_eq!(CaoParams::default().ridge_selection, RidgeSelection::Gcv);
    assert_eq!(CaoParams::paper().ridge_selection, RidgeSelection::Fixed);
    let e = convcao_process::config::parse::<CaoParams>("ridge_selection = \"loo\"\n").unwrap_err();
    assert!(e.contains("ridge_selection") || e.contains("loo"), "{e}");
}

/// With λ chosen by GCV, Algorithm 2 still climbs a noisy objective: from 50 m away it ends near the peak,
/// as the fixed ridge does. (Where GCV pays, in the city, is measured in the report, not here.)
#[test]
fn gcv_climbs_a_noisy_objective() {
    use rand::{RngExt, SeedableRng};
    let peak = MonitorPose::new(25.0, 0.0, 0.0);
    let (area, obstacles) = (area(), ObstacleMap::new());
    let end = |selection, seed| {
        let params = CaoParams { ridge_selection: selection, window: 60, ..CaoParams::paper() };
        let mut cao = Cao::new(params, seed).unwrap();
        let mut noise = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 1000);
        let mut pose = MonitorPose::new(-25.0, 0.0, 0.0);
        let mut previous = None;
        for _ in 0..150 {
            let j = -(pose.planar_distance(&peak) / 10.0).powi(2) + noise.random_range(-1.0..1.0);
            cao.observe(pose, previous.map(|pj| j - pj));
            previous = Some(j);
            pose = cao.decide(pose, &constraints(&area, &obstacles, &[])).target;
        }
        pose.planar_distance(&peak)
    };
    let mean = |selection| (0..20).map(|s| end(selection, s)).sum::<f64>() / 20.0;
    let (fixed, gcv) = (mean(RidgeSelection::Fixed), mean(RidgeSelection::Gcv));
    assert!(gcv < 8.0 && fixed < 8.0, "mean distance left to the peak: GCV {gcv:.1} m, fixed ridge {fixed:.1} m");
}
