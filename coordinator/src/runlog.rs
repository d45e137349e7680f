//! The run log: one JSON line per scored step, appended (and, by default, synced to disk) before the step's Δ
//! are published, so that a coordinator killed at any point, or a host that lost power, restarts from the last
//! line it wrote. Every line carries the run's id, so that one run's log is never continued by another. Each line holds every UAV's
//! detections of the step, so the log alone reproduces J and every Δ (`swarm replay`, [`crate::replay`]) and a
//! restarted coordinator has the previous step to compute Δ from.

use convcao_proto::messages::{Detection, PeerStatus};
use convcao_proto::{ClassId, MonitorPose, Point3, UavId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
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
    /// m_i(k) = J(k) − J_−i(k) (0 in logs written before it was recorded).
    #[serde(default)]
    pub marginal: f64,
    /// y_i(k): the detections themselves, each as `[class, confidence, x, y, z]` (empty in logs written before
    /// they were recorded).
    #[serde(default, with = "compact")]
    pub found: Vec<Detection>,
    /// In the decentralised mode: the UAVs whose reports this UAV scored its Δ_i and m_i with (itself
    /// included; absent in the central mode, where the coordinator scores every report).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heard: Option<Vec<UavId>>,
    /// In the decentralised mode: the Δ_i(k) the coordinator's scoring of every report gives, beside the
    /// UAV's own `delta`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub central_delta: Option<f64>,
}

impl UavRecord {
    /// The UAV's measurement as Algorithm 1 takes it.
    pub fn as_step(&self) -> convcao_score::UavStep<'_> {
        convcao_score::UavStep { uav: self.uav, pose: self.pose, detections: &self.found }
    }

    /// Scores one step's records `now` (sorted by UAV) against the previous step's (Algorithm 1,
    /// [`convcao_score::score_step`]) and writes each UAV's Δ_i, m_i and own score into its record. The
    /// coordinator's lockstep and the replay of a log both score through here.
    pub fn score(
        mut now: Vec<UavRecord>,
        previous: &[UavRecord],
        config: &convcao_score::ContributionConfig,
    ) -> Result<(convcao_score::ScoredStep, Vec<UavRecord>), convcao_score::ScoreError> {
        let current: Vec<_> = now.iter().map(UavRecord::as_step).collect();
        let before: Vec<_> = previous.iter().map(UavRecord::as_step).collect();
        let scored = convcao_score::score_step(&current, &before, config)?;
        for (record, score) in now.iter_mut().zip(&scored.uavs) {
            debug_assert_eq!(record.uav, score.uav);
            (record.delta, record.marginal, record.own_score) = (score.delta, score.marginal, score.own_score);
        }
        Ok((scored, now))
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
    /// The run this step belongs to (`[run] id`; empty in logs written before it was recorded).
    #[serde(default)]
    pub run_id: String,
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
    /// Members whose reports kept failing the checks against the sim (`convcao_score::claims`), so far.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flagged: Vec<UavId>,
    /// Set on the first step after a coordinator (re)start that found an earlier log.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub resumed: bool,
    /// Set on the first step after the sim-server restarted (its steps count from 0 again).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sim_restarted: bool,
    /// When each member's report came and when the step was scored, by the coordinator's clock (absent from
    /// a replay and from the in-process experiments): the coordinator's side of the step's timeline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeline: Option<ScoredTimes>,
}

impl StepRecord {
    /// The decentralised mode: each UAV's own Δ_i(k) and m_i(k), from its status, in place of the scoring of
    /// every report (whose Δ_i is kept as `central_delta`), with whom it heard. A UAV without a status keeps
    /// the scoring of every report, and no `heard`.
    pub fn take_statuses(&mut self, statuses: &[PeerStatus]) {
        for u in self.uavs.iter_mut() {
            let Some(status) = statuses.iter().find(|s| s.uav == u.uav && s.step == self.step) else { continue };
            u.central_delta = u.delta;
            (u.delta, u.marginal) = (status.delta, status.marginal);
            u.heard = Some(status.heard.clone());
        }
    }
}

/// The coordinator's moments of one step, microseconds since the Unix epoch.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScoredTimes {
    /// `(uav, when its report came)`, for the members whose report was scored.
    pub reports_us: Vec<(UavId, u64)>,
    /// Scoring done, just before the record is written and Δ(k) published.
    pub scored_us: u64,
    /// Δ(k)'s size on the wire (one message, to every member).
    pub delta_bytes: usize,
}

/// The `[runlog]` section of the run's file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunLogSection {
    /// Sync the log to disk (fdatasync) every this many steps; 0 leaves it to the operating system (faster on
    /// slow disks, but a power loss may take the last steps with it).
    pub sync_every_steps: u32,
}

impl Default for RunLogSection {
    fn default() -> Self {
        Self { sync_every_steps: 1 }
    }
}

