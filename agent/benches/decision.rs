//! One Algorithm 2 decision with a full window (T = 30), m = 40 candidates, obstacles and three other UAVs.
//!
//! `cargo bench -p convcao-agent --bench decision`

use convcao_agent::cao::basis::YawEncoding;
use convcao_agent::{Cao, CaoParams, ConstraintConfig, Constraints, ObstacleMap};
use convcao_proto::{MonitorPose, OperationalArea, Point3};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn primed(params: CaoParams) -> (Cao, MonitorPose) {
    let mut cao = Cao::new(params, 1).unwrap();
    let mut pose = MonitorPose::new(0.0, 0.0, 0.0);
    for i in 0..40 {
        cao.observe(pose, (i > 0).then(|| (pose.x * 0.1).sin() + (pose.y * 0.05).cos()));
        pose = MonitorPose::new(
            pose.x + (i as f64 * 0.7).cos() * 2.0,
            pose.y + (i as f64 * 0.3).sin() * 2.0,
            pose.yaw + 0.05,
        );
    }
    (cao, pose)
}

fn bench(c: &mut Criterion) {
    let area = OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 };
    let mut obstacles = ObstacleMap::new();
    obstacles
        .insert((0..2000).map(|i| Point3::new(-30.0 + (i % 100) as f64 * 0.3, 20.0 + (i / 100) as f64 * 0.3, 18.0)));
    let others =
        [MonitorPose::new(20.0, 5.0, 0.0), MonitorPose::new(-15.0, -10.0, 1.0), MonitorPose::new(5.0, 30.0, 2.0)];
    let constraints = Constraints {
        config: ConstraintConfig::default(),
        area: &area,
        obstacles: &obstacles,
        altitude_m: 14.0,
        others: &others,
    };
    let mut sincos = CaoParams::paper();
    sincos.basis.yaw = YawEncoding::SinCos;
    for (name, params) in [
        ("decision_paper", CaoParams::paper()),
        ("decision_sincos", sincos),
        ("decision_authors", CaoParams::authors_code(300)),
    ] {
        let (cao, pose) = primed(params);
        c.bench_function(name, |b| {
            b.iter_batched(
                || cao.clone(),
                |mut cao| cao.decide(black_box(pose), &constraints),
                criterion::BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
