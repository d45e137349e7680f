//! The codec on the largest message of the lockstep: one 320 × 240 sensor frame (RGB and depth, 537 kB), encoded
//! by the sim-server and decoded (and validated) by an agent every step — part of what separates the swarm's
//! steps/s from the rate rendering and detection alone would allow (`swarm bench-scale`).
//!
//! `cargo bench -p convcao-proto --bench codec`

use convcao_proto::messages::{CameraPose, Intrinsics, SensorFrame};
use convcao_proto::{Point3, UavId, decode, encode};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn frame() -> SensorFrame {
    let (width, height) = (320u32, 240u32);
    let pixels = (width * height) as usize;
    SensorFrame {
        uav: UavId(3),
        step: 120,
        camera: CameraPose { position: Point3::new(10.0, -4.0, 14.0), yaw: 0.3, pitch: -0.785, roll: 0.0 },
        intrinsics: Intrinsics { width, height, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 },
        // A varied image and depth, so that nothing compresses or short-cuts.
        rgb: (0..pixels * 3).map(|i| (i * 7 % 251) as u8).collect(),
        depth: (0..pixels).map(|i| 5.0 + (i % 997) as f32 * 0.05).collect(),
    }
}

fn bench(c: &mut Criterion) {
    let f = frame();
    let bytes = encode(&f);
    eprintln!("one frame on the wire: {} bytes", bytes.len());
    c.bench_function("encode a 320x240 frame", |b| b.iter(|| encode(black_box(&f))));
    c.bench_function("decode a 320x240 frame", |b| b.iter(|| decode::<SensorFrame>(black_box(&bytes)).unwrap()));
}

criterion_group!(benches, bench);
criterion_main!(benches);
