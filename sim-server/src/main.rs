//! `sim-server`: the embedded city simulator. `serve` runs it on Zenoh in the swarm's lockstep; `snapshot`
//! renders one view and writes what a person wants to look at; `dataset` writes labelled frames.

use clap::{Parser, Subcommand};
use convcao_proto::keys::RunName;
use convcao_proto::net::{Mode, NetConfig};
use convcao_proto::{MonitorPose, UavId};
use convcao_sim::camera::CameraSpec;
use convcao_sim::image_io::{self, Canvas};
use convcao_sim::map::{self, MapFrame};
use convcao_sim::server::{ServerConfig, WorldSection, serve};
use convcao_sim::truth;
use convcao_sim::world::World;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// The ConvCAO city simulator: a seeded procedural city with traffic, UAVs and RGB + depth cameras.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one UAV view and write rgb.png, depth.pfm (lossless metres), depth.png (for the eye), truth.json,
    /// truth_boxes.png (the ground-truth boxes drawn) and map.png (the city from above with the three areas and the camera footprint) into DIR.
    Snapshot {
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Operational area (1, 2 or 3) the pose belongs to; it is highlighted and the pose checked against it.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=3))]
        area: u8,
        /// UAV pose as x,y,yaw (metres, metres, degrees).
        #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
        pose: MonitorPose,
        /// Altitude slot: 14 m + 0.5 m per slot.
        #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=255))]
        uav_slot: u32,
        /// Simulated steps of traffic before the snapshot.
        #[arg(long, default_value_t = 5)]
        warmup_steps: u32,
        #[command(flatten)]
        image: ImageArgs,
        #[arg(long)]
        out: PathBuf,
    },
    /// Serve the world over Zenoh in the swarm's lockstep (see DESIGN.md) until --max-steps or Ctrl-C; prints a
    /// JSON summary (steps, timeouts, refused messages by reason) at the end.
    Serve {
        /// Run name: the key space is convcao/<run>/….
        #[arg(long, default_value = "default")]
        run: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Operational area (1, 2 or 3) where UAVs spawn unless they ask for a pose.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=3))]
        area: u8,
        #[command(flatten)]
        image: ImageArgs,
        /// Longest wait for the live UAVs' commands before a step advances anyway, ms.
        #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(10..=600_000))]
        step_timeout_ms: u64,
        /// UAVs to wait for before the first step.
        #[arg(long, default_value_t = 1)]
        expect_uavs: usize,
        /// Longest wait for them, ms.
        #[arg(long, default_value_t = 30_000)]
        start_timeout_ms: u64,
        #[arg(long)]
        max_steps: Option<u64>,
        /// Do not publish ground truth.
        #[arg(long)]
        no_truth: bool,
        #[command(flatten)]
        net: NetArgs,
        /// Also write the summary JSON here.
        #[arg(long)]
        summary: Option<PathBuf>,
    },
    /// Serve the world for a swarm run described by the run's TOML file ([run], [zenoh], [timeouts], [camera]),
    /// as a client of the run's router; stops after [run] steps, on Ctrl-C or SIGTERM.
    Run {
        #[arg(long)]
        config: PathBuf,
        /// Router endpoint, overriding [zenoh] router.
        #[arg(long)]
        router: Option<String>,
        /// Also write the summary JSON here.
        #[arg(long)]
        summary: Option<PathBuf>,
    },
    /// Write N frames with YOLO labels (images/, labels/, depth/, classes.txt) into DIR, from poses sampled in
    /// the three areas as the swarm would fly them, traffic moving between frames.
    Dataset {
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        frames: u32,
        #[command(flatten)]
        image: ImageArgs,
        #[arg(long)]
        out: PathBuf,
    },
}

/// Image size of the UAV cameras.
#[derive(clap::Args, Debug, Clone, Copy)]
struct ImageArgs {
    /// Image width, pixels (8..=1024).
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Image height, pixels (8..=1024).
    #[arg(long, default_value_t = 240)]
    height: u32,
}

impl ImageArgs {
    fn spec(&self) -> CameraSpec {
        CameraSpec { width: self.width, height: self.height, ..Default::default() }
    }
}

/// Zenoh endpoints, shared by every process's command line.
#[derive(clap::Args, Debug, Clone)]
struct NetArgs {
    /// Zenoh mode: peer, client or router.
    #[arg(long, default_value = "peer")]
    mode: String,
    /// Endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    listen: Vec<String>,
    /// Endpoint to connect to (repeatable): one router or peer is enough to span hosts.
    #[arg(long)]
    connect: Vec<String>,
    /// Link lease, ms: a process silent this long is taken as gone.
    #[arg(long, default_value_t = 1000)]
    lease_ms: u64,
    /// A Zenoh configuration file for anything else (the options above override it).
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
}

