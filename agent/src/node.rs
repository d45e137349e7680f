//! One UAV of the swarm as a step machine, with no Zenoh, no async and no clock: the `agent run` binary drives
//! it over Zenoh, and an in-process experiment can drive the very same node directly.
//!
//! Per step k:
//! 1. [`AgentNode::on_frame`] takes the sensor frame of x_i(k): it detects, localises and remembers the
//!    obstacles its depth shows, and returns the report y_i(k) for the coordinator (or says the run is over);
//! 2. [`AgentNode::on_contributions`] takes the coordinator's Δ(k) and keeps this UAV's Δ_i(k) and the other
//!    UAVs' poses;
//! 3. [`AgentNode::decide`] runs Algorithm 2 within the constraints and returns the command x_i(k+1) with the
//!    step's log line — or holds the pose when no Δ came. [`AgentNode::abandon`] closes a step the simulator
//!    left behind (a newer frame came before Δ): no command, a log line that says so.
//!
//! Every input is untrusted: a frame for another UAV or a repeated step is refused and counted; a failed
//! inference costs the step's detections, not the agent.

use crate::cao::signal::{SwarmSignal, footprint_ahead};
use crate::config::AgentFile;
use crate::detect::Detector;
use crate::detect::localise::{LocaliseConfig, localise};
use crate::{Cao, CaoParams, ConstraintConfig, Constraints, ObstacleMap};
use convcao_proto::messages::{
    Detection, DetectionReport, MAX_DETECTIONS, PoseCommand, SensorFrame, StepContributions,
};
use convcao_proto::{MonitorPose, OperationalArea, Point3, Refusals, UavId, camera};
use serde::Serialize;
use std::collections::BTreeMap;

/// One line of the agent's log: what it saw, what it was told and what it did at one step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepLine {
    pub uav: UavId,
    pub step: u64,
    pub pose: MonitorPose,
    pub detections: usize,
    /// Detection time, milliseconds (filled in by whoever keeps the clock): wall time, and the CPU time of the
    /// thread that detected.
    pub detect_ms: f64,
    pub detect_cpu_ms: f64,
    /// From publishing the detections to receiving Δ(k), milliseconds; `None` when Δ did not come.
    pub delta_latency_ms: Option<f64>,
    pub delta: Option<f64>,
    pub held: bool,
    pub target: MonitorPose,
    pub rejected: BTreeMap<String, u64>,
    /// The decentralised mode: the step's members whose footprint, report or status did not come in time (it
    /// scored and steered without them).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unheard: Vec<UavId>,
    /// When the frame came, the report went, Δ came and the command went (wall clock, µs; filled in by the
    /// shell that keeps the clock, absent in-process): the agent's side of the step's timeline.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timeline: Option<AgentTimes>,
}

/// The agent's moments of one step, microseconds since the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct AgentTimes {
    pub frame_us: u64,
    pub report_us: u64,
    /// `None` when Δ did not come (the step was abandoned or timed out).
    pub delta_us: Option<u64>,
    pub command_us: Option<u64>,
    /// Sizes on the wire of the report and the command (0 when none was sent).
    pub report_bytes: usize,
    pub command_bytes: usize,
    /// Payload bytes of every message but the frames the agent received since its previous step's line: Δ(k)
    /// in the central mode; the ticks, footprints, statuses and its neighbours' reports in the decentralised.
    #[serde(default)]
    pub received_bytes: u64,
}

/// What a frame led to.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameOutcome {
    /// The frame was refused (counted): nothing to do.
    Refused,
    /// The frame's step is past the run's last: the agent is done.
    RunOver,
    /// y_i(k) with x_i(k), to publish.
    Report(DetectionReport),
}

/// The step being flown: from its frame to its command.
#[derive(Debug, Clone)]
struct Open {
    step: u64,
    pose: MonitorPose,
    altitude: f64,
    detections: usize,
    /// Δ(k) arrived, with Δ_i(k) (`None` when the coordinator had none for this UAV yet).
    delta: Option<Option<f64>>,
    /// Where the camera's optical axis meets the ground, metres ahead of the UAV.
    footprint_ahead_m: f64,
    /// What Δ(k)'s message said about the swarm.
    signal: Option<SwarmSignal>,
}

