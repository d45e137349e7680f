//! 3-D localisation on simulator frames: ground-truth boxes (standing in for a perfect detector) lifted with
//! the rendered depth land near the objects' true centres.

use convcao_agent::detect::BoxDetection;
use convcao_agent::detect::localise::{LocaliseConfig, localise};
use convcao_proto::{MonitorPose, Point3, UavId};
use convcao_sim_server::camera::CameraSpec;
use convcao_sim_server::dataset::sample_pose;
use convcao_sim_server::truth;
use convcao_sim_server::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn localisation_error_within_40_m_has_a_median_below_half_a_metre() {
    let mut world = World::new(11, CameraSpec::default());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut errors: Vec<f64> = Vec::new();
    for i in 0..30 {
        world.advance();
        let area = world.city.areas[i % 3].clone();
        let pose: MonitorPose = sample_pose(&mut rng, &area);
        world.despawn(UavId(0));
        world.spawn(UavId(0), (i % 4) as u32, pose);
        let camera = world.camera_of(&world.uavs[&UavId(0)]);
        let objects = world.traffic.objects();
        let frame = world.render(&camera, &objects);
        let seen: Vec<_> = truth::in_view(&camera, &frame, &objects)
            .into_iter()
            .filter(|o| o.visible_fraction >= 0.6 && o.range_m <= 40.0 && o.visible_px >= 30)
            .collect();
        let boxes: Vec<BoxDetection> = seen
            .iter()
            .map(|o| BoxDetection { class: o.class_id, confidence: 0.9, bbox: o.bbox.map(|v| v as f32) })
            .collect();
        let found = localise(&boxes, &frame.depth, &camera.k, &camera.pose(), &LocaliseConfig::default());
        assert_eq!(found.len(), boxes.len(), "every box with depth is localised, in order");
        for (d, o) in found.iter().zip(&seen) {
            errors.push(d.point.distance(&Point3::new(o.position[0], o.position[1], o.position[2])));
        }
    }
    assert!(errors.len() >= 50, "only {} objects within 40 m", errors.len());
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    let p90 = errors[errors.len() * 9 / 10];
    eprintln!("{} objects: median error {median:.3} m, 90th percentile {p90:.3} m", errors.len());
    assert!(median <= 0.5, "median localisation error {median:.3} m");
}

#[test]
fn a_box_without_depth_is_dropped_with_its_confidence() {
    let spec = CameraSpec::default();
    let k = spec.intrinsics();
    let camera = convcao_sim_server::camera::Camera::new(spec, Point3::new(0.0, 0.0, 14.0), 0.0);
    let mut depth = vec![20.0f32; 320 * 240];
    for v in 0..120 {
        for u in 0..160 {
            depth[v * 320 + u] = 0.0; // sky in the top-left quarter
        }
    }
    let boxes = [
        BoxDetection { class: convcao_proto::ClassId::CAR, confidence: 0.3, bbox: [10.0, 10.0, 60.0, 60.0] },
        BoxDetection { class: convcao_proto::ClassId::PERSON, confidence: 0.8, bbox: [200.0, 150.0, 220.0, 190.0] },
    ];
    let found = localise(&boxes, &depth, &k, &camera.pose(), &LocaliseConfig::default());
    assert_eq!(found.len(), 1);
    assert_eq!((found[0].class, found[0].confidence), (convcao_proto::ClassId::PERSON, 0.8));
}
