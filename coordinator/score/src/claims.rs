//! What a member claims, checked against what the simulator says: plain functions over plain data, used by the
//! coordinator (central mode) and by every agent for its neighbours' reports (decentralised mode).
//!
//! Before the frames of step k the sim-server publishes, for every UAV, the camera its frame k is taken with
//! ([`StepCameras`]). A report of step k is plausible when
//! - its pose and altitude are that camera's (within [`POSE_TOLERANCE`]): a member cannot claim to be elsewhere;
//! - every detection lies in front of that camera and projects into its image, widened by [`VIEW_MARGIN_PX`]:
//!   a member cannot report objects its camera could not have seen.
//!
//! A detection's point is where the agent's depth puts the object's pixels, so it lies on rays through the image:
//! the margin only absorbs rounding. What a member can still claim falsely is inside its own camera's view —
//! objects it did not see, confidences it did not measure — and nothing here can tell those from real ones.

use convcao_proto::camera::project;
use convcao_proto::messages::{DetectionReport, StepCameras, UavCamera};
use convcao_proto::{MonitorPose, UavId};
use std::collections::BTreeMap;

/// How far, pixels, a detection may project outside the image's border.
pub const VIEW_MARGIN_PX: f64 = 8.0;
/// How far a claimed pose may be from the camera's, metres (x, y, altitude) and radians (yaw): the agent copies it
/// from its frame, so the two are equal but for rounding.
pub const POSE_TOLERANCE: f64 = 1e-6;
/// Refused claims after which a member is flagged as one whose claims keep failing.
pub const FLAG_AFTER: u64 = 3;

/// Why a claim is not believed (counted as `detections:<reason>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Implausible {
    /// The sim named no camera of that UAV for its step.
    NoCamera,
    /// Its pose or altitude is not the camera's.
    PoseMismatch,
    /// A detection its camera cannot have seen.
    OutsideView,
}

impl Implausible {
    pub fn reason(self) -> &'static str {
        match self {
            Implausible::NoCamera => "no_camera",
            Implausible::PoseMismatch => "pose_mismatch",
            Implausible::OutsideView => "outside_view",
        }
    }
}

/// A step's cameras by UAV, as a checker keeps them.
pub fn by_uav(cameras: &StepCameras) -> BTreeMap<UavId, UavCamera> {
    cameras.cameras.iter().map(|c| (c.uav, *c)).collect()
}

/// Whether a pose (and altitude) a member claims is its camera's.
pub fn check_pose(pose: &MonitorPose, altitude: Option<f64>, camera: &UavCamera) -> Result<(), Implausible> {
    let c = &camera.pose;
    let yaw = MonitorPose::new(c.position.x, c.position.y, c.yaw).yaw;
    let dyaw = (pose.yaw - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let far = |a: f64, b: f64| (a - b).abs() > POSE_TOLERANCE || !(a - b).is_finite();
    if far(pose.x, c.position.x)
        || far(pose.y, c.position.y)
        || dyaw.abs() > POSE_TOLERANCE
        || altitude.is_some_and(|a| far(a, c.position.z))
    {
        return Err(Implausible::PoseMismatch);
    }
    Ok(())
}

/// Whether a report is one its UAV's camera can have made (see the module's account).
pub fn check_report(report: &DetectionReport, camera: Option<&UavCamera>) -> Result<(), Implausible> {
    let camera = camera.filter(|c| c.uav == report.uav).ok_or(Implausible::NoCamera)?;
    check_pose(&report.pose, Some(report.altitude), camera)?;
    let k = &camera.intrinsics;
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    let inside = |(u, v): (f64, f64)| {
        (-VIEW_MARGIN_PX..=w + VIEW_MARGIN_PX).contains(&u) && (-VIEW_MARGIN_PX..=h + VIEW_MARGIN_PX).contains(&v)
    };
    if report.detections.iter().all(|d| project(&camera.pose, k, &d.point).is_some_and(inside)) {
        Ok(())
    } else {
        Err(Implausible::OutsideView)
    }
}

/// Members whose claims keep failing: each refused claim is counted against its UAV, and a UAV is flagged
/// once it has [`FLAG_AFTER`] of them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Suspects {
    refused: BTreeMap<UavId, u64>,
}