/// How the node turns Δ into its next pose: Algorithm 2, or one of the baselines it is compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Steering {
    /// Algorithm 2: the estimator's best candidate.
    #[default]
    ConvCao,
    /// The random-walk baseline: a uniformly chosen valid candidate, drawn the same way.
    RandomWalk,
    /// The stay baseline: the UAV holds its start pose.
    Stay,
}

/// What a candidate pose is checked against: the area, what the UAV's depth images have shown of the
/// obstacles, and the other UAVs' last poses.
struct Surroundings {
    area: OperationalArea,
    config: ConstraintConfig,
    obstacles: ObstacleMap,
    others: Vec<MonitorPose>,
}

impl Surroundings {
    /// The constraints of a UAV flying at `altitude_m`.
    fn at(&self, altitude_m: f64) -> Constraints<'_> {
        Constraints {
            config: self.config,
            area: &self.area,
            obstacles: &self.obstacles,
            altitude_m,
            others: &self.others,
        }
    }
}

/// The agent's random stream: the run's seed mixed with its id.
pub fn agent_seed(run_seed: u64, uav: UavId) -> u64 {
    run_seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(uav.0 as u64 + 1)
}

pub struct AgentNode<D> {
    uav: UavId,
    steps: u64,
    seed: u64,
    params: CaoParams,
    surroundings: Surroundings,
    localise: LocaliseConfig,
    detector: D,
    cao: Cao,
    last_step: Option<u64>,
    open: Option<Open>,
    refusals: Refusals,
    steering: Steering,
}

impl<D: Detector> AgentNode<D> {
    /// The node of UAV `uav` for the run described by `file` (validated by the caller).
    pub fn new(uav: UavId, file: &AgentFile, detector: D) -> Result<Self, crate::cao::ParamError> {
        let area = file.common.operational_area().ok_or_else(|| crate::cao::ParamError {
            field: "run.area",
            reason: format!("{} is not an operational area", file.common.run.area),
        })?;
        let seed = agent_seed(file.common.run.seed, uav);
        Ok(Self {
            uav,
            steps: file.common.run.steps,
            seed,
            params: file.algorithm,
            surroundings: Surroundings {
                area,
                config: file.constraints,
                obstacles: ObstacleMap::new(),
                others: Vec::new(),
            },
            localise: file.localise,
            detector,
            cao: Cao::new(file.algorithm, seed)?,
            last_step: None,
            open: None,
            refusals: Refusals::default(),
            steering: Steering::default(),
        })
    }

    /// The rule that turns Δ into the next pose (Algorithm 2 unless a baseline is being measured).
    pub fn with_steering(mut self, steering: Steering) -> Self {
        self.steering = steering;
        self
    }

    pub fn uav(&self) -> UavId {
        self.uav
    }

    /// Whether `step` is the run's last: after commanding it the agent is done.
    pub fn is_last_step(&self, step: u64) -> bool {
        step.saturating_add(1) >= self.steps
    }

    /// The step whose frame was taken last, if any.
    pub fn last_step(&self) -> Option<u64> {
        self.last_step
    }

    /// Refused inputs by reason; the shell adds what it refuses itself (undecodable payloads, full inboxes).
    pub fn refusals_mut(&mut self) -> &mut Refusals {
        &mut self.refusals
    }

    /// Whether `frame` is one to fly: this UAV's, and not the step already taken (else refused and counted).
    pub fn accepts(&mut self, frame: &SensorFrame) -> bool {
        let reason = if frame.uav != self.uav {
            "uav_mismatch"
        } else if self.last_step == Some(frame.step) {
            "repeated_step"
        } else {
            return true;
        };
        self.refusals.refuse("frame", &format!("frame of {}", self.uav), reason);
        false
    }

