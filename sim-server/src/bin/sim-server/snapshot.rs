//! `sim-server snapshot`: one UAV view rendered and written as pictures, depth and ground truth.

use crate::ImageArgs;
use anyhow::Context;
use convcao_proto::{MonitorPose, UavId};
use convcao_sim_server::image_io::{self, Canvas};
use convcao_sim_server::map::{self, MapFrame};
use convcao_sim_server::truth;
use convcao_sim_server::world::World;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct SnapshotArgs {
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

pub fn run(args: &SnapshotArgs) -> anyhow::Result<()> {
    let spec = args.image.spec()?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut world = World::new(args.seed, spec);
    let area_shape = &world.city.areas[args.area as usize - 1];
    if !area_shape.contains_with_margin(args.pose.x, args.pose.y, 0.0) {
        eprintln!("sim-server: note: pose ({:.1}, {:.1}) lies outside area #{}", args.pose.x, args.pose.y, args.area);
    }
    world.spawn(UavId(0), args.uav_slot, args.pose);
    for _ in 0..args.warmup_steps {
        world.advance();
    }
    let uav = world.uavs[&UavId(0)];
    let camera = world.camera_of(&uav);
    let objects = world.traffic.objects();
    let frame = world.render(&camera, &objects);
    let written = |r: std::io::Result<()>, name: &str| r.with_context(|| format!("cannot write {name}"));
    written(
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
    written(image_io::write_pfm(&out.join("depth.pfm"), frame.width, frame.height, &frame.depth), "depth.pfm")?;
    written(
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
    written(boxes.save_png(&out.join("truth_boxes.png")), "truth_boxes.png")?;
    let json = serde_json::json!({
        "seed": args.seed, "area": args.area, "step": world.step,
        "camera": { "position": [camera.position.x, camera.position.y, camera.position.z], "yaw_deg": camera.yaw.to_degrees(),
                    "pitch_deg": -spec.pitch_down_deg, "intrinsics": { "width": camera.k.width, "height": camera.k.height,
                    "fx": camera.k.fx, "fy": camera.k.fy, "cx": camera.k.cx, "cy": camera.k.cy } },
        "objects": seen,
    });
    written(std::fs::write(out.join("truth.json"), serde_json::to_string_pretty(&json)?), "truth.json")?;
    write_map(&world, &camera, &objects, args.area, out)?;
    let visible = seen.iter().filter(|o| o.visible_px > 0).count();
    println!(
        "wrote {}: {}x{} frame, {} objects of interest in view ({visible} visible)",
        out.display(),
        frame.width,
        frame.height,
        seen.len(),
    );
    Ok(())
}

/// The city from above with the three areas, the objects and the camera's footprint.
fn write_map(
    world: &World,
    camera: &convcao_sim_server::camera::Camera,
    objects: &[convcao_sim_server::traffic::Object],
    area: u8,
    out: &Path,
) -> anyhow::Result<()> {
    let frame_map = MapFrame::city(0.75);
    let mut picture: Canvas = map::draw_city(&world.city, &frame_map);
    map::draw_objects(&mut picture, &frame_map, objects);
    map::draw_areas(&mut picture, &frame_map, &world.city.areas);
    map::draw_uav(&mut picture, &frame_map, camera, map::AREA_COLORS[area as usize - 1], 120.0);
    picture.save_png(&out.join("map.png")).context("cannot write map.png")
}
