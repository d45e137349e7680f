//! Property tests of the unique-object score and of Algorithm 1's counterfactuals.

use convcao_proto::messages::Detection;
use convcao_proto::{ClassId, MonitorPose, Point3, UavId};
use convcao_score::Counterfactual;
use convcao_score::{ContributionConfig, DeltaMode, UavStep, contributions};
use convcao_score::{Scene, ScoreConfig, UavDetections, score};
use proptest::prelude::*;

type Swarm = Vec<(u32, Vec<Detection>)>;

/// Detections crowded into a 12 m square so that matches, chains and near-ties are common. With `grid`,
/// coordinates snap to 0.5 m so that exact distance ties happen too.
fn detections(max: usize, grid: bool) -> impl Strategy<Value = Vec<Detection>> {
    proptest::collection::vec((0u16..2, 0.0f32..=1.0, 0.0f64..12.0, 0.0f64..12.0, 0.0f64..1.5), 0..max).prop_map(
        move |v| {
            v.into_iter()
                .map(|(c, conf, x, y, z)| {
                    let s = |a: f64| if grid { (a * 2.0).round() / 2.0 } else { a };
                    Detection { class: ClassId(c), confidence: conf, point: Point3::new(s(x), s(y), s(z)) }
                })
                .collect()
        },
    )
}

/// One to five UAVs with scattered ids.
fn swarm() -> impl Strategy<Value = Swarm> {
    any::<bool>().prop_flat_map(|grid| {
        proptest::collection::vec(detections(10, grid), 1..6)
            .prop_map(|v| v.into_iter().enumerate().map(|(i, d)| (i as u32 * 7 % 11, d)).collect())
    })
}

fn views(s: &Swarm) -> Vec<UavDetections<'_>> {
    s.iter().map(|(u, d)| UavDetections { uav: UavId(*u), detections: d }).collect()
}

fn j(s: &Swarm) -> f64 {
    score(&views(s), &ScoreConfig::default()).unwrap().j
}

