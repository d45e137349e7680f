//! One frame at the busiest view of area #1 (most solids in the frustum among a grid of poses), at 320×240 and
//! at 1024×1024, single thread.
//!
//! `cargo bench -p convcao-sim-server --bench render`

use convcao_proto::{MonitorPose, Point3};
use convcao_sim_server::camera::{Camera, CameraSpec};
use convcao_sim_server::render::{SolidIndex, View, render, visible_solids};
use convcao_sim_server::solid::Solid;
use convcao_sim_server::world::World;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut world = World::new(0, CameraSpec::default());
    for _ in 0..5 {
        world.advance();
    }
    let objects = world.traffic.objects();
    let dynamic: Vec<Solid> = objects.iter().flat_map(|o| o.solids.iter().copied()).collect();
    let index = SolidIndex::new(&world.city.solids, 32.0);
    let view = View { city: &world.city, statics: &world.city.solids, index: &index, dynamic: &dynamic };
    // The busiest view: the pose over area #1 that sees the most solids.
    let mut busiest = (MonitorPose::default(), 0);
    for gx in -6..=6 {
        for gy in -6..=6 {
            for yaw in 0..8 {
                let pose =
                    MonitorPose::new(gx as f64 * 10.0, gy as f64 * 10.0, yaw as f64 * std::f64::consts::FRAC_PI_4);
                if pose.x.hypot(pose.y) > 69.0 {
                    continue;
                }
                let cam = Camera::new(CameraSpec::default(), Point3::new(pose.x, pose.y, 14.0), pose.yaw);
                let n = visible_solids(&cam, &view).len();
                if n > busiest.1 {
                    busiest = (pose, n);
                }
            }
        }
    }
    let (pose, n) = busiest;
    eprintln!(
        "busiest view: ({:.0}, {:.0}, {:.0}°) with {n} solids in the frustum",
        pose.x,
        pose.y,
        pose.yaw.to_degrees()
    );
    let mut group = c.benchmark_group("frame");
    for (w, h) in [(320, 240), (1024, 1024)] {
        let spec = CameraSpec { width: w, height: h, ..Default::default() };
        let cam = Camera::new(spec, Point3::new(pose.x, pose.y, 14.0), pose.yaw);
        group.bench_with_input(BenchmarkId::from_parameter(format!("{w}x{h}")), &cam, |b, cam| {
            b.iter(|| render(black_box(cam), &view))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