impl RunLogSection {
    pub fn validate(&self) -> Result<(), convcao_process::config::ConfigError> {
        if self.sync_every_steps > 100_000 {
            let reason = format!("{} is outside 0..=100000", self.sync_every_steps);
            return Err(convcao_process::config::field_error("runlog.sync_every_steps", reason));
        }
        Ok(())
    }
}

pub struct RunLog {
    path: PathBuf,
    file: File,
    sync_every: u32,
    unsynced: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum RunLogError {
    #[error("run log {path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("run log {path}, line {line}: {reason}")]
    Corrupt { path: PathBuf, line: usize, reason: String },
    #[error(
        "run log {path} belongs to run {logged:?}, not to this run ({ours:?}): choose another log, or set \
         [run] id = {logged:?} to continue it"
    )]
    OtherRun { path: PathBuf, logged: String, ours: String },
    #[error("run log {path} is being written by another process (a second coordinator or recorder on one log)")]
    Locked { path: PathBuf },
}

impl RunLog {
    /// Opens (or creates) the log and returns the records already in it. A torn last line (the process died
    /// mid-write) is dropped and the file truncated to the last complete line; a complete last record that
    /// only lacks its newline is kept and the newline written; any other bad line is an error.
    pub fn open(path: &Path) -> Result<(Self, Vec<StepRecord>), RunLogError> {
        let io = |e: std::io::Error| RunLogError::Io { path: path.to_path_buf(), reason: e.to_string() };
        let existed = path.exists();
        let mut file = OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
        // One writer per log: the lock goes with the process (a SIGKILLed coordinator's is released).
        // SAFETY: flock on a file descriptor this function owns; it only reads the descriptor.
        if unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&file), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            return Err(RunLogError::Locked { path: path.to_path_buf() });
        }
        if !existed {
            // The new file's name survives a power cut only once its directory is synced.
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(io)?;
        }
        let parsed = if existed { parse(path)? } else { Parsed::default() };
        file.set_len(parsed.good_len).map_err(io)?;
        if parsed.needs_newline {
            file.write_all(b"\n").and_then(|()| file.sync_data()).map_err(io)?;
        }
        Ok((Self { path: path.to_path_buf(), file, sync_every: 1, unsynced: 0 }, parsed.records))
    }

    /// Syncs to disk every `steps` appends (0: never, left to the operating system).
    pub fn with_sync_every(mut self, steps: u32) -> Self {
        self.sync_every = steps;
        self
    }

    /// The records of a log, read only (a torn last line is left out, the file is not touched).
    pub fn read(path: &Path) -> Result<Vec<StepRecord>, RunLogError> {
        parse(path).map(|p| p.records)
    }

    pub fn append(&mut self, record: &StepRecord) -> Result<(), RunLogError> {
        let io = |e: std::io::Error| RunLogError::Io { path: self.path.clone(), reason: e.to_string() };
        let mut line = serde_json::to_string(record).expect("records serialise");
        line.push('\n');
        self.file.write_all(line.as_bytes()).and_then(|()| self.file.flush()).map_err(io)?;
        self.unsynced += 1;
        if self.sync_every > 0 && self.unsynced >= self.sync_every {
            self.file.sync_data().map_err(io)?;
            self.unsynced = 0;
        }
        Ok(())
    }
}

/// The id a coordinator logs under: the run file's (refused when the log it continues is another run's), else
/// the id of the log it continues, else a `fresh` one.
pub fn run_id_for(
    path: &Path,
    configured: &str,
    log: &[StepRecord],
    fresh: impl FnOnce() -> String,
) -> Result<String, RunLogError> {
    let logged = log.last().map(|r| r.run_id.as_str()).filter(|id| !id.is_empty());
    match (configured, logged) {
        ("", Some(logged)) => Ok(logged.to_string()),
        ("", None) => Ok(fresh()),
        (ours, Some(logged)) if ours != logged => {
            Err(RunLogError::OtherRun { path: path.to_path_buf(), logged: logged.into(), ours: ours.into() })
        }
        (ours, _) => Ok(ours.to_string()),
    }
}

#[derive(Default)]
struct Parsed {
    records: Vec<StepRecord>,
    /// Bytes of the file the complete records fill.
    good_len: u64,
    /// The last record is complete but its newline is missing.
    needs_newline: bool,
}

