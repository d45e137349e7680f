//! J and every Δ_i for swarms of 4, 16 and 64 UAVs with 50 detections each, the score alone at 64 × 100, and
//! the incremental counterfactuals against n honest full re-scorings.
//!
//! `cargo bench -p convcao-coordinator --bench score`

use convcao_proto::messages::Detection;
use convcao_proto::{ClassId, MonitorPose, Point3, UavId};
use convcao_score::{ContributionConfig, UavStep, contributions};
use convcao_score::{ScoreConfig, UavDetections, score};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// A city block of `objects` objects; each UAV reports the `per_uav` nearest to a point 15 m ahead of it,
/// localised with 0.3 m noise, so neighbouring UAVs share many objects (the hard case for de-duplication).
struct Swarm {
    poses: Vec<MonitorPose>,
    now: Vec<Vec<Detection>>,
    before: Vec<Vec<Detection>>,
}

fn swarm(n: usize, per_uav: usize) -> Swarm {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let side = 40.0 * (n as f64).sqrt();
    let objects: Vec<(ClassId, Point3)> = (0..(n * per_uav / 2).max(per_uav * 2))
        .map(|i| (ClassId((i % 3) as u16), Point3::new(rng.random_range(0.0..side), rng.random_range(0.0..side), 0.8)))
        .collect();
    let poses: Vec<MonitorPose> = (0..n)
        .map(|_| {
            MonitorPose::new(rng.random_range(0.0..side), rng.random_range(0.0..side), rng.random_range(-3.1..3.1))
        })
        .collect();
    let look = |rng: &mut ChaCha8Rng, p: &MonitorPose| -> Vec<Detection> {
        let ahead = Point3::new(p.x + 15.0 * p.yaw.cos(), p.y + 15.0 * p.yaw.sin(), 0.8);
        let mut near: Vec<&(ClassId, Point3)> = objects.iter().collect();
        near.sort_by(|a, b| a.1.distance_squared(&ahead).total_cmp(&b.1.distance_squared(&ahead)));
        near.into_iter()
            .take(per_uav)
            .map(|(c, o)| Detection {
                class: *c,
                confidence: rng.random_range(0.3..1.0),
                point: Point3::new(o.x + noise(rng), o.y + noise(rng), o.z + noise(rng)),
            })
            .collect()
    };
    let now = poses.iter().map(|p| look(&mut rng, p)).collect();
    let moved: Vec<MonitorPose> = poses.iter().map(|p| MonitorPose::new(p.x + 2.0, p.y - 1.0, p.yaw + 0.1)).collect();
    let before = moved.iter().map(|p| look(&mut rng, p)).collect();
    Swarm { poses, now, before }
}

fn noise(rng: &mut impl Rng) -> f64 {
    rng.random_range(-0.5..0.5) * 0.6
}

fn steps<'a>(poses: &[MonitorPose], d: &'a [Vec<Detection>]) -> Vec<UavStep<'a>> {
    poses
        .iter()
        .zip(d)
        .enumerate()
        .map(|(i, (p, d))| UavStep { uav: UavId(i as u32), pose: *p, detections: d })
        .collect()
}

fn bench(c: &mut Criterion) {
    let config = ContributionConfig::default();
    let mut group = c.benchmark_group("j_and_all_deltas");
    for n in [4, 16, 64] {
        let s = swarm(n, 50);
        let (now, before) = (steps(&s.poses, &s.now), steps(&s.poses, &s.before));
        group.bench_with_input(BenchmarkId::new("incremental", n), &n, |b, _| {
            b.iter(|| contributions(black_box(&now), black_box(&before), &config).unwrap())
        });
        // The same answer by n + 1 full scorings, for the ratio.
        group.bench_with_input(BenchmarkId::new("full_rescoring", n), &n, |b, _| {
            b.iter(|| {
                let views = |k: Option<usize>| -> Vec<UavDetections<'_>> {
                    (0..n)
                        .map(|i| UavDetections {
                            uav: UavId(i as u32),
                            detections: if Some(i) == k { &s.before[i] } else { &s.now[i] },
                        })
                        .collect()
                };
                let j = score(&views(None), &config.score).unwrap().j;
                (0..n).map(|k| j - score(&views(Some(k)), &config.score).unwrap().j).sum::<f64>()
            })
        });
    }
    group.finish();
    let s = swarm(64, 100);
    let views: Vec<UavDetections<'_>> =
        s.now.iter().enumerate().map(|(i, d)| UavDetections { uav: UavId(i as u32), detections: d }).collect();
    eprintln!("{:?}", {
        let r = score(&views, &ScoreConfig::default()).unwrap();
        (r.detections, r.matches, r.unique_objects, r.inexact_groups)
    });
    c.bench_function("score_64x100", |b| b.iter(|| score(black_box(&views), &ScoreConfig::default()).unwrap()));
    worst_case(c);
}

/// The most a step may cost: the coordinator's caps filled by members who pile their detections as densely
/// as it accepts (`MAX_STEP_DETECTIONS` in reports of `MAX_REPORT_DETECTIONS`, `MAX_DETECTIONS_PER_CELL` of one
/// class per 2.5 m cell, every report on the same few cells), scored with every Δ.
fn worst_case(c: &mut Criterion) {
    use convcao_coordinator::lockstep::{MAX_DETECTIONS_PER_CELL, MAX_REPORT_DETECTIONS, MAX_STEP_DETECTIONS};
    let uavs = MAX_STEP_DETECTIONS / MAX_REPORT_DETECTIONS;
    let cells = MAX_REPORT_DETECTIONS / MAX_DETECTIONS_PER_CELL;
    let side = (cells as f64).sqrt().ceil() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pile = |rng: &mut ChaCha8Rng| -> Vec<Detection> {
        (0..MAX_REPORT_DETECTIONS)
            .map(|i| {
                let cell = i / MAX_DETECTIONS_PER_CELL;
                let (cx, cy) = ((cell % side) as f64 * 2.5, (cell / side) as f64 * 2.5);
                Detection {
                    class: ClassId::CAR,
                    confidence: rng.random_range(0.3..1.0),
                    point: Point3::new(cx + rng.random_range(0.0..2.49), cy + rng.random_range(0.0..2.49), 0.8),
                }
            })
            .collect()
    };
    let now: Vec<Vec<Detection>> = (0..uavs).map(|_| pile(&mut rng)).collect();
    let before: Vec<Vec<Detection>> = (0..uavs).map(|_| pile(&mut rng)).collect();
    let poses = vec![MonitorPose::new(0.0, 0.0, 0.0); uavs];
    let (now, before) = (steps(&poses, &now), steps(&poses, &before));
    let mut group = c.benchmark_group("worst_case_step");
    group.sample_size(10);
    group.bench_function(format!("{uavs}x{MAX_REPORT_DETECTIONS}_on_one_spot"), |b| {
        b.iter(|| contributions(black_box(&now), black_box(&before), &ContributionConfig::default()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
