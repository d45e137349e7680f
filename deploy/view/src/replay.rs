//! `convcao-view replay DIR`: a finished run's directory as a Rerun recording, from what the run logged — no
//! re-run. Each step of `run.jsonl` gives every UAV's pose, 3-D detections, Δ_i and own score, and J; the
//! unique objects are grouped again by the coordinator's own scoring code, with the run file's settings. The
//! views are rendered again from the run's seed every `--frames-every` steps and at the last step (with
//! `--frames-every 0`, each UAV's last view as the run saved it, `views/uav-N.png`).

use crate::scene::{self, TIMELINE};
use crate::sink::{self, SinkArgs};
use crate::world::{ViewArgs, Views};
use anyhow::Context;
use convcao_coordinator::runlog::RunLog;
use convcao_proto::{MonitorPose, UavId};
use convcao_run_file::SwarmFile;
use convcao_score::{Scene, UavDetections};
use convcao_sim_server::camera::Camera;
use convcao_sim_server::city::City;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The run directory (`swarm run --out DIR`)
    pub dir: PathBuf,
    #[command(flatten)]
    pub sink: SinkArgs,
    /// (With `--frames-every 0`, each UAV's last view as the run saved it, `views/uav-N.png`, is shown.)
    #[command(flatten)]
    pub views: ViewArgs,
}

pub fn replay(args: &ReplayArgs) -> anyhow::Result<()> {
    let dir = &args.dir;
    let file = SwarmFile::load(&dir.join("swarm.toml")).context("the run directory's swarm.toml")?;
    file.validate().context("the run directory's swarm.toml")?;
    let records = RunLog::read(&dir.join("run.jsonl"))?;
    anyhow::ensure!(!records.is_empty(), "{} holds no step", dir.join("run.jsonl").display());
    let uavs = records.iter().flat_map(|r| r.members.iter()).map(|u| u.0 + 1).max().unwrap_or(file.run.uavs);
    let rec = sink::open(&records[0].run_id, uavs, &args.sink)?;
    let area = file
        .common()
        .operational_area()
        .unwrap_or_else(|| convcao_proto::paper_areas()[file.run.area as usize - 1].clone());
    scene::log_city(&rec, &City::generate(file.run.seed), &area)?;
    let mut frames = Views::new(&file, &args.views)?;
    for r in &records {
        rec.set_time_sequence(TIMELINE, r.step as i64);
        let altitude = |uav: UavId| convcao_sim_server::world::altitude_of_slot(uav.0);
        let last = Some(r.step) == records.last().map(|l| l.step);
        frames.log(&rec, r.step, last, r.uavs.iter().map(|u| (u.uav, u.pose, altitude(u.uav))))?;
        for u in &r.uavs {
            // The run's UAVs fly at their spawn altitude: slot = id (`swarm run` asks for no other).
            let altitude = convcao_sim_server::world::altitude_of_slot(u.uav.0);
            let camera = camera_of(&file, u.pose, altitude);
            scene::log_camera(&rec, u.uav, &camera.pose(), &camera.k)?;
            scene::log_detections(&rec, u.uav, &u.found)?;
        }
        let views: Vec<UavDetections> =
            r.uavs.iter().map(|u| UavDetections { uav: u.uav, detections: &u.found }).collect();
        let objects = Scene::new(&views, &file.coordinator.score).map(|s| s.objects()).unwrap_or_default();
        scene::log_objects(&rec, &objects)?;
        let scores: Vec<(UavId, Option<f64>, f64)> = r.uavs.iter().map(|u| (u.uav, u.delta, u.own_score)).collect();
        scene::log_scores(&rec, r.j, r.unique_objects, &scores)?;
        for event in events(r) {
            scene::log_event(&rec, &event)?;
        }
    }
    // Without rendered views, at least the last ones the run saved.
    if let Some(last) = records.last().filter(|_| args.views.frames_every == 0) {
        rec.set_time_sequence(TIMELINE, last.step as i64);
        for (uav, png) in last_views(dir) {
            scene::log_view_png(&rec, uav, png)?;
        }
    }
    rec.flush_blocking().context("cannot finish the recording")?;
    eprintln!("convcao-view: {} steps of {} replayed", records.len(), dir.display());
    Ok(())
}

/// The camera of a UAV at `pose` and `altitude` with the run's camera.
pub fn camera_of(file: &SwarmFile, pose: MonitorPose, altitude: f64) -> Camera {
    Camera::new(file.camera, convcao_proto::Point3::new(pose.x, pose.y, altitude), pose.yaw)
}

/// The membership changes of a step, as lines of the event log.
pub fn events(r: &convcao_coordinator::runlog::StepRecord) -> Vec<String> {
    let ids = |v: &[UavId]| v.iter().map(|u| u.0.to_string()).collect::<Vec<_>>().join(", ");
    let mut out = Vec::new();
    if !r.joined.is_empty() {
        out.push(format!("step {}: UAV {} joined ({} members)", r.step, ids(&r.joined), r.members.len()));
    }
    if !r.left.is_empty() {
        out.push(format!("step {}: UAV {} left ({} members)", r.step, ids(&r.left), r.members.len()));
    }
    if !r.missing.is_empty() {
        out.push(format!("step {}: no detections in time from UAV {}", r.step, ids(&r.missing)));
    }
    out
}

/// `views/uav-N.png` of the run directory, by UAV.
fn last_views(dir: &Path) -> Vec<(UavId, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir.join("views")) else { return Vec::new() };
    let mut out: Vec<(UavId, Vec<u8>)> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let id: u32 = name.strip_prefix("uav-")?.strip_suffix(".png")?.parse().ok()?;
            Some((UavId(id), std::fs::read(e.path()).ok()?))
        })
        .collect();
    out.sort_by_key(|v| v.0);
    out
}