/// The complete records of the log at `path`; a torn last line is left out, any other bad line is an error.
fn parse(path: &Path) -> Result<Parsed, RunLogError> {
    let bytes = std::fs::read(path).map_err(|e| RunLogError::Io { path: path.to_path_buf(), reason: e.to_string() })?;
    // The text after the last newline is the last segment: empty when the file ends with its newline.
    let segments: Vec<&[u8]> = bytes.split(|b| *b == b'\n').collect();
    let ends_with_newline = segments.last().is_some_and(|s| s.is_empty());
    let lines = if ends_with_newline { &segments[..segments.len() - 1] } else { &segments[..] };
    let mut parsed = Parsed { records: Vec::with_capacity(lines.len()), ..Parsed::default() };
    for (i, line) in lines.iter().enumerate() {
        let last = i + 1 == lines.len();
        match serde_json::from_slice::<StepRecord>(line) {
            Ok(r) => {
                parsed.records.push(r);
                let newline = !last || ends_with_newline;
                parsed.good_len += line.len() as u64 + u64::from(newline);
                parsed.needs_newline = !newline;
            }
            Err(_) if last => {
                tracing::warn!(path = %path.display(), bytes = line.len(), "leaving out a torn last line of the run log");
            }
            Err(e) => return Err(RunLogError::Corrupt { path: path.into(), line: i + 1, reason: e.to_string() }),
        }
    }
    Ok(parsed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(step: u64) -> StepRecord {
        StepRecord {
            run_id: "run-1".into(),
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
                marginal: 1.5,
                found: vec![Detection {
                    class: ClassId::TRUCK,
                    confidence: 0.7312,
                    point: Point3::new(1.0 / 3.0, -2.5, 0.1),
                }],
                heard: None,
                central_delta: None,
            }],
            wait_ms: 1.0,
            compute_ms: 0.1,
            rejected: BTreeMap::from([("detections:bad_magic".into(), 2)]),
            flagged: vec![UavId(1)],
            resumed: false,
            sim_restarted: false,
            timeline: Some(ScoredTimes {
                reports_us: vec![(UavId(0), 1_765_000_000_000_123)],
                scored_us: 1_765_000_000_000_456,
                delta_bytes: 96,
            }),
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
        // One writer at a time: a second opening is refused while the first holds the log.
        assert!(matches!(RunLog::open(&path), Err(RunLogError::Locked { .. })));
        assert_eq!(RunLog::read(&path).unwrap().len(), 3, "reading needs no lock");
        drop(log);
        let (_, old) = RunLog::open(&path).unwrap();
        assert_eq!(old.iter().map(|r| r.step).collect::<Vec<_>>(), vec![0, 1, 2]);
        // Garbage in the middle is not silently skipped.
        let text = std::fs::read_to_string(&path).unwrap().replacen("{\"run_id\":\"run-1\",\"step\":1", "garbage", 1);
        std::fs::write(&path, text).unwrap();
        assert!(matches!(RunLog::open(&path), Err(RunLogError::Corrupt { line: 2, .. })));
        std::fs::remove_file(&path).ok();
    }

    fn steps_in(path: &Path) -> Vec<u64> {
        RunLog::open(path).unwrap().1.iter().map(|r| r.step).collect()
    }

    #[test]
    fn a_complete_last_record_without_its_newline_is_kept_and_the_log_goes_on() {
        let path = std::env::temp_dir().join(format!("convcao-runlog-nl-{}.jsonl", std::process::id()));
        let line = |s| serde_json::to_string(&record(s)).unwrap();
        // The process died between the record and its newline.
        std::fs::write(&path, format!("{}\n{}", line(0), line(1))).unwrap();
        let (mut log, old) = RunLog::open(&path).unwrap();
        assert_eq!(old, vec![record(0), record(1)]);
        log.append(&record(2)).unwrap();
        drop(log);
        assert_eq!(steps_in(&path), vec![0, 1, 2], "and again after the next restart");
        assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 3);
        // A tail of zeros (a file system that lost the last write after a power cut) is a torn line too.
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(&[0u8; 300]).unwrap();
        drop(f);
        let (mut log, old) = RunLog::open(&path).unwrap();
        assert_eq!(old.len(), 3);
        log.append(&record(3)).unwrap();
        drop(log);
        assert_eq!(steps_in(&path), vec![0, 1, 2, 3]);
        // A torn line followed by its newline (the rest of the line was lost) is left out as well.
        std::fs::write(&path, format!("{}\n{{\"step\": 1, \"j\"\n", line(0))).unwrap();
        assert_eq!(steps_in(&path), vec![0]);
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn a_log_is_continued_only_by_its_own_run() {
        let p = Path::new("run.jsonl");
        let log = vec![record(0)];
        assert_eq!(run_id_for(p, "run-1", &log, || unreachable!()).unwrap(), "run-1");
        assert_eq!(run_id_for(p, "", &log, || unreachable!()).unwrap(), "run-1", "no id configured: the log's");
        assert_eq!(run_id_for(p, "", &[], || "fresh".into()).unwrap(), "fresh");
        assert_eq!(run_id_for(p, "run-2", &[], || unreachable!()).unwrap(), "run-2");
        let e = run_id_for(p, "run-2", &log, || unreachable!()).unwrap_err();
        assert!(matches!(e, RunLogError::OtherRun { .. }), "{e}");
        assert!(e.to_string().contains("run-1") && e.to_string().contains("run-2"));
        let old = StepRecord { run_id: String::new(), ..record(0) };
        assert_eq!(run_id_for(p, "run-2", &[old], || unreachable!()).unwrap(), "run-2", "an old log without ids");
    }
}
