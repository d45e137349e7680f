//! Replaying a run log: every step's J and Δ recomputed from the detections the log holds, with the same
//! [`UavRecord::score`] the coordinator ran, and compared bit for bit with what was logged. A match shows that the
//! log is a complete record of the run's scoring; a mismatch names the step and the value. A decentralised run's
//! log also says whom each UAV heard: its Δ_i is replayed from those reports, as the agent scored it.

use crate::runlog::{StepRecord, UavRecord};
use convcao_proto::UavId;
use convcao_score::{ContributionConfig, ScoreError, local};

/// A value that differs between the log and its replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    pub step: u64,
    /// `"j"`, `"unique_objects"`, or `"delta of uav-3"`, `"own_score of uav-3"`.
    pub what: String,
    pub logged: String,
    pub replayed: String,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayReport {
    /// Steps replayed.
    pub steps: usize,
    /// Δ values compared (UAVs with a previous step).
    pub deltas: usize,
    pub mismatches: Vec<Mismatch>,
}

impl ReplayReport {
    pub fn matched(&self) -> bool {
        self.mismatches.is_empty()
    }
}

/// Replays `records` (one run log, in order) with the run's `[coordinator]` configuration.
pub fn replay(records: &[StepRecord], config: &ContributionConfig) -> Result<ReplayReport, ScoreError> {
    let mut report = ReplayReport::default();
    let mut previous: &[UavRecord] = &[];
    for record in records {
        if record.sim_restarted {
            previous = &[]; // a new world: the coordinator started afresh
        }
        let (scored, uavs) = UavRecord::score(record.uavs.clone(), previous, config)?;
        let (j, unique) = (scored.j, scored.unique_objects);
        let mut differ = |what: String, logged: String, replayed: String| {
            if logged != replayed {
                report.mismatches.push(Mismatch { step: record.step, what, logged, replayed });
            }
        };
        // `{:?}` of an f64 is its shortest exact form: equal strings are equal bits.
        differ("j".into(), format!("{:?}", record.j), format!("{j:?}"));
        differ("unique_objects".into(), record.unique_objects.to_string(), unique.to_string());
        for (logged, replayed) in record.uavs.iter().zip(&uavs) {
            let name = |what: &str, uav: UavId| format!("{what} of {uav}");
            let delta = match &logged.heard {
                None => replayed.delta,
                // Decentralised: the UAV's own Δ_i from the reports it heard, and the coordinator's beside it.
                Some(heard) => {
                    differ(
                        name("central_delta", logged.uav),
                        format!("{:?}", logged.central_delta),
                        format!("{:?}", replayed.delta),
                    );
                    own_delta(logged.uav, heard, &record.uavs, previous, config)?
                }
            };
            differ(name("delta", logged.uav), format!("{:?}", logged.delta), format!("{delta:?}"));
            differ(
                name("own_score", logged.uav),
                format!("{:?}", logged.own_score),
                format!("{:?}", replayed.own_score),
            );
            report.deltas += usize::from(logged.delta.is_some());
        }
        report.steps += 1;
        previous = &record.uavs;
    }
    Ok(report)
}

/// Δ_i(k) as UAV `uav` scored it in the decentralised mode: over the reports of `heard`, with its own
/// previous step's pose, detections and m_i.
fn own_delta(
    uav: UavId,
    heard: &[UavId],
    now: &[UavRecord],
    previous: &[UavRecord],
    config: &ContributionConfig,
) -> Result<Option<f64>, ScoreError> {
    let steps: Vec<_> = now.iter().filter(|u| heard.contains(&u.uav)).map(UavRecord::as_step).collect();
    let before = previous.iter().find(|p| p.uav == uav).map(|p| local::OwnPrevious {
        pose: p.pose,
        detections: p.found.clone(),
        marginal: p.marginal,
    });
    Ok(local::own_contribution(uav, &steps, before.as_ref(), config)?.delta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::messages::Detection;
    use convcao_proto::{ClassId, MonitorPose, Point3};

    fn uav(id: u32, x: f64, points: &[(f64, f32)]) -> UavRecord {
        UavRecord {
            uav: UavId(id),
            pose: MonitorPose::new(x, 0.0, 0.0),
            detections: points.len(),
            delta: None,
            own_score: 0.0,
            marginal: 0.0,
            found: points
                .iter()
                .map(|&(px, c)| Detection { class: ClassId::CAR, confidence: c, point: Point3::new(px, 0.0, 0.0) })
                .collect(),
            heard: None,
            central_delta: None,
        }
    }

    /// Records as the coordinator would log them, step after step.
    fn logged(steps: &[Vec<UavRecord>], config: &ContributionConfig) -> Vec<StepRecord> {
        let mut previous = Vec::new();
        steps
            .iter()
            .enumerate()
            .map(|(k, now)| {
                let (scored, uavs) = UavRecord::score(now.clone(), &previous, config).unwrap();
                previous = uavs.clone();
                StepRecord {
                    run_id: "replayed".into(),
                    step: k as u64,
                    j: scored.j,
                    unique_objects: scored.unique_objects,
                    detections: scored.detections,
                    members: uavs.iter().map(|u| u.uav).collect(),
                    joined: vec![],
                    left: vec![],
                    missing: vec![],
                    uavs,
                    wait_ms: 0.0,
                    compute_ms: 0.0,
                    rejected: Default::default(),
                    flagged: Vec::new(),
                    resumed: false,
                    sim_restarted: false,
                    timeline: None,
                }
            })
            .collect()
    }

    #[test]
    fn a_faithful_log_replays_exactly_and_a_changed_one_does_not() {
        let config = ContributionConfig::default();
        let steps = vec![
            vec![uav(0, 0.0, &[(1.0, 0.9)]), uav(1, 5.0, &[(1.1, 0.5), (9.0, 0.4)])],
            vec![uav(0, 1.0, &[(1.0, 0.8), (20.0, 0.7)]), uav(1, 6.0, &[(9.0, 0.6)])],
            vec![uav(0, 2.5, &[(20.0, 0.75)]), uav(1, 6.5, &[(9.0, 0.6), (1.0, 0.3)])],
        ];
        let mut records = logged(&steps, &config);
        let report = replay(&records, &config).unwrap();
        assert!(report.matched(), "{:?}", report.mismatches);
        assert_eq!((report.steps, report.deltas), (3, 4));
        // One confidence changed in the log: the J of that step and the Δ of both steps that use it differ.
        records[1].uavs[1].found[0].confidence = 0.61;
        let report = replay(&records, &config).unwrap();
        let steps: Vec<u64> = report.mismatches.iter().map(|m| m.step).collect();
        assert!(steps.contains(&1) && steps.contains(&2), "{:?}", report.mismatches);
        assert!(report.mismatches.iter().any(|m| m.what == "j" && m.step == 1));
    }
}