    /// Step 1: the frame of x_i(k) becomes the report y_i(k). A step at or before the last one means the
    /// simulator restarted with a new world: the history starts afresh.
    pub fn on_frame(&mut self, frame: &SensorFrame) -> FrameOutcome {
        if !self.accepts(frame) {
            return FrameOutcome::Refused;
        }
        if frame.step >= self.steps {
            return FrameOutcome::RunOver;
        }
        if self.last_step.is_some_and(|s| frame.step <= s) {
            tracing::warn!(uav = %self.uav, step = frame.step, "the sim-server restarted: starting afresh");
            self.cao = Cao::new(self.params, self.seed).expect("parameters were validated in new");
            self.surroundings.obstacles = ObstacleMap::new();
        }
        self.last_step = Some(frame.step);
        let pose = MonitorPose::new(frame.camera.position.x, frame.camera.position.y, frame.camera.yaw);
        let detections = self.sense(frame);
        self.open = Some(Open {
            step: frame.step,
            pose,
            altitude: frame.camera.position.z,
            detections: detections.len(),
            delta: None,
            // The frame's pitch is negative below the horizon.
            footprint_ahead_m: footprint_ahead(frame.camera.position.z, -frame.camera.pitch),
            signal: None,
        });
        FrameOutcome::Report(DetectionReport {
            uav: self.uav,
            step: frame.step,
            pose,
            altitude: frame.camera.position.z,
            detections,
        })
    }

    /// Step 2: Δ(k) from the coordinator. Returns whether it was this UAV's Δ for the open step (a message
    /// for another step, or without this UAV, is not).
    pub fn on_contributions(&mut self, c: &StepContributions) -> bool {
        let Some(open) = self.open.as_mut().filter(|o| o.step == c.step && o.delta.is_none()) else { return false };
        let Some(mine) = c.contributions.iter().find(|c| c.uav == self.uav) else { return false };
        self.surroundings.others = c.contributions.iter().filter(|o| o.uav != self.uav).map(|o| o.pose).collect();
        open.delta = Some(mine.delta);
        open.signal = SwarmSignal::from_message(self.uav, c, open.footprint_ahead_m);
        true
    }

    /// Step 3: the command x_i(k+1) and the step's log line; the pose is held when Δ(k) did not come.
    /// `None` when no step is open.
    pub fn decide(&mut self) -> Option<(PoseCommand, StepLine)> {
        let open = self.open.take()?;
        let (target, held, delta) = match open.delta {
            Some(delta) => {
                self.cao.observe(open.pose, delta);
                self.cao.observe_swarm(open.signal);
                let constraints = self.surroundings.at(open.altitude);
                let decision = match self.steering {
                    Steering::ConvCao => self.cao.decide(open.pose, &constraints),
                    Steering::RandomWalk => self.cao.decide_uniformly(open.pose, &constraints),
                    Steering::Stay => crate::Decision {
                        target: open.pose,
                        held: true,
                        predicted: f64::NAN,
                        alpha: 0.0,
                        valid: 0,
                        rejected: Vec::new(),
                    },
                };
                (decision.target, decision.held, delta)
            }
            None => {
                tracing::warn!(uav = %self.uav, step = open.step, "no Δ before the timeout: holding position");
                (open.pose, true, None)
            }
        };
        let command = PoseCommand { uav: self.uav, step: open.step, target };
        Some((command, self.line(&open, delta, target, held)))
    }

    /// Up to `count` valid poses for the next step around the open step's pose, drawn as Algorithm 2 draws
    /// its candidates and checked against this UAV's constraints: what a centralised search (the
    /// semi-exhaustive baseline) chooses from. Empty when no step is open.
    pub fn candidates(&mut self, count: usize) -> Vec<MonitorPose> {
        let Some(open) = &self.open else { return Vec::new() };
        self.cao.candidates(open.pose, &self.surroundings.at(open.altitude), count)
    }

    /// Closes the open step with a target chosen elsewhere (by a centralised search).
    pub fn command_to(&mut self, target: MonitorPose) -> Option<(PoseCommand, StepLine)> {
        let open = self.open.take()?;
        let command = PoseCommand { uav: self.uav, step: open.step, target };
        let delta = open.delta.flatten();
        Some((command, self.line(&open, delta, target, target == open.pose)))
    }

    /// What the detector and the localisation make of a frame, without remembering anything of it (for
    /// frames of poses the UAV is not at, as a centralised search renders them).
    pub fn measure(&mut self, frame: &SensorFrame) -> Vec<Detection> {
        let k = &frame.intrinsics;
        match self.detector.detect(&frame.rgb, k.width, k.height) {
            Ok(boxes) => {
                let mut d = localise(&boxes, &frame.depth, k, &frame.camera, &self.localise);
                d.truncate(MAX_DETECTIONS);
                d
            }
            Err(e) => {
                // A failed inference costs this frame's detections, not the agent.
                tracing::warn!(uav = %self.uav, step = frame.step, "detection failed: {e}");
                self.refusals.refuse("detector", "-", "error");
                Vec::new()
            }
        }
    }