/// Fisher–Yates with a tiny xorshift, so the shuffle itself is part of the shrinkable input.
fn shuffle<T>(v: &mut [T], state: &mut u64) {
    for i in (1..v.len()).rev() {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        v.swap(i, (*state % (i as u64 + 1)) as usize);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn order_of_uavs_and_detections_does_not_matter(s in swarm(), seed in any::<u64>()) {
        let mut shuffled = s.clone();
        let mut state = seed | 1;
        shuffle(&mut shuffled, &mut state);
        for (_, d) in &mut shuffled {
            shuffle(d, &mut state);
        }
        let a = score(&views(&s), &ScoreConfig::default()).unwrap();
        let b = score(&views(&shuffled), &ScoreConfig::default()).unwrap();
        prop_assert_eq!(a.j, b.j);
        prop_assert_eq!(a.unique_objects, b.unique_objects);
        prop_assert_eq!(a.matches, b.matches);
        prop_assert_eq!(a.own_scores, b.own_scores);
    }

    #[test]
    fn j_is_bounded_by_the_sum_of_confidences_and_by_the_best_one(s in swarm()) {
        let all = || s.iter().flat_map(|(_, d)| d.iter()).map(|d| d.confidence as f64);
        let (total, best): (f64, f64) = (all().sum(), all().fold(0.0, f64::max));
        let value = j(&s);
        prop_assert!(value <= total + 1e-9, "J {} > Σ {}", value, total);
        prop_assert!(value >= best - 1e-9, "J {} < best single {}", value, best);
    }

    #[test]
    fn adding_a_uav_never_lowers_j(s in swarm(), extra in detections(12, false)) {
        let before = j(&s);
        let mut more = s.clone();
        more.push((1000, extra));
        prop_assert!(j(&more) >= before - 1e-9, "{} < {}", j(&more), before);
    }

    #[test]
    fn an_object_seen_by_two_uavs_counts_once_with_the_higher_confidence(
        c1 in 0.0f32..=1.0, c2 in 0.0f32..=1.0, dx in -1.7f64..1.7, dy in -1.7f64..1.7,
    ) {
        let a = Detection { class: ClassId::CAR, confidence: c1, point: Point3::new(10.0, 10.0, 0.7) };
        let b = Detection { class: ClassId::CAR, confidence: c2, point: Point3::new(10.0 + dx, 10.0 + dy, 0.7) };
        let s: Swarm = vec![(0, vec![a]), (1, vec![b])];
        let r = score(&views(&s), &ScoreConfig::default()).unwrap();
        prop_assert_eq!(r.unique_objects, 1);
        prop_assert_eq!(r.j, c1.max(c2) as f64);
    }

    /// The incremental counterfactual equals an honest full re-scoring, for every UAV.
    #[test]
    fn counterfactual_equals_full_rescoring(s in swarm(), prev in proptest::collection::vec(detections(10, false), 6)) {
        let scene = Scene::new(&views(&s), &ScoreConfig::default()).unwrap();
        for (k, (uav, _)) in s.iter().enumerate() {
            let replacement = &prev[k];
            let mut cf = s.clone();
            cf[k].1 = replacement.clone();
            let honest = j(&s) - j(&cf);
            let fast = scene.replacement_loss(UavId(*uav), replacement).unwrap();
            prop_assert!((honest - fast).abs() < 1e-9, "uav {}: honest {} fast {}", uav, honest, fast);
        }
        // A UAV that is not in the scene just adds its detections.
        let absent = scene.replacement_loss(UavId(5000), &prev[0]).unwrap();
        let mut with = s.clone();
        with.push((5000, prev[0].clone()));
        prop_assert!((absent - (j(&s) - j(&with))).abs() < 1e-9);
    }

    /// Δ_i is exactly zero when UAV i's detections did not change, whatever the others did.
    #[test]
    fn delta_is_zero_for_unchanged_detections(s in swarm(), others_before in swarm(), dx in 0.5f64..3.0) {
        let pose = |u: u32, x: f64| MonitorPose::new(u as f64 + x, 0.0, 0.0);
        let now: Vec<UavStep<'_>> =
            s.iter().map(|(u, d)| UavStep { uav: UavId(*u), pose: pose(*u, dx), detections: d }).collect();
        // Previous step: UAV s[0] had the same detections; the others had other ones.
        let mut before: Vec<UavStep<'_>> = others_before
            .iter()
            .filter(|(u, _)| *u != s[0].0)
            .map(|(u, d)| UavStep { uav: UavId(*u), pose: pose(*u, 0.0), detections: d })
            .collect();
        before.push(UavStep { uav: UavId(s[0].0), pose: pose(s[0].0, 0.0), detections: &s[0].1 });
        for mode in [DeltaMode::PAPER, DeltaMode::Undivided] {
            let out = contributions(&now, &before, &ContributionConfig { delta: mode, ..ContributionConfig::paper() }).unwrap();
            let c = out.contributions.iter().find(|c| c.uav == UavId(s[0].0)).unwrap();
            prop_assert_eq!(c.delta, Some(0.0));
            prop_assert_eq!(c.counterfactual_j, Some(out.report.j));
        }
    }
}

#[test]
fn delta_is_divided_by_the_weighted_step_norm() {
    let car = |c: f32, x: f64| Detection { class: ClassId::CAR, confidence: c, point: Point3::new(x, 0.0, 0.5) };
    let (old, new) = (vec![car(0.25, 0.0)], vec![car(0.25, 0.0), car(0.5, 20.0)]);
    let now = [UavStep { uav: UavId(1), pose: MonitorPose::new(3.0, 4.0, 0.1), detections: &new }];
    let before = [UavStep { uav: UavId(1), pose: MonitorPose::new(0.0, 0.0, 0.0), detections: &old }];
    let paper = contributions(&now, &before, &ContributionConfig::paper()).unwrap();
    let c = &paper.contributions[0];
    let norm = (25.0f64 + (20.0f64 * 0.1).powi(2)).sqrt();
    assert!((c.step_norm.unwrap() - norm).abs() < 1e-12);
    assert!((c.delta.unwrap() - 0.5 / norm).abs() < 1e-12);
    assert!((c.counterfactual_j.unwrap() - 0.25).abs() < 1e-12);
    let undivided = ContributionConfig { delta: DeltaMode::Undivided, ..ContributionConfig::paper() };
    let raw = contributions(&now, &before, &undivided).unwrap();
    assert!((raw.contributions[0].delta.unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn a_new_member_has_no_delta_and_a_tiny_step_is_guarded() {
    let car = [Detection { class: ClassId::CAR, confidence: 0.5, point: Point3::new(0.0, 0.0, 0.5) }];
    let other = [Detection { class: ClassId::CAR, confidence: 0.25, point: Point3::new(9.0, 0.0, 0.5) }];
    let pose = MonitorPose::new(1.0, 1.0, 0.0);
    let now = [UavStep { uav: UavId(0), pose, detections: &car }, UavStep { uav: UavId(9), pose, detections: &car }];
    let before = [UavStep { uav: UavId(0), pose, detections: &other }];
    let out = contributions(&now, &before, &ContributionConfig::paper()).unwrap();
    let (stayed, joined) = (&out.contributions[0], &out.contributions[1]);
    assert_eq!(stayed.step_norm, Some(0.0));
    // J = 0.5 (the shared car); with UAV 0's old view: 0.5 + 0.25. Δ = −0.25 / ε.
    assert!((stayed.delta.unwrap() - (-0.25 / 0.05)).abs() < 1e-9, "{stayed:?}");
    assert_eq!(joined.delta, None);
    assert_eq!(joined.counterfactual_j, Some(0.5), "J without UAV 9 loses nothing: UAV 0 sees the car too");
}

#[test]
fn a_moving_car_seen_by_two_uavs_biases_the_paper_counterfactual_but_not_the_marginal_one() {
    // Both UAVs see one car at each step; it drove 10 m between the steps. Nobody moved, nothing changed in
    // what either UAV contributes: the right Δ is 0.
    let car = |x: f64| [Detection { class: ClassId::CAR, confidence: 0.5, point: Point3::new(x, 0.0, 0.5) }];
    let (then, now_seen) = (car(0.0), car(10.0));
    let (p0, p1) = (MonitorPose::new(0.0, -20.0, 1.5), MonitorPose::new(0.0, 20.0, -1.5));
    let now = [
        UavStep { uav: UavId(0), pose: p0, detections: &now_seen },
        UavStep { uav: UavId(1), pose: p1, detections: &now_seen },
    ];
    let before = [
        UavStep { uav: UavId(0), pose: p0, detections: &then },
        UavStep { uav: UavId(1), pose: p1, detections: &then },
    ];
    let undivided = |counterfactual| ContributionConfig {
        delta: DeltaMode::Undivided,
        counterfactual,
        ..ContributionConfig::paper()
    };
    let paper = contributions(&now, &before, &undivided(Counterfactual::PreviousDetections)).unwrap();
    // J_cf,0 holds the stale car and the current one: 1.0 > J = 0.5.
    assert!(paper.contributions.iter().all(|c| (c.delta.unwrap() + 0.5).abs() < 1e-12), "{paper:?}");
    let marginal = contributions(&now, &before, &undivided(Counterfactual::MarginalDifference)).unwrap();
    assert!(marginal.contributions.iter().all(|c| c.delta == Some(0.0)), "{marginal:?}");
    // J_cf,i is computed where Δ is taken against it, and only there.
    assert!(paper.contributions.iter().all(|c| c.counterfactual_j == Some(1.0)), "{paper:?}");
    assert!(marginal.contributions.iter().all(|c| c.counterfactual_j.is_none()), "{marginal:?}");
    // A UAV that starts seeing a car nobody else sees gains its confidence either way.
    let alone = car(50.0);
    let now = [UavStep { uav: UavId(0), pose: p0, detections: &alone }];
    let before = [UavStep { uav: UavId(0), pose: p0, detections: &[] }];
    for mode in [Counterfactual::PreviousDetections, Counterfactual::MarginalDifference] {
        let out = contributions(&now, &before, &undivided(mode)).unwrap();
        assert_eq!(out.contributions[0].delta, Some(0.5), "{mode:?}");
    }
}
