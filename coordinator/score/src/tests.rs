use super::*;
use convcao_proto::Point3;

fn det(class: u16, confidence: f32, x: f64, y: f64) -> Detection {
    Detection { class: ClassId(class), confidence, point: Point3::new(x, y, 0.5) }
}

fn j(uavs: &[(u32, Vec<Detection>)]) -> ScoreReport {
    let views: Vec<_> = uavs.iter().map(|(u, d)| UavDetections { uav: UavId(*u), detections: d }).collect();
    score(&views, &ScoreConfig::default()).unwrap()
}

#[test]
fn an_object_seen_twice_counts_once_with_its_best_confidence() {
    let r = j(&[(0, vec![det(0, 0.6, 0.0, 0.0)]), (1, vec![det(0, 0.8, 1.0, 1.0)])]);
    assert_eq!(r.j, 0.800000011920929); // 0.8f32 as f64
    assert_eq!((r.unique_objects, r.matches), (1, 1));
    assert_eq!(r.own_scores, vec![(UavId(0), 0.0), (UavId(1), 0.8f32 as f64)]);
}

#[test]
fn different_classes_or_far_apart_are_different_objects() {
    let r = j(&[(0, vec![det(0, 0.5, 0.0, 0.0)]), (1, vec![det(2, 0.5, 0.5, 0.0), det(0, 0.5, 2.6, 0.0)])]);
    assert_eq!(r.unique_objects, 3);
    assert_eq!(r.j, 1.5);
}

#[test]
fn one_uav_never_deduplicates_its_own_detections() {
    let r = j(&[(0, vec![det(0, 0.5, 0.0, 0.0), det(0, 0.5, 0.3, 0.0)])]);
    assert_eq!((r.unique_objects, r.j), (2, 1.0));
}

#[test]
fn matching_is_one_to_one_and_nearest_first() {
    // UAV 0 sees two cars 2 m apart; UAV 1 sees one car between them, nearer the first.
    let r = j(&[(0, vec![det(0, 0.5, 0.0, 0.0), det(0, 0.5, 2.0, 0.0)]), (1, vec![det(0, 0.75, 0.8, 0.0)])]);
    assert_eq!(r.matches, 1);
    assert_eq!(r.unique_objects, 2);
    assert_eq!(r.j, 1.25);
}

#[test]
fn a_chain_is_read_as_the_better_of_its_interpretations() {
    // a (UAV 0) and b (UAV 1) are 4 m apart; c (UAV 2) lies between, matched to both.
    let r = j(&[(0, vec![det(0, 0.5, 0.0, 0.0)]), (1, vec![det(0, 0.5, 4.0, 0.0)]), (2, vec![det(0, 0.75, 2.0, 0.0)])]);
    assert_eq!(r.matches, 2);
    assert_eq!(r.j, 1.0, "a and b as two objects beat c alone");
}

#[test]
fn bad_input_is_a_typed_error() {
    let nan = vec![Detection { class: ClassId::CAR, confidence: 0.5, point: Point3::new(f64::NAN, 0.0, 0.0) }];
    let views = [UavDetections { uav: UavId(0), detections: &nan }];
    assert!(matches!(score(&views, &ScoreConfig::default()), Err(ScoreError::BadDetection { index: 0, .. })));
    let conf = vec![det(0, 1.5, 0.0, 0.0)];
    let views = [UavDetections { uav: UavId(0), detections: &conf }];
    assert!(score(&views, &ScoreConfig::default()).is_err());
    let ok = vec![det(0, 0.5, 0.0, 0.0)];
    let twice = [UavDetections { uav: UavId(3), detections: &ok }, UavDetections { uav: UavId(3), detections: &ok }];
    assert_eq!(score(&twice, &ScoreConfig::default()), Err(ScoreError::DuplicateUav(UavId(3))));
    assert_eq!(score(&[], &ScoreConfig { match_radius_m: 0.0 }), Err(ScoreError::BadRadius(0.0)));
}

#[test]
fn nothing_scores_zero() {
    let r = j(&[]);
    assert_eq!((r.j, r.unique_objects, r.detections), (0.0, 0, 0));
    let r = j(&[(0, vec![]), (1, vec![])]);
    assert_eq!(r.j, 0.0);
}

#[test]
fn the_unique_objects_are_the_counted_detections_with_the_uavs_that_saw_them() {
    // A car seen by UAVs 3 and 5 (best by 5), a truck by 3 alone, and UAV 7's car far from both.
    let uavs = [
        (3, vec![det(0, 0.6, 0.0, 0.0), det(1, 0.4, 10.0, 0.0)]),
        (5, vec![det(0, 0.9, 1.0, 0.0)]),
        (7, vec![det(0, 0.5, 40.0, 0.0)]),
    ];
    let views: Vec<_> = uavs.iter().map(|(u, d)| UavDetections { uav: UavId(*u), detections: d }).collect();
    let scene = Scene::new(&views, &ScoreConfig::default()).unwrap();
    let mut objects = scene.objects();
    objects.sort_by(|a, b| a.point.x.total_cmp(&b.point.x));
    let seen: Vec<(u16, f64, Vec<u32>)> =
        objects.iter().map(|o| (o.class.0, o.point.x, o.seen_by.iter().map(|u| u.0).collect())).collect();
    assert_eq!(seen, vec![(0, 1.0, vec![3, 5]), (1, 10.0, vec![3]), (0, 40.0, vec![7])]);
    let sum: f64 = objects.iter().map(|o| o.confidence).sum();
    assert_eq!(sum, scene.report().j, "the objects' confidences are J");
    assert_eq!(objects.len(), scene.report().unique_objects);
}
