//! A step's sensor frames rendered on several threads, each handed on as soon as it is ready.
//!
//! Rendering is the sim-server's whole share of a step (≈ 2.5 ms per 320 × 240 frame) and every agent waits
//! for its own frame: on one thread the last UAV's frame comes n renders after the step began while the other
//! cores idle. Frames are independent pure functions of the world, so the order they are rendered in changes
//! nothing in them; only when each is delivered.

use crate::lockstep::Lockstep;
use crate::traffic::Object;
use convcao_process::{thread_cpu_ms, wall_clock_us};
use convcao_proto::{UavId, encode};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// One rendered frame, encoded for the wire.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub uav: UavId,
    pub bytes: Vec<u8>,
    /// Rendering it (RGB and depth), milliseconds: wall time, and the CPU time of its thread.
    pub render_ms: f64,
    pub render_cpu_ms: f64,
    /// When its render began and when it was encoded, on its render thread (wall clock, µs): with the
    /// publishing thread's times, where a frame waits between rendered and sent.
    pub started_us: u64,
    pub encoded_us: u64,
}

/// Renders the frames of `uavs` (those in the world) on up to `threads` threads and calls `deliver` on the
/// calling thread with each one as it is finished, in the order they finish. With one thread (or one frame)
/// they are rendered in `uavs`' order on the calling thread.
pub fn render_frames(
    sim: &Lockstep,
    uavs: &[UavId],
    objects: &[Object],
    threads: usize,
    mut deliver: impl FnMut(Rendered),
) {
    let render = |uav: UavId| {
        let started_us = wall_clock_us();
        let (started, cpu) = (Instant::now(), thread_cpu_ms());
        let frame = sim.frame_of(uav, objects)?;
        let (render_ms, render_cpu_ms) = (started.elapsed().as_secs_f64() * 1e3, thread_cpu_ms() - cpu);
        let bytes = encode(&frame);
        Some(Rendered { uav, bytes, render_ms, render_cpu_ms, started_us, encoded_us: wall_clock_us() })
    };
    let threads = threads.clamp(1, uavs.len().max(1));
    if threads == 1 {
        uavs.iter().filter_map(|&uav| render(uav)).for_each(deliver);
        return;
    }
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let tx = tx.clone();
            let (next, render) = (&next, &render);
            scope.spawn(move || {
                // Work-stealing by index: a thread that drew a cheap view takes the next UAV at once.
                while let Some(&uav) = uavs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if let Some(r) = render(uav)
                        && tx.send(r).is_err()
                    {
                        return;
                    }
                }
            });
        }
        drop(tx);
        rx.iter().for_each(&mut deliver);
    });
}

/// Render threads for a machine: every core, since the agents' detections wait for the frames.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraSpec;
    use crate::lockstep::{WorldConfig, WorldSection};
    use convcao_proto::keys::{Keys, Role, RunName};
    use convcao_proto::messages::SpawnRequest;

    fn world_with(uavs: u32) -> Lockstep {
        let config = WorldConfig {
            seed: 1,
            area: 0,
            shape: None,
            camera: CameraSpec::default(),
            world: WorldSection::default(),
        };
        let keys = Keys::new(&RunName::new("frames").unwrap());
        let mut sim = Lockstep::new(config, keys.clone());
        for id in 0..uavs {
            let uav = UavId(id);
            sim.on_liveliness(&keys.alive(Role::Agent, id), true);
            sim.on_spawn(&keys.spawn(uav), &encode(&SpawnRequest { uav, slot: Some(id), start: None }));
        }
        sim.apply_boundary();
        sim
    }

    #[test]
    fn parallel_frames_are_the_sequential_ones_each_delivered_once() {
        let sim = world_with(5);
        let objects = sim.world.traffic.objects();
        let uavs: Vec<UavId> = sim.world.uavs.keys().copied().collect();
        let mut one = Vec::new();
        render_frames(&sim, &uavs, &objects, 1, |r| one.push(r));
        let mut many = Vec::new();
        render_frames(&sim, &uavs, &objects, 3, |r| many.push(r));
        assert_eq!(one.iter().map(|r| r.uav).collect::<Vec<_>>(), uavs, "one thread keeps the order");
        many.sort_by_key(|r| r.uav);
        assert_eq!(many.len(), 5);
        for (a, b) in one.iter().zip(&many) {
            assert_eq!((a.uav, &a.bytes), (b.uav, &b.bytes), "a frame does not depend on its thread");
            assert!(b.render_ms > 0.0 && b.render_cpu_ms > 0.0);
            assert!(b.started_us > 0 && b.started_us <= b.encoded_us, "a frame is encoded after its render began");
        }
        let mut none = 0;
        render_frames(&sim, &[UavId(99)], &objects, 4, |_| none += 1);
        assert_eq!(none, 0, "a UAV not in the world has no frame");
    }
}
