use super::*;
use crate::camera::CameraSpec;

fn camera(x: f64, y: f64, yaw: f64) -> Camera {
    Camera::new(CameraSpec::default(), Point3::new(x, y, 14.0), yaw)
}

fn draw(camera: &Camera, city: &City, solids: &[Solid]) -> Frame {
    let index = SolidIndex::new(solids, 32.0);
    render(camera, &View { city, statics: solids, index: &index, dynamic: &[] })
}

/// Angle below the horizon of the ray through row v of the centre column.
fn depression(cam: &Camera, v: usize) -> f64 {
    45f64.to_radians() + ((v as f64 + 0.5 - cam.k.cy) / cam.k.fy).atan()
}

#[test]
fn depth_of_the_ground_plane_matches_geometry() {
    let city = City::generate(0);
    let cam = camera(1000.0, 1000.0, 0.3); // over open ground, outside the city
    let frame = draw(&cam, &city, &[]);
    let u = 160;
    let mut checked = 0;
    for v in 0..240 {
        let angle = depression(&cam, v);
        let expected = 14.0 / angle.sin();
        let got = frame.depth[v * 320 + u] as f64;
        if expected <= MAX_RANGE_M {
            assert!((got - expected).abs() / expected < 0.01, "row {v}: {got} vs {expected}");
            checked += 1;
        }
    }
    assert!(checked > 200);
}

#[test]
fn depth_of_a_box_matches_geometry() {
    let city = City::generate(0);
    let cam = camera(1000.0, 1000.0, 0.0);
    let wall = Solid::building([1010.0, 950.0], [1012.0, 1050.0], 40.0, [200, 200, 200]);
    let frame = draw(&cam, &city, &[wall]);
    for v in 0..240 {
        let angle = depression(&cam, v);
        let z_at_wall = 14.0 - 10.0 * angle.tan();
        let got = frame.depth[v * 320 + 160] as f64;
        if z_at_wall > 0.05 {
            let expected = 10.0 / angle.cos();
            assert!((got - expected).abs() / expected < 0.01, "row {v}: {got} vs {expected}");
        } else if z_at_wall < -0.05 {
            let expected = 14.0 / angle.sin();
            assert!((got - expected).abs() / expected < 0.01, "row {v} (ground): {got} vs {expected}");
        }
    }
}

#[test]
fn unprojected_object_pixels_land_on_the_object() {
    let city = City::generate(0);
    let cam = camera(1000.0, 1000.0, 0.0);
    let car = Solid {
        center: Point3::new(1016.0, 1001.5, 0.75),
        half: [2.25, 0.9, 0.75],
        yaw: 0.4,
        color: [180, 30, 30],
        material: Material::Paint,
        object: 7,
    };
    let frame = draw(&cam, &city, &[car]);
    let mut pixels = 0;
    for (i, _) in frame.ids.iter().enumerate().filter(|(_, id)| **id == 7) {
        let (u, v) = ((i % 320) as f64 + 0.5, (i / 320) as f64 + 0.5);
        let p = cam.unproject(u, v, frame.depth[i] as f64);
        assert!(car.distance(&p) < 0.2, "pixel ({u},{v}) unprojects {:.3} m off the car", car.distance(&p));
        pixels += 1;
    }
    assert!(pixels > 100, "the car covers {pixels} px");
    let (amodal, bbox) = coverage(&cam, &[&car]);
    assert_eq!(amodal, pixels, "nothing occludes it");
    assert!(bbox.is_some());
}

#[test]
fn frames_are_reproducible_and_textured() {
    let city = City::generate(4);
    let index = SolidIndex::new(&city.solids, 32.0);
    let view = View { city: &city, statics: &city.solids, index: &index, dynamic: &[] };
    let cam = camera(-30.0, -20.0, 0.8);
    let (a, b) = (render(&cam, &view), render(&cam, &view));
    assert_eq!(a, b);
    let distinct: std::collections::HashSet<&[u8]> = a.rgb.chunks(3).collect();
    assert!(distinct.len() > 300, "{} colours", distinct.len());
}

#[test]
fn index_query_finds_what_brute_force_finds() {
    let city = City::generate(2);
    let index = SolidIndex::new(&city.solids, 32.0);
    let cam = camera(40.0, -35.0, 2.0);
    let view = View { city: &city, statics: &city.solids, index: &index, dynamic: &[] };
    let fast: Vec<*const Solid> = visible_solids(&cam, &view).into_iter().map(|s| s as *const _).collect();
    let all = SolidIndex::new(&city.solids, 10_000.0);
    let slow_view = View { index: &all, ..view };
    let slow: Vec<*const Solid> = visible_solids(&cam, &slow_view).into_iter().map(|s| s as *const _).collect();
    assert_eq!(fast, slow);
}