impl Suspects {
    /// Counts one refused claim of `uav`; true when this one flags it.
    pub fn refused(&mut self, uav: UavId) -> bool {
        let n = self.refused.entry(uav).or_default();
        *n += 1;
        *n == FLAG_AFTER
    }

    /// The flagged UAVs, with their refused claims.
    pub fn flagged(&self) -> BTreeMap<UavId, u64> {
        self.refused.iter().filter(|(_, n)| **n >= FLAG_AFTER).map(|(u, n)| (*u, *n)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::messages::{CameraPose, Detection, Intrinsics};
    use convcao_proto::{ClassId, Point3};

    /// A camera 14 m up at (10, 20), looking along +x, 45° down, 90° wide.
    fn camera(uav: u32) -> UavCamera {
        UavCamera {
            uav: UavId(uav),
            pose: CameraPose {
                position: Point3::new(10.0, 20.0, 14.0),
                yaw: 0.0,
                pitch: -std::f64::consts::FRAC_PI_4,
                roll: 0.0,
            },
            intrinsics: Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 },
        }
    }

    fn report(uav: u32, pose: MonitorPose, points: &[[f64; 2]]) -> DetectionReport {
        DetectionReport {
            uav: UavId(uav),
            step: 3,
            pose,
            altitude: 14.0,
            detections: points
                .iter()
                .map(|p| Detection { class: ClassId(0), confidence: 0.9, point: Point3::new(p[0], p[1], 0.5) })
                .collect(),
        }
    }

    #[test]
    fn a_report_from_the_cameras_pose_of_what_it_sees_is_plausible() {
        let at = MonitorPose::new(10.0, 20.0, 0.0);
        // Straight ahead at the image centre, and near the left and right of the view.
        let seen = report(1, at, &[[24.0, 20.0], [20.0, 28.0], [20.0, 12.0]]);
        assert_eq!(check_report(&seen, Some(&camera(1))), Ok(()));
        assert_eq!(check_report(&report(1, at, &[]), Some(&camera(1))), Ok(()), "nothing seen is plausible");
    }

    #[test]
    fn what_the_camera_cannot_see_or_a_false_pose_is_refused() {
        let at = MonitorPose::new(10.0, 20.0, 0.0);
        let c = camera(1);
        assert_eq!(check_report(&report(1, at, &[[0.0, 20.0]]), Some(&c)), Err(Implausible::OutsideView), "behind");
        assert_eq!(check_report(&report(1, at, &[[20.0, 60.0]]), Some(&c)), Err(Implausible::OutsideView), "aside");
        assert_eq!(check_report(&report(1, at, &[[11.0, 20.0]]), Some(&c)), Err(Implausible::OutsideView), "below");
        let moved = MonitorPose::new(10.5, 20.0, 0.0);
        assert_eq!(check_report(&report(1, moved, &[]), Some(&c)), Err(Implausible::PoseMismatch));
        let turned = MonitorPose::new(10.0, 20.0, 0.01);
        assert_eq!(check_report(&report(1, turned, &[]), Some(&c)), Err(Implausible::PoseMismatch));
        let mut high = report(1, at, &[]);
        high.altitude = 30.0;
        assert_eq!(check_report(&high, Some(&c)), Err(Implausible::PoseMismatch));
        assert_eq!(check_report(&report(1, at, &[]), None), Err(Implausible::NoCamera));
        assert_eq!(check_report(&report(2, at, &[]), Some(&c)), Err(Implausible::NoCamera), "another's camera");
    }

    #[test]
    fn a_yaw_of_pi_is_the_same_as_minus_pi() {
        let mut c = camera(1);
        c.pose.yaw = -std::f64::consts::PI;
        assert_eq!(check_pose(&MonitorPose { x: 10.0, y: 20.0, yaw: std::f64::consts::PI }, None, &c), Ok(()));
    }

    #[test]
    fn a_member_is_flagged_on_its_third_refused_claim() {
        let mut s = Suspects::default();
        assert!(!s.refused(UavId(4)) && !s.refused(UavId(4)));
        assert!(s.flagged().is_empty());
        assert!(s.refused(UavId(4)), "the third flags it");
        assert!(!s.refused(UavId(4)), "once");
        assert_eq!(s.flagged(), [(UavId(4), 4)].into());
    }
}
