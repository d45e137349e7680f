//! What the sim-server measures of a run: the summary it prints at the end (steps, timeouts, refusals, render
//! times) and each step's timeline (when it began, each frame's render and publication, each command's
//! arrival), which `swarm bench-scale` turns into the time per phase.

use crate::frames::Rendered;
use convcao_process::wall_clock_us;
use convcao_proto::{Refusals, UavId};

/// What a run of the server did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ServerSummary {
    pub steps: u64,
    /// Steps that advanced on the timeout rather than on every command.
    pub timed_out_steps: u64,
    /// Refused messages by reason.
    pub rejected: Refusals,
    pub spawned: u64,
    pub collisions: u64,
    /// Times a UAV left the lockstep for missing its commands.
    pub silenced: u64,
    /// Rendering one UAV's frame (RGB and depth), milliseconds of this process's time.
    pub render_ms: RenderTimes,
    /// The same, in CPU time of the rendering thread.
    pub render_cpu_ms: RenderTimes,
    #[serde(skip)]
    pub(super) render_samples: Vec<f64>,
    #[serde(skip)]
    pub(super) render_cpu_samples: Vec<f64>,
}

/// The median and 90th percentile of the frames' render times.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RenderTimes {
    pub median: f64,
    pub p90: f64,
    pub frames: usize,
}

impl RenderTimes {
    pub(super) fn of(samples: &[f64]) -> Self {
        let mut v: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self { median: at(0.5), p90: at(0.9), frames: v.len() }
    }
}

/// The sim-server's moments of one step (wall clock, µs since the Unix epoch): with the agents' and the
/// coordinator's, the step's timeline (`swarm bench-scale` turns them into the time per phase).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepTimes {
    pub step: u64,
    /// The step's publishing began (states, then frames).
    pub started_us: u64,
    /// The frames, in the order they were published.
    pub frames: Vec<FrameTimes>,
    /// `(uav, when its command came)`, in the order they came.
    pub commands: Vec<(UavId, u64)>,
    /// The world advanced to the next step.
    pub advanced_us: u64,
    /// Bytes published besides the frames: every UAV's state, and the tick.
    pub state_bytes: usize,
    pub tick_bytes: usize,
}

/// One frame of a step's timeline.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameTimes {
    pub uav: UavId,
    /// Rendering it, milliseconds: wall time and its thread's CPU time.
    pub render_ms: f64,
    pub render_cpu_ms: f64,
    /// Wall clock, µs: its render began, it was encoded (both on its render thread), it reached the thread that
    /// publishes it, and publishing it ended. The first three are 0 in timelines written before they were kept.
    #[serde(default)]
    pub started_us: u64,
    #[serde(default)]
    pub encoded_us: u64,
    #[serde(default)]
    pub handed_over_us: u64,
    pub published_us: u64,
    /// Its size on the wire.
    pub bytes: usize,
}

impl FrameTimes {
    /// A rendered frame's times, not yet published.
    pub(super) fn of(frame: &Rendered) -> Self {
        Self {
            uav: frame.uav,
            render_ms: frame.render_ms,
            render_cpu_ms: frame.render_cpu_ms,
            started_us: frame.started_us,
            encoded_us: frame.encoded_us,
            handed_over_us: wall_clock_us(),
            published_us: 0,
            bytes: frame.bytes.len(),
        }
    }
}
