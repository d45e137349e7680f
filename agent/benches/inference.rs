//! One detection of the bundled model on a 320×240 simulator frame (letterbox, ONNX Runtime, decode, NMS),
//! with 1 and with 2 ONNX Runtime threads. Needs the runtime: `bash deploy/scripts/setup-onnxruntime.sh`.
//!
//! `cargo bench -p convcao-agent --bench inference`

use convcao_agent::detect::{Detector, DetectorConfig, OnnxDetector};
use convcao_proto::{MonitorPose, UavId};
use convcao_sim_server::camera::CameraSpec;
use convcao_sim_server::world::World;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut world = World::new(7, CameraSpec::default());
    world.spawn(UavId(0), 0, MonitorPose::new(0.0, 0.0, 0.6));
    let camera = world.camera_of(&world.uavs[&UavId(0)]);
    let frame = world.render(&camera, &world.traffic.objects());
    let mut group = c.benchmark_group("detect_320x240");
    for threads in [1, 2] {
        let mut detector = OnnxDetector::load(&DetectorConfig { threads, ..Default::default() }).unwrap();
        group.bench_function(format!("{threads}_thread{}", if threads > 1 { "s" } else { "" }), |b| {
            b.iter(|| detector.detect(black_box(&frame.rgb), frame.width, frame.height).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