impl NetArgs {
    fn config(&self) -> Result<NetConfig, String> {
        let config = NetConfig {
            mode: Mode::parse(&self.mode).map_err(|e| e.to_string())?,
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            lease_ms: self.lease_ms,
            zenoh_config: self.zenoh_config.clone(),
        };
        config.validate().map_err(|e| e.to_string())?;
        Ok(config)
    }
}

fn parse_pose(s: &str) -> Result<MonitorPose, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [x, y, yaw] = parts.as_slice() else { return Err(format!("expected x,y,yaw, got {s:?}")) };
    let num = |v: &str| {
        v.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("{v:?} is not a finite number"))
    };
    let (x, y, yaw) = (num(x)?, num(y)?, num(yaw)?);
    if x.abs() > 10_000.0 || y.abs() > 10_000.0 {
        return Err(format!("position ({x}, {y}) is outside the world"));
    }
    Ok(MonitorPose::new(x, y, yaw.to_radians()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Snapshot { seed, area, pose, uav_slot, warmup_steps, image, out } => {
            snapshot(seed, area, pose, uav_slot, warmup_steps, image.spec(), &out)
        }
        Command::Serve {
            run,
            seed,
            area,
            image,
            step_timeout_ms,
            expect_uavs,
            start_timeout_ms,
            max_steps,
            no_truth,
            net,
            summary,
        } => serve_command(
            run,
            seed,
            area,
            image.spec(),
            step_timeout_ms,
            expect_uavs,
            start_timeout_ms,
            max_steps,
            !no_truth,
            WorldSection::default(),
            net,
            summary,
        ),
        Command::Run { config, router, summary } => run_command(&config, router, summary),
        Command::Dataset { seed, frames, image, out } => dataset(seed, frames, image.spec(), &out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim-server: {e}");
            ExitCode::FAILURE
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn serve_command(
    run: String,
    seed: u64,
    area: u8,
    spec: CameraSpec,
    step_timeout_ms: u64,
    expect_uavs: usize,
    start_timeout_ms: u64,
    max_steps: Option<u64>,
    publish_truth: bool,
    world: WorldSection,
    net: NetArgs,
    summary_path: Option<PathBuf>,
) -> Result<(), String> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    spec.validate().map_err(|e| e.to_string())?;
    let run = RunName::new(&run).map_err(|e| e.to_string())?;
    let zenoh_config = net.config()?.zenoh().map_err(|e| e.to_string())?;
    let config = ServerConfig {
        run,
        seed,
        area: area as usize - 1,
        camera: spec,
        step_timeout: Duration::from_millis(step_timeout_ms),
        expect_uavs,
        start_timeout: Duration::from_millis(start_timeout_ms),
        max_steps,
        publish_truth,
        world,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| e.to_string())?;
    let summary = runtime.block_on(async {
        let session = zenoh::open(zenoh_config).await.map_err(|e| format!("cannot open the Zenoh session: {e}"))?;
        let stop = convcao_proto::net::shutdown_signal();
        let summary = serve(&session, config, stop).await.map_err(|e| format!("zenoh: {e}"))?;
        let _ = session.close().await;
        Ok::<_, String>(summary)
    })?;
    let json = serde_json::to_string_pretty(&summary).expect("json");
    println!("{json}");
    if let Some(path) = summary_path {
        std::fs::write(&path, &json).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}

/// The sim-server's view of the run's file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(default)]
struct SimFile {
    #[serde(flatten)]
    common: convcao_proto::config::Common,
    camera: CameraSpec,
    sim: WorldSection,
}

fn run_command(path: &std::path::Path, router: Option<String>, summary: Option<PathBuf>) -> Result<(), String> {
    let mut file: SimFile = convcao_proto::config::load(path).map_err(|e| e.to_string())?;
    if let Some(r) = router {
        file.common.zenoh.router = r;
    }
    file.common.validate().map_err(|e| e.to_string())?;
    let spec = file.camera;
    spec.validate().map_err(|e| e.to_string())?;
    let (run, t) = (&file.common.run, file.common.timeouts);
    let net = NetConfig::client_of(&file.common.zenoh);
    let net = NetArgs {
        mode: "client".into(),
        listen: net.listen,
        connect: net.connect,
        lease_ms: net.lease_ms,
        zenoh_config: net.zenoh_config,
    };
    serve_command(
        run.name.clone(),
        run.seed,
        run.area,
        spec,
        t.commands_ms,
        run.uavs as usize,
        t.start_ms,
        Some(run.steps),
        false,
        file.sim,
        net,
        summary,
    )
}

fn dataset(seed: u64, frames: u32, spec: CameraSpec, out: &std::path::Path) -> Result<(), String> {
    spec.validate().map_err(|e| e.to_string())?;
    let started = std::time::Instant::now();
    let labels = convcao_sim::dataset::export(seed, frames, spec, out, |done, total| {
        if done == total || done % (total / 20).max(1) == 0 {
            let rate = done as f64 / started.elapsed().as_secs_f64().max(1e-9);
            eprint!("\r[{:<20}] {done}/{total} frames, {rate:.1}/s ", "#".repeat((20 * done / total) as usize));
        }
    })
    .map_err(|e| format!("cannot write the dataset into {}: {e}", out.display()))?;
    eprintln!();
    println!("wrote {frames} frames with {labels} labels into {}", out.display());
    Ok(())
}

fn snapshot(
    seed: u64,
    area: u8,
    pose: MonitorPose,
    slot: u32,
    warmup: u32,
    spec: CameraSpec,
    out: &std::path::Path,
) -> Result<(), String> {
    spec.validate().map_err(|e| e.to_string())?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut world = World::new(seed, spec);
    let area_shape = &world.city.areas[area as usize - 1];
    if !area_shape.contains_with_margin(pose.x, pose.y, 0.0) {
        eprintln!("sim-server: note: pose ({:.1}, {:.1}) lies outside area #{area}", pose.x, pose.y);
    }
    world.spawn(UavId(0), slot, pose);
    for _ in 0..warmup {
        world.advance();
    }
    let uav = world.uavs[&UavId(0)];
    let camera = world.camera_of(&uav);
    let objects = world.traffic.objects();
    let frame = world.render(&camera, &objects);
    let io = |r: std::io::Result<()>, what: &str| r.map_err(|e| format!("cannot write {what}: {e}"));
    io(
        image_io::write_png(
            &out.join("rgb.png"),
            frame.width,
            frame.height,
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            &frame.rgb,
        ),
        "rgb.png",
    )?;
    io(image_io::write_pfm(&out.join("depth.pfm"), frame.width, frame.height, &frame.depth), "depth.pfm")?;
    io(
        image_io::depth_picture(frame.width, frame.height, &frame.depth, 8.0, 200.0).save_png(&out.join("depth.png")),
        "depth.png",
    )?;
    let seen = truth::in_view(&camera, &frame, &objects);
    let mut boxes = Canvas { width: frame.width, height: frame.height, rgb: frame.rgb.clone() };
    for o in seen.iter().filter(|o| o.visible_px > 0) {
        let [u0, v0, u1, v1] = o.bbox.map(|v| v as f64);
        let color = match o.class {
            "car" => [255, 230, 0],
            "truck" => [255, 80, 200],
            _ => [0, 230, 255],
        };
        boxes.polygon(&[(u0, v0), (u1 - 1.0, v0), (u1 - 1.0, v1 - 1.0), (u0, v1 - 1.0)], color, 1);
    }
    io(boxes.save_png(&out.join("truth_boxes.png")), "truth_boxes.png")?;
    let json = serde_json::json!({
        "seed": seed, "area": area, "step": world.step,
        "camera": { "position": [camera.position.x, camera.position.y, camera.position.z], "yaw_deg": camera.yaw.to_degrees(),
                    "pitch_deg": -spec.pitch_down_deg, "intrinsics": { "width": camera.k.width, "height": camera.k.height,
                    "fx": camera.k.fx, "fy": camera.k.fy, "cx": camera.k.cx, "cy": camera.k.cy } },
        "objects": seen,
    });
    io(std::fs::write(out.join("truth.json"), serde_json::to_string_pretty(&json).expect("json")), "truth.json")?;
    let frame_map = MapFrame::city(0.75);
    let mut picture: Canvas = map::draw_city(&world.city, &frame_map);
    map::draw_objects(&mut picture, &frame_map, &objects);
    map::draw_areas(&mut picture, &frame_map, &world.city.areas);
    map::draw_uav(&mut picture, &frame_map, &camera, map::AREA_COLORS[area as usize - 1], 120.0);
    io(picture.save_png(&out.join("map.png")), "map.png")?;
    let visible = seen.iter().filter(|o| o.visible_px > 0).count();
    println!(
        "wrote {}: {}x{} frame, {} objects of interest in view ({} visible)",
        out.display(),
        frame.width,
        frame.height,
        seen.len(),
        visible
    );
    Ok(())
}
