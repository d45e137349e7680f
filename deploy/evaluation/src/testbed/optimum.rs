//! The reference optimum: Σ over clusters of the best single-UAV pose for that cluster alone.
//!
//! A coarse grid (2 m, 10°) over poses inside the area (with the agents' inward margin) and within 65 m of the
//! cluster — beyond that every confidence is below e^{−(49/30)²·…} ≈ 0 — for every UAV altitude, then a fine
//! grid (0.25 m, 1°) around the best coarse poses.

use super::world::World;
use convcao_proto::MonitorPose;

/// Inward margin the reference respects, the agents' default.
const MARGIN_M: f64 = 1.0;

/// Σ over clusters of max over UAV altitude and pose of Σ_{objects of the cluster} confidence.
pub fn reference_optimum(world: &World) -> f64 {
    (0..world.cluster_centres.len()).map(|c| best_for_cluster(world, c).1).sum()
}

/// The best single-UAV pose for cluster `c` alone and its value.
pub fn best_for_cluster(world: &World, c: usize) -> (MonitorPose, f64) {
    let objects: Vec<_> = world.objects.iter().filter(|o| o.cluster == c).map(|o| o.position).collect();
    let centre = world.cluster_centres[c];
    let value = |pose: &MonitorPose, altitude: f64| -> f64 {
        objects.iter().map(|o| world.camera.confidence(pose, altitude, o)).sum()
    };
    let inside = |x: f64, y: f64| world.area.contains_with_margin(x, y, MARGIN_M);
    let mut best = (MonitorPose::default(), 0.0, 0.0);
    for i in 0..world.config.uavs {
        let altitude = World::altitude(i);
        // Coarse pass: keep the few best poses.
        let mut top: Vec<(MonitorPose, f64)> = Vec::new();
        for gx in -32..=32 {
            for gy in -32..=32 {
                let (x, y) = (centre[0] + 2.0 * gx as f64, centre[1] + 2.0 * gy as f64);
                if !inside(x, y) || (x - centre[0]).hypot(y - centre[1]) > 65.0 {
                    continue;
                }
                for yaw_step in 0..36 {
                    let pose = MonitorPose::new(x, y, (yaw_step as f64 * 10.0).to_radians());
                    let v = value(&pose, altitude);
                    if top.len() < 4 || v > top[top.len() - 1].1 {
                        top.push((pose, v));
                        top.sort_by(|a, b| b.1.total_cmp(&a.1));
                        top.truncate(4);
                    }
                }
            }
        }
        // Fine pass around each.
        for (seed, _) in top {
            for fx in -8..=8 {
                for fy in -8..=8 {
                    let (x, y) = (seed.x + 0.25 * fx as f64, seed.y + 0.25 * fy as f64);
                    if !inside(x, y) {
                        continue;
                    }
                    for fyaw in -10..=10 {
                        let pose = MonitorPose::new(x, y, seed.yaw + (fyaw as f64).to_radians());
                        let v = value(&pose, altitude);
                        if v > best.1 {
                            best = (pose, v, altitude);
                        }
                    }
                }
            }
        }
    }
    (best.0, best.1)
}
