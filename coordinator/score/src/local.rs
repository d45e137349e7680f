//! Algorithm 1 for one UAV, from what that UAV hears: its own report of step k and those of its neighbours.
//! The decentralised swarm (no coordinator) runs this in every agent; the coordinator's [`contributions`] runs
//! the same functions over every report.
//!
//! UAV i's marginal contribution m_i(k) = J(k) − J_−i(k) depends only on the groups of matched detections
//! that hold one of i's detections ([`Scene::replacement_loss`] rebuilds just those). A detection of UAV j can
//! join such a group only if it lies within the match radius r of one of i's detections (or of a detection
//! that does, and so on), so the UAVs whose detections lie within r of i's — its *neighbours* — are what i
//! must hear; a chain of matches through a UAV i does not hear is what can make the local answer differ
//! from the coordinator's. Hearing every UAV gives the coordinator's answer bit for bit: the same reports in
//! the same canonical order, scored by the same code.
//!
//! Δ_i(k) needs m_i(k−1) (the marginal difference) or i's detections of step k−1 (the paper's
//! counterfactual): both are i's own, kept from its last step ([`OwnPrevious`]).
//!
//! [`contributions`]: crate::contributions

use crate::{ContributionConfig, Counterfactual, Scene, ScoreError, UavDetections, UavStep};
use convcao_proto::messages::{Detection, GroundBox};
use convcao_proto::{MonitorPose, UavId};

/// The ground rectangle around `detections`; `None` for none.
pub fn extent(detections: &[Detection]) -> Option<GroundBox> {
    let mut points = detections.iter().map(|d| [d.point.x, d.point.y]);
    let first = points.next()?;
    Some(points.fold(GroundBox { min: first, max: first }, |e, p| GroundBox {
        min: [e.min[0].min(p[0]), e.min[1].min(p[1])],
        max: [e.max[0].max(p[0]), e.max[1].max(p[1])],
    }))
}

/// The rectangle around both.
pub fn union(a: GroundBox, b: GroundBox) -> GroundBox {
    GroundBox {
        min: [a.min[0].min(b.min[0]), a.min[1].min(b.min[1])],
        max: [a.max[0].max(b.max[0]), a.max[1].max(b.max[1])],
    }
}

/// Whether a point of `a` and a point of `b` can be within `radius` of each other: the rectangles are no
/// farther apart than `radius` along both axes.
pub fn within(a: &GroundBox, b: &GroundBox, radius: f64) -> bool {
    (0..2).all(|i| a.min[i] - b.max[i] <= radius && b.min[i] - a.max[i] <= radius)
}

/// What UAV i keeps of its last scored step for the next Δ_i.
#[derive(Debug, Clone, PartialEq)]
pub struct OwnPrevious {
    pub pose: MonitorPose,
    pub detections: Vec<Detection>,
    /// m_i(k−1), as this UAV computed it.
    pub marginal: f64,
}

/// Algorithm 1's answer for one UAV, from what it heard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnScore {
    pub uav: UavId,
    /// m_i(k) = J(k) − J_−i(k) over the heard reports.
    pub marginal: f64,
    /// Δ_i(k), when UAV i has a previous step.
    pub delta: Option<f64>,
    /// s_i(k): the confidence of the objects UAV i sees best, among the heard reports.
    pub own_score: f64,
    /// J over the heard reports: the swarm's J(k) when every member was heard.
    pub heard_j: f64,
}

