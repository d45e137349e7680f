//! Publishing one step: the cameras, every UAV's state, the live UAVs' frames, the ground truth, then the tick.

use super::timeline::{FrameTimes, StepTimes};
use crate::frames::render_frames;
use crate::lockstep::Lockstep;
use convcao_process::net::publish;
use convcao_process::wall_clock_us;
use convcao_proto::keys::Keys;
use convcao_proto::{UavId, encode};

/// The step's cameras (first, so that a report is never checked before them), every UAV's state, the frames of the UAVs whose agents are alive (rendered on `render_threads` threads, each
/// published as soon as it is ready, so the first agents detect while the others' frames render), the ground
/// truth, then the tick for the `live` UAVs of the lockstep. Returns the step's timeline so far (its frames and
/// what was published).
pub(super) async fn publish_step(
    session: &zenoh::Session,
    keys: &Keys,
    sim: &Lockstep,
    (alive, live): (&[UavId], &[UavId]),
    render_threads: usize,
    with_truth: bool,
) -> anyhow::Result<StepTimes> {
    let z = |e: zenoh::Error| anyhow::anyhow!("cannot publish: {e}");
    let started_us = wall_clock_us();
    let objects = sim.world.traffic.objects();
    publish(session, keys.cameras(), encode(&sim.cameras())).await.map_err(z)?;
    let mut state_bytes = 0;
    for &id in sim.world.uavs.keys() {
        if let Some(state) = sim.state_of(id) {
            let bytes = encode(&state);
            state_bytes += bytes.len();
            publish(session, keys.state(id), bytes).await.map_err(z)?;
        }
    }
    let framed: Vec<UavId> = sim.world.uavs.keys().copied().filter(|id| alive.contains(id)).collect();
    let mut rendered = Vec::with_capacity(framed.len());
    let multi_thread = tokio::runtime::Handle::current().runtime_flavor() == tokio::runtime::RuntimeFlavor::MultiThread;
    if multi_thread && render_threads > 1 {
        // The render threads are plain threads borrowing the world: this worker blocks on them and publishes
        // each frame through the runtime as it comes.
        let handle = tokio::runtime::Handle::current();
        let mut failed = None;
        tokio::task::block_in_place(|| {
            render_frames(sim, &framed, &objects, render_threads, |frame| {
                let mut times = FrameTimes::of(&frame);
                if failed.is_none() {
                    failed = handle.block_on(publish(session, keys.frame(frame.uav), frame.bytes)).err();
                }
                times.published_us = wall_clock_us();
                rendered.push(times);
            })
        });
        if let Some(e) = failed {
            return Err(z(e));
        }
    } else {
        for &id in &framed {
            let mut one = None;
            render_frames(sim, &[id], &objects, 1, |frame| one = Some(frame));
            if let Some(frame) = one {
                let mut times = FrameTimes::of(&frame);
                publish(session, keys.frame(id), frame.bytes).await.map_err(z)?;
                times.published_us = wall_clock_us();
                rendered.push(times);
            }
        }
    }
    if with_truth {
        publish(session, keys.truth(), encode(&sim.truth(&objects))).await.map_err(z)?;
    }
    let tick = encode(&sim.tick(live));
    let tick_bytes = tick.len();
    publish(session, keys.tick(), tick).await.map_err(z)?;
    let step = sim.world.step;
    Ok(StepTimes { step, started_us, frames: rendered, commands: Vec::new(), advanced_us: 0, state_bytes, tick_bytes })
}
