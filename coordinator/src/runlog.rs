//! The run log: one JSON line per scored step, appended (and flushed) before the step's Δ are published, so
//! that a coordinator killed at any point restarts from the last line it wrote. Each line holds every UAV's
//! detections of the step, so the log alone reproduces J and every Δ (`swarm replay`, [`crate::replay`]) and a
//! restarted coordinator has the previous step to compute Δ from.

use convcao_proto::messages::Detection;
use convcao_proto::{ClassId, MonitorPose, Point3, UavId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

/// One UAV's part of a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UavRecord {
    pub uav: UavId,
    pub pose: MonitorPose,
    pub detections: usize,
    /// Δ_i(k); `None` for a UAV without a previous step (it just joined).
    pub delta: Option<f64>,
    /// s_i(k): the UAV's own score (its best detection per object it sees).
    pub own_score: f64,
    /// y_i(k): the detections themselves, each as `[class, confidence, x, y, z]` (empty in logs written before
    /// they were recorded).
    #[serde(default, with = "compact")]
    pub found: Vec<Detection>,
}

impl UavRecord {
    /// The UAV's measurement as Algorithm 1 takes it.
    pub fn as_step(&self) -> crate::UavStep<'_> {
        crate::UavStep { uav: self.uav, pose: self.pose, detections: &self.found }
    }
}

/// Detections as arrays of five numbers: a fifth of the size of the field-named form.
mod compact {
    use super::*;
    use serde::{Deserializer, Serializer};

    type Row = (u16, f32, f64, f64, f64);

    pub fn serialize<S: Serializer>(found: &[Detection], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(found.iter().map(|d| (d.class.0, d.confidence, d.point.x, d.point.y, d.point.z)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Detection>, D::Error> {
        let rows = Vec::<Row>::deserialize(d)?;
        Ok(rows
            .into_iter()
            .map(|(class, confidence, x, y, z)| Detection {
                class: ClassId(class),
                confidence,
                point: Point3::new(x, y, z),
            })
            .collect())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    pub step: u64,
    /// J(k), the unique-object score.
    pub j: f64,
    pub unique_objects: usize,
    pub detections: usize,
    /// Live members at the start of the step, and who joined or left at its boundary.
    pub members: Vec<UavId>,
    pub joined: Vec<UavId>,
    pub left: Vec<UavId>,
    /// Members whose detections did not arrive before the timeout.
    pub missing: Vec<UavId>,
    pub uavs: Vec<UavRecord>,
    /// From the step's tick to the last report, and the scoring itself, milliseconds.
    pub wait_ms: f64,
    pub compute_ms: f64,
    /// Refused messages since the run began, by reason.
    pub rejected: BTreeMap<String, u64>,
    /// Set on the first step after a coordinator (re)start that found an earlier log.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub resumed: bool,
    /// Set on the first step after the sim-server restarted (its steps count from 0 again).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sim_restarted: bool,
}

pub struct RunLog {
    path: PathBuf,
    file: File,
}

#[derive(Debug, thiserror::Error)]
pub enum RunLogError {
    #[error("run log {path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("run log {path}, line {line}: {reason}")]
    Corrupt { path: PathBuf, line: usize, reason: String },
}

impl RunLog {
    /// Opens (or creates) the log and returns the records already in it. A torn last line (the process died
    /// mid-write) is dropped and the file truncated to the last complete line; any other bad line is an error.
    pub fn open(path: &Path) -> Result<(Self, Vec<StepRecord>), RunLogError> {
        let io = |e: std::io::Error| RunLogError::Io { path: path.to_path_buf(), reason: e.to_string() };
        let (records, good_len) = if path.exists() { parse(path)? } else { (Vec::new(), 0) };
        let file = OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
        file.set_len(good_len).map_err(io)?;
        Ok((Self { path: path.to_path_buf(), file }, records))
    }

    /// The records of a log, read only (a torn last line is left out, the file is not touched).
    pub fn read(path: &Path) -> Result<Vec<StepRecord>, RunLogError> {
        parse(path).map(|(records, _)| records)
    }

    pub fn append(&mut self, record: &StepRecord) -> Result<(), RunLogError> {
        let mut line = serde_json::to_string(record).expect("records serialise");
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(|e| RunLogError::Io { path: self.path.clone(), reason: e.to_string() })
    }
}

/// The complete records of the log at `path` and the length of the file they fill; a torn last line is
/// left out, any other bad line is an error.
fn parse(path: &Path) -> Result<(Vec<StepRecord>, u64), RunLogError> {
    let io = |e: std::io::Error| RunLogError::Io { path: path.to_path_buf(), reason: e.to_string() };
    let lines: Vec<String> =
        BufReader::new(File::open(path).map_err(io)?).lines().collect::<Result<_, _>>().map_err(io)?;
    let mut records = Vec::with_capacity(lines.len());
    let mut good_len = 0u64;
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str::<StepRecord>(line) {
            Ok(r) => {
                records.push(r);
                good_len += line.len() as u64 + 1;
            }
            Err(_) if i + 1 == lines.len() => {
                tracing::warn!(path = %path.display(), "leaving out a torn last line of the run log");
            }
            Err(e) => return Err(RunLogError::Corrupt { path: path.into(), line: i + 1, reason: e.to_string() }),
        }
    }
    Ok((records, good_len))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(step: u64) -> StepRecord {
        StepRecord {
            step,
            j: 1.5,
            unique_objects: 2,
            detections: 3,
            members: vec![UavId(0)],
            joined: vec![],
            left: vec![],
            missing: vec![],
            uavs: vec![UavRecord {
                uav: UavId(0),
                pose: MonitorPose::new(1.0, 2.0, 0.5),
                detections: 3,
                delta: None,
                own_score: 1.5,
                found: vec![Detection {
                    class: ClassId::TRUCK,
                    confidence: 0.7312,
                    point: Point3::new(1.0 / 3.0, -2.5, 0.1),
                }],
            }],
            wait_ms: 1.0,
            compute_ms: 0.1,
            rejected: BTreeMap::from([("detections:bad_magic".into(), 2)]),
            resumed: false,
            sim_restarted: false,
        }
    }

    #[test]
    fn reopening_returns_what_was_written_and_drops_a_torn_line() {
        let path = std::env::temp_dir().join(format!("convcao-runlog-{}.jsonl", std::process::id()));
        std::fs::remove_file(&path).ok();
        let (mut log, old) = RunLog::open(&path).unwrap();
        assert!(old.is_empty());
        log.append(&record(0)).unwrap();
        log.append(&record(1)).unwrap();
        drop(log);
        // A crash mid-line.
        std::fs::OpenOptions::new().append(true).open(&path).unwrap().write_all(b"{\"step\": 2, \"j\"").unwrap();
        let (mut log, old) = RunLog::open(&path).unwrap();
        assert_eq!(old, vec![record(0), record(1)]);
        log.append(&record(2)).unwrap();
        let (_, old) = RunLog::open(&path).unwrap();
        assert_eq!(old.iter().map(|r| r.step).collect::<Vec<_>>(), vec![0, 1, 2]);
        // Garbage in the middle is not silently skipped.
        let text = std::fs::read_to_string(&path).unwrap().replacen("{\"step\":1", "garbage", 1);
        std::fs::write(&path, text).unwrap();
        assert!(matches!(RunLog::open(&path), Err(RunLogError::Corrupt { line: 2, .. })));
        std::fs::remove_file(&path).ok();
    }
}