/// Algorithm 1 for `uav` over `heard`, the reports of step k it has (its own among them), and its own
/// `previous` step. The same answer as [`crate::contributions`] gives `uav` when `heard` is every report.
pub fn own_contribution(
    uav: UavId,
    heard: &[UavStep<'_>],
    previous: Option<&OwnPrevious>,
    config: &ContributionConfig,
) -> Result<OwnScore, ScoreError> {
    let own = heard.iter().find(|u| u.uav == uav).ok_or(ScoreError::NotHeard(uav))?;
    let views: Vec<UavDetections<'_>> =
        heard.iter().map(|u| UavDetections { uav: u.uav, detections: u.detections }).collect();
    let scene = Scene::new(&views, &config.score)?;
    let marginal = scene.replacement_loss(uav, &[])?;
    let delta = match previous {
        None => None,
        Some(p) => {
            let difference = match config.counterfactual {
                Counterfactual::MarginalDifference => marginal - p.marginal,
                Counterfactual::PreviousDetections => scene.replacement_loss(uav, &p.detections)?,
            };
            Some(config.delta.delta(difference, config.delta.step_norm(&p.pose, &own.pose)))
        }
    };
    let report = scene.report();
    let own_score = report.own_scores.iter().find(|(id, _)| *id == uav).map_or(0.0, |(_, s)| *s);
    Ok(OwnScore { uav, marginal, delta, own_score, heard_j: report.j })
}

/// The UAVs of `others` whose detections may match `uav`'s: those whose extents lie within the match radius
/// of `own` (its detections of step k, and of k−1 for the paper's counterfactual). A UAV without detections
/// matches nobody.
pub fn neighbours(own: Option<GroundBox>, others: &[(UavId, Option<GroundBox>)], radius: f64) -> Vec<UavId> {
    let Some(own) = own else { return Vec::new() };
    others.iter().filter(|(_, e)| e.is_some_and(|e| within(&own, &e, radius))).map(|(id, _)| *id).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contributions;
    use convcao_proto::{ClassId, Point3};

    fn car(x: f64, y: f64, c: f32) -> Detection {
        Detection { class: ClassId::CAR, confidence: c, point: Point3::new(x, y, 0.7) }
    }

    #[test]
    fn hearing_everyone_gives_the_coordinators_answer_bit_for_bit() {
        let now = [
            vec![car(0.0, 0.0, 0.9), car(5.0, 0.0, 0.4)],
            vec![car(0.3, 0.1, 0.7), car(20.0, 0.0, 0.8)],
            vec![car(20.4, 0.2, 0.6), car(5.2, 0.1, 0.95)],
        ];
        let before = [vec![car(0.1, 0.0, 0.5)], vec![car(19.0, 0.0, 0.8)], vec![car(5.0, 0.3, 0.3)]];
        let poses = [MonitorPose::new(0.0, 0.0, 0.0), MonitorPose::new(3.0, 1.0, 0.5), MonitorPose::new(9.0, 2.0, 1.0)];
        let step = |d: &[Vec<Detection>; 3], shift: f64| -> Vec<(UavId, MonitorPose, Vec<Detection>)> {
            (0..3)
                .map(|i| (UavId(i as u32), MonitorPose::new(poses[i].x + shift, poses[i].y, 0.0), d[i].clone()))
                .collect()
        };
        let (cur, prev) = (step(&now, 1.0), step(&before, 0.0));
        fn view(s: &[(UavId, MonitorPose, Vec<Detection>)]) -> Vec<UavStep<'_>> {
            s.iter().map(|(uav, pose, d)| UavStep { uav: *uav, pose: *pose, detections: d }).collect()
        }
        for config in [ContributionConfig::default(), ContributionConfig::paper()] {
            let central = contributions(&view(&cur), &view(&prev), &config).unwrap();
            let earlier = contributions(&view(&prev), &[], &config).unwrap();
            for c in &central.contributions {
                let i = c.uav.0 as usize;
                let previous = OwnPrevious {
                    pose: prev[i].1,
                    detections: prev[i].2.clone(),
                    marginal: earlier.contributions[i].marginal,
                };
                let own = own_contribution(c.uav, &view(&cur), Some(&previous), &config).unwrap();
                assert_eq!(own.marginal.to_bits(), c.marginal.to_bits(), "{config:?}");
                assert_eq!(own.delta.map(f64::to_bits), c.delta.map(f64::to_bits), "{config:?}");
                assert_eq!(own.heard_j.to_bits(), central.report.j.to_bits());
            }
        }
    }

    #[test]
    fn a_uav_needs_only_those_whose_detections_can_match_its_own() {
        let a = [car(0.0, 0.0, 0.9), car(5.0, 0.0, 0.4)];
        let b = [car(0.3, 0.1, 0.7)]; // matches a's first car
        let far = [car(60.0, 60.0, 0.8)];
        let extents = [(UavId(1), extent(&b)), (UavId(2), extent(&far)), (UavId(3), None)];
        assert_eq!(neighbours(extent(&a), &extents, 2.5), vec![UavId(1)]);
        assert_eq!(neighbours(None, &extents, 2.5), Vec::<UavId>::new());
        let steps = |with_far: bool| {
            let mut s = vec![
                UavStep { uav: UavId(0), pose: MonitorPose::new(0.0, 0.0, 0.0), detections: &a },
                UavStep { uav: UavId(1), pose: MonitorPose::new(1.0, 0.0, 0.0), detections: &b },
            ];
            if with_far {
                s.push(UavStep { uav: UavId(2), pose: MonitorPose::new(50.0, 50.0, 0.0), detections: &far });
            }
            s
        };
        let config = ContributionConfig::default();
        let all = own_contribution(UavId(0), &steps(true), None, &config).unwrap();
        let near = own_contribution(UavId(0), &steps(false), None, &config).unwrap();
        assert_eq!(all.marginal.to_bits(), near.marginal.to_bits());
        assert_eq!(all.own_score.to_bits(), near.own_score.to_bits());
        assert!(all.heard_j > near.heard_j, "the far UAV's car is in J, not in what UAV 0 hears");
        assert_eq!(
            own_contribution(UavId(7), &steps(false), None, &config),
            Err(ScoreError::NotHeard(UavId(7))),
            "a UAV scores only steps its own report is in"
        );
    }

    #[test]
    fn boxes_within_the_radius_touch() {
        let e = |x0, y0, x1, y1| GroundBox { min: [x0, y0], max: [x1, y1] };
        assert!(within(&e(0.0, 0.0, 1.0, 1.0), &e(3.0, 0.0, 4.0, 1.0), 2.0));
        assert!(!within(&e(0.0, 0.0, 1.0, 1.0), &e(3.1, 0.0, 4.0, 1.0), 2.0));
        assert!(!within(&e(0.0, 0.0, 1.0, 1.0), &e(0.0, 3.5, 1.0, 4.0), 2.0), "apart along y");
        assert_eq!(union(e(0.0, 0.0, 1.0, 1.0), e(-1.0, 2.0, 0.5, 3.0)), e(-1.0, 0.0, 1.0, 3.0));
        assert_eq!(extent(&[]), None);
    }
}
