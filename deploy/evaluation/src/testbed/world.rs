//! The test bed's world: clusters of objects around a disc, and the swarm's start poses.

use super::camera::Camera;
use convcao_proto::messages::Detection;
use convcao_proto::{ClassId, MonitorPose, OperationalArea, Point3};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The problem's size and shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestbedConfig {
    pub uavs: usize,
    pub area_radius_m: f64,
    pub start_radius_m: f64,
    pub steps: u64,
}

impl Default for TestbedConfig {
    fn default() -> Self {
        Self { uavs: 4, area_radius_m: 70.0, start_radius_m: 63.0, steps: 300 }
    }
}

/// One object of interest.
#[derive(Debug, Clone, Copy)]
pub struct Object {
    pub cluster: usize,
    pub position: Point3,
}

/// A generated problem instance.
#[derive(Debug, Clone)]
pub struct World {
    pub config: TestbedConfig,
    pub area: OperationalArea,
    pub camera: Camera,
    pub cluster_centres: Vec<[f64; 2]>,
    pub objects: Vec<Object>,
    pub starts: Vec<MonitorPose>,
    /// Seed for the methods' own random streams.
    pub method_seed: u64,
}

impl World {
    pub fn generate(config: TestbedConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = config.uavs;
        let base = rng.random_range(-PI..PI);
        let mut cluster_centres = Vec::with_capacity(n);
        let mut objects = Vec::new();
        for c in 0..n {
            let radius = rng.random_range(35.0..50.0);
            let angle = base + 2.0 * PI * c as f64 / n as f64 + rng.random_range(-0.3..0.3);
            let centre = [radius * angle.cos(), radius * angle.sin()];
            cluster_centres.push(centre);
            for _ in 0..rng.random_range(6..=11) {
                let (dx, dy) = (normal(&mut rng) * 3.0, normal(&mut rng) * 3.0);
                objects.push(Object { cluster: c, position: Point3::new(centre[0] + dx, centre[1] + dy, 0.0) });
            }
        }
        let starts = (0..n)
            .map(|_| {
                let r = config.start_radius_m * rng.random::<f64>().sqrt();
                let a = rng.random_range(-PI..PI);
                MonitorPose::new(r * a.cos(), r * a.sin(), rng.random_range(-PI..PI))
            })
            .collect();
        Self {
            config,
            area: OperationalArea::Circle { center: [0.0, 0.0], radius: config.area_radius_m },
            camera: Camera::test_bed(),
            cluster_centres,
            objects,
            starts,
            method_seed: rng.random(),
        }
    }

    /// Flight altitude of UAV `i`: 14 m + 0.5 m per slot.
    pub fn altitude(i: usize) -> f64 {
        14.0 + 0.5 * i as f64
    }

    /// What UAV `i` at `pose` detects: every object in its frustum, with its confidence. Each object is a class
    /// of its own, so de-duplication is perfect.
    pub fn detect(&self, i: usize, pose: &MonitorPose) -> Vec<Detection> {
        let altitude = Self::altitude(i);
        self.objects
            .iter()
            .enumerate()
            .filter_map(|(id, o)| {
                let c = self.camera.confidence(pose, altitude, &o.position);
                (c > 0.0).then_some(Detection { class: ClassId(id as u16), confidence: c as f32, point: o.position })
            })
            .collect()
    }
}

/// A standard normal draw (Box–Muller), so the stream depends only on the seeded generator.
fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worlds_follow_the_spec_and_are_reproducible() {
        for seed in 0..20 {
            let w = World::generate(TestbedConfig::default(), seed);
            assert_eq!(w.cluster_centres.len(), 4);
            for c in &w.cluster_centres {
                let r = c[0].hypot(c[1]);
                assert!((35.0..50.0).contains(&r));
            }
            for c in 0..4 {
                let k = w.objects.iter().filter(|o| o.cluster == c).count();
                assert!((6..=11).contains(&k));
            }
            assert!(w.starts.iter().all(|s| s.x.hypot(s.y) <= 63.0));
            let again = World::generate(TestbedConfig::default(), seed);
            assert_eq!(again.starts, w.starts);
        }
        assert_ne!(
            World::generate(TestbedConfig::default(), 1).starts,
            World::generate(TestbedConfig::default(), 2).starts
        );
    }
}