    /// Closes the open step without a command (the simulator moved on before Δ came).
    pub fn abandon(&mut self) -> Option<StepLine> {
        let open = self.open.take()?;
        Some(self.line(&open, None, open.pose, true))
    }

    fn line(&self, open: &Open, delta: Option<f64>, target: MonitorPose, held: bool) -> StepLine {
        StepLine {
            uav: self.uav,
            step: open.step,
            pose: open.pose,
            detections: open.detections,
            detect_ms: 0.0,
            detect_cpu_ms: 0.0,
            delta_latency_ms: None,
            delta,
            held,
            target,
            rejected: self.refusals.counts.clone(),
            unheard: Vec::new(),
            timeline: None,
        }
    }

    /// Detections of the frame with their world points, and what its depth shows of the obstacles.
    fn sense(&mut self, frame: &SensorFrame) -> Vec<Detection> {
        let detections = self.measure(frame);
        let k = &frame.intrinsics;
        // Every 4th pixel of every 4th row is enough to know where the buildings are. A surface lower than the
        // clearance below the UAV's (fixed) altitude can never be too close to it, so only what is taller is
        // remembered: the ground and the cars are most of every image, and the map and its lookups stay small.
        // (The slack covers the altitude's small changes in flight.)
        const ALTITUDE_SLACK_M: f64 = 2.0;
        let floor = frame.camera.position.z - self.surroundings.config.obstacle_clearance_m - ALTITUDE_SLACK_M;
        let ray = camera::Unprojection::new(&frame.camera, k);
        let points =
            (0..k.height).step_by(4).flat_map(|v| (0..k.width).step_by(4).map(move |u| (u, v))).filter_map(|(u, v)| {
                let d = frame.depth[(v * k.width + u) as usize];
                (d > 0.0 && d < 60.0).then(|| ray.at(u as f64 + 0.5, v as f64 + 0.5, d as f64)).filter(|p| p.z >= floor)
            });
        self.surroundings.obstacles.insert(points.collect::<Vec<Point3>>());
        detections
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::{BoxDetection, DetectorError};
    use convcao_proto::messages::{CameraPose, Contribution, Intrinsics};
    use convcao_proto::{ClassId, UavId};

    /// A detector that sees one car in the middle of every frame, or fails when told to.
    struct OneCar {
        fail: bool,
    }

    impl Detector for OneCar {
        fn detect(&mut self, _: &[u8], w: u32, h: u32) -> Result<Vec<BoxDetection>, DetectorError> {
            if self.fail {
                return Err(DetectorError::Model("told to fail".into()));
            }
            let (w, h) = (w as f32, h as f32);
            Ok(vec![BoxDetection { class: ClassId::CAR, confidence: 0.8, bbox: [w * 0.4, h * 0.4, w * 0.6, h * 0.6] }])
        }
    }

    fn frame(uav: u32, step: u64, x: f64) -> SensorFrame {
        let (width, height) = (32, 24);
        SensorFrame {
            uav: UavId(uav),
            step,
            camera: CameraPose { position: Point3::new(x, 0.0, 14.0), yaw: 0.0, pitch: -0.785, roll: 0.0 },
            intrinsics: Intrinsics { width, height, fx: 16.0, fy: 16.0, cx: 16.0, cy: 12.0 },
            rgb: vec![0; (width * height * 3) as usize],
            depth: vec![19.8; (width * height) as usize],
        }
    }

    fn node(fail: bool) -> AgentNode<OneCar> {
        AgentNode::new(UavId(1), &AgentFile::default(), OneCar { fail }).unwrap()
    }

    fn delta(step: u64, d: Option<f64>) -> StepContributions {
        let pose = |x| MonitorPose::new(x, 0.0, 0.0);
        StepContributions {
            step,
            score: 1.0,
            contributions: vec![
                Contribution { uav: UavId(0), pose: pose(-20.0), delta: Some(0.1), marginal: 1.0 },
                Contribution { uav: UavId(1), pose: pose(0.0), delta: d, marginal: 0.5 },
            ],
        }
    }

    #[test]
    fn a_step_goes_from_frame_to_report_to_command() {
        let mut n = node(false);
        let FrameOutcome::Report(report) = n.on_frame(&frame(1, 0, 0.0)) else { panic!("no report") };
        assert_eq!((report.uav, report.step, report.detections.len()), (UavId(1), 0, 1));
        let point = report.detections[0].point;
        assert!(point.x > 5.0 && point.z < 14.0, "the car lies ahead of and below the camera: {point:?}");
        assert!(!n.on_contributions(&delta(1, Some(0.5))), "Δ of another step is not this step's");
        assert!(n.on_contributions(&delta(0, None)));
        let (command, line) = n.decide().unwrap();
        assert_eq!((command.uav, command.step), (UavId(1), 0));
        assert!(command.target.planar_distance(&report.pose) <= 3.5 * 1.1 + 1e-9, "{:?}", command.target);
        assert!(!line.held && line.delta.is_none());
        assert!(n.decide().is_none(), "one command per step");
    }

    #[test]
    fn the_obstacle_map_keeps_only_what_the_uav_could_hit() {
        let mut n = node(false);
        // Every ray ends on the ground, 14 m below the camera: nothing there can come within the clearance.
        let mut ground = frame(1, 0, 0.0);
        let ray = camera::Unprojection::new(&ground.camera, &ground.intrinsics);
        let width = ground.intrinsics.width;
        for (i, d) in ground.depth.iter_mut().enumerate() {
            let (u, v) = ((i as u32 % width) as f64 + 0.5, (i as u32 / width) as f64 + 0.5);
            let down = 14.0 - ray.at(u, v, 1.0).z;
            *d = if down > 0.0 { (14.0 / down) as f32 } else { 0.0 };
        }
        let _ = n.on_frame(&ground);
        assert!(n.surroundings.obstacles.is_empty(), "{} ground cells kept", n.surroundings.obstacles.len());
        // A wall 2 m ahead, at the UAV's height: that is an obstacle.
        let mut wall = frame(1, 1, 0.0);
        wall.depth.iter_mut().for_each(|d| *d = 2.0);
        let _ = n.on_frame(&wall);
        assert!(!n.surroundings.obstacles.is_empty());
        let here = Point3::new(1.0, 0.0, 14.0);
        assert!(n.surroundings.obstacles.within(&here, 3.0), "the wall is within the clearance");
    }

    #[test]
    fn untrusted_frames_and_missing_deltas() {
        let mut n = node(true);
        assert_eq!(n.on_frame(&frame(2, 0, 0.0)), FrameOutcome::Refused);
        let FrameOutcome::Report(report) = n.on_frame(&frame(1, 0, 0.0)) else { panic!("no report") };
        assert!(report.detections.is_empty(), "a failed inference costs the detections, not the agent");
        assert_eq!(n.on_frame(&frame(1, 0, 0.0)), FrameOutcome::Refused, "the same step twice");
        // No Δ: hold.
        let (command, line) = n.decide().unwrap();
        assert!(line.held && command.target == report.pose);
        let counts = &n.refusals_mut().counts;
        for reason in ["frame:uav_mismatch", "frame:repeated_step", "detector:error"] {
            assert_eq!(counts.get(reason), Some(&1), "{reason}: {counts:?}");
        }
        // A newer frame before Δ: the step is abandoned without a command.
        let _ = n.on_frame(&frame(1, 1, 0.0));
        let line = n.abandon().unwrap();
        assert!(line.held && line.step == 1);
        assert_eq!(n.on_frame(&frame(1, 200, 0.0)), FrameOutcome::RunOver);
    }

    #[test]
    fn the_same_inputs_give_the_same_decisions() {
        let fly = || {
            let mut n = node(false);
            let mut x = 0.0;
            (0..20)
                .map(|k| {
                    let _ = n.on_frame(&frame(1, k, x));
                    n.on_contributions(&delta(k, (k > 0).then_some((x * 0.3).sin())));
                    let (command, _) = n.decide().unwrap();
                    x = command.target.x;
                    command.target
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(fly(), fly());
    }
}
