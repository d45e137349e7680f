//! What the swarm looks like in Rerun: the entity paths and how each piece of a run is drawn. Both the live
//! observer and the replay of a run directory log through these functions, so a recording reads the same
//! whichever made it.
//!
//! - `world/city/solids`, `world/city/blocks`, `world/area`: the city (static);
//! - `world/uav/<n>`: UAV n's camera pose (Transform3D), with `…/camera` its pinhole and `…/camera/rgb`,
//!   `…/camera/depth`, `…/camera/detections` its image, depth and detector boxes when a frame is shown;
//! - `world/detections/uav-<n>`: UAV n's 3-D detections of the step;
//! - `world/objects`: the step's unique objects (coloured by class, sized by confidence, labelled with the
//!   UAVs that see them);
//! - `metrics/J`, `metrics/unique_objects`, `metrics/delta/uav-<n>`, `metrics/own_score/uav-<n>`;
//! - `events`: membership changes;
//! - `truth/objects`: the simulator's objects of interest as boxes (`--truth` only).
//!
//! The timeline is `step`: the swarm's step k.

use convcao_agent::detect::BoxDetection;
use convcao_proto::messages::{CameraPose, Detection, Intrinsics, SensorFrame};
use convcao_proto::{ClassId, OperationalArea, UavId, camera};
use convcao_score::SeenObject;
use convcao_sim_server::city::City;
use rerun::RecordingStream;

/// The timeline every step's data is logged on.
pub const TIMELINE: &str = "step";

type Result = anyhow::Result<()>;

fn class_color(class: ClassId) -> rerun::Color {
    match class {
        ClassId::CAR => rerun::Color::from_rgb(30, 120, 230),
        ClassId::TRUCK => rerun::Color::from_rgb(240, 140, 20),
        ClassId::PERSON => rerun::Color::from_rgb(220, 40, 60),
        _ => rerun::Color::from_rgb(128, 128, 128),
    }
}

fn class_name(class: ClassId) -> &'static str {
    class.name().unwrap_or("object")
}

/// The UAV's colour in every picture of the project (`swarm run`'s PNGs use the same palette).
pub fn uav_color(uav: UavId) -> rerun::Color {
    let [r, g, b] = convcao_plot::palette::uav_color(uav);
    rerun::Color::from_rgb(r, g, b)
}

/// How far around the operational area the city is drawn: what the UAVs' cameras can see (the detector's range)
/// and a little more. The whole city would shrink the area to a few pixels of the 3-D view.
const CITY_MARGIN_M: f64 = 60.0;

/// The city's static solids and blocks around the area, and the area's outline.
pub fn log_city(rec: &RecordingStream, city: &City, area: &OperationalArea) -> Result {
    let (lo, hi) = area.bounding_box();
    let near = |x: f64, y: f64, reach: f64| {
        let m = CITY_MARGIN_M + reach;
        x >= lo[0] - m && x <= hi[0] + m && y >= lo[1] - m && y <= hi[1] + m
    };
    let scenery: Vec<_> = city
        .solids
        .iter()
        .filter(|s| s.object == 0 && near(s.center.x, s.center.y, s.half[0].max(s.half[1])))
        .collect();
    let solids = rerun::Boxes3D::from_centers_and_half_sizes(
        scenery.iter().map(|s| [s.center.x as f32, s.center.y as f32, s.center.z as f32]),
        scenery.iter().map(|s| [s.half[0] as f32, s.half[1] as f32, s.half[2] as f32]),
    )
    .with_rotation_axis_angles(
        scenery
            .iter()
            .map(|s| rerun::RotationAxisAngle::new([0.0, 0.0, 1.0], rerun::Angle::from_radians(s.yaw as f32))),
    )
    .with_colors(scenery.iter().map(|s| rerun::Color::from_rgb(s.color[0], s.color[1], s.color[2])))
    .with_fill_mode(rerun::FillMode::Solid);
    rec.log_static("world/city/solids", &solids)?;
    // Block interiors as flat slabs: the streets are the gaps between them.
    let blocks: Vec<_> = city
        .blocks
        .iter()
        .filter(|b| {
            let (min, max) = b.interior();
            near((min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, (max[0] - min[0]).max(max[1] - min[1]) / 2.0)
        })
        .collect();
    let blocks = rerun::Boxes3D::from_mins_and_sizes(
        blocks.iter().map(|b| {
            let (min, _) = b.interior();
            [min[0] as f32, min[1] as f32, -0.05]
        }),
        blocks.iter().map(|b| {
            let (min, max) = b.interior();
            [(max[0] - min[0]) as f32, (max[1] - min[1]) as f32, 0.05]
        }),
    )
    .with_colors([rerun::Color::from_rgb(205, 205, 200)])
    .with_fill_mode(rerun::FillMode::Solid);
    rec.log_static("world/city/blocks", &blocks)?;
    let mut strip: Vec<[f32; 3]> = outline(area).iter().map(|p| [p[0] as f32, p[1] as f32, 0.2]).collect();
    if let Some(&first) = strip.first() {
        strip.push(first);
    }
    let area_lines =
        rerun::LineStrips3D::new([strip]).with_colors([rerun::Color::from_rgb(20, 160, 60)]).with_radii([0.4]);
    rec.log_static("world/area", &area_lines)?;
    Ok(())
}

/// The area's boundary as a polygon (a circle in 96 segments).
fn outline(area: &OperationalArea) -> Vec<[f64; 2]> {
    match area {
        OperationalArea::Circle { center, radius } => (0..96)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 96.0;
                [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
            })
            .collect(),
        OperationalArea::Polygon { vertices } => vertices.clone(),
    }
}

/// UAV n's camera at this step: its pose in the world, and its pinhole.
pub fn log_camera(rec: &RecordingStream, uav: UavId, pose: &CameraPose, k: &Intrinsics) -> Result {
    let [right, down, forward] = camera::axes(pose);
    let col = |a: [f64; 3]| [a[0] as f32, a[1] as f32, a[2] as f32];
    let p = &pose.position;
    let transform = rerun::Transform3D::from_translation_mat3x3(
        [p.x as f32, p.y as f32, p.z as f32],
        rerun::Mat3x3::from([col(right), col(down), col(forward)]),
    );
    rec.log(format!("world/uav/{}", uav.0), &transform)?;
    let pinhole =
        rerun::Pinhole::from_focal_length_and_resolution([k.fx as f32, k.fy as f32], [k.width as f32, k.height as f32])
            .with_principal_point([k.cx as f32, k.cy as f32])
            .with_image_plane_distance(4.0)
            .with_color(uav_color(uav));
    rec.log(format!("world/uav/{}/camera", uav.0), &pinhole)?;
    Ok(())
}

/// A frame UAV n took: its RGB, its depth (metres along each pixel's ray) and the detector's boxes on it.
pub fn log_frame(rec: &RecordingStream, frame: &SensorFrame, boxes: &[BoxDetection]) -> Result {
    let (w, h) = (frame.intrinsics.width, frame.intrinsics.height);
    let base = format!("world/uav/{}/camera", frame.uav.0);
    rec.log(format!("{base}/rgb"), &rerun::Image::from_rgb24(frame.rgb.clone(), [w, h]))?;
    let depth: Vec<u8> = frame.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
    let depth = rerun::DepthImage::from_data_type_and_bytes(depth, [w, h], rerun::ChannelDatatype::F32).with_meter(1.0);
    rec.log(format!("{base}/depth"), &depth)?;
    let detections = rerun::Boxes2D::from_mins_and_sizes(
        boxes.iter().map(|b| [b.bbox[0], b.bbox[1]]),
        boxes.iter().map(|b| [b.bbox[2] - b.bbox[0], b.bbox[3] - b.bbox[1]]),
    )
    .with_colors(boxes.iter().map(|b| class_color(b.class)))
    .with_labels(boxes.iter().map(|b| format!("{} {:.2}", class_name(b.class), b.confidence)));
    rec.log(format!("{base}/detections"), &detections)?;
    Ok(())
}

/// An image file (a PNG a run left behind) as UAV n's view.
pub fn log_view_png(rec: &RecordingStream, uav: UavId, png: Vec<u8>) -> Result {
    rec.log(format!("world/uav/{}/camera/rgb", uav.0), &rerun::EncodedImage::from_file_contents(png))?;
    Ok(())
}

/// UAV n's 3-D detections of the step.
pub fn log_detections(rec: &RecordingStream, uav: UavId, found: &[Detection]) -> Result {
    let points = rerun::Points3D::new(found.iter().map(|d| [d.point.x as f32, d.point.y as f32, d.point.z as f32]))
        .with_colors([uav_color(uav)])
        .with_radii([0.25]);
    rec.log(format!("world/detections/uav-{}", uav.0), &points)?;
    Ok(())
}

/// The step's unique objects: class colour, size by confidence, and who sees each.
pub fn log_objects(rec: &RecordingStream, objects: &[SeenObject]) -> Result {
    let label = |o: &SeenObject| {
        let by: Vec<String> = o.seen_by.iter().map(|u| u.0.to_string()).collect();
        format!("{} {:.2} seen by {}", class_name(o.class), o.confidence, by.join(", "))
    };
    let points = rerun::Points3D::new(objects.iter().map(|o| [o.point.x as f32, o.point.y as f32, o.point.z as f32]))
        .with_colors(objects.iter().map(|o| class_color(o.class)))
        .with_radii(objects.iter().map(|o| 0.4 + 0.8 * o.confidence as f32))
        .with_labels(objects.iter().map(label))
        .with_show_labels(false);
    rec.log("world/objects", &points)?;
    Ok(())
}

/// The swarm's score of the step and each UAV's Δ_i and own score.
pub fn log_scores(rec: &RecordingStream, j: f64, unique_objects: usize, uavs: &[(UavId, Option<f64>, f64)]) -> Result {
    rec.log("metrics/J", &rerun::Scalars::single(j))?;
    rec.log("metrics/unique_objects", &rerun::Scalars::single(unique_objects as f64))?;
    for &(uav, delta, own) in uavs {
        if let Some(d) = delta {
            rec.log(format!("metrics/delta/uav-{}", uav.0), &rerun::Scalars::single(d))?;
        }
        rec.log(format!("metrics/own_score/uav-{}", uav.0), &rerun::Scalars::single(own))?;
    }
    Ok(())
}

/// The simulator's objects of interest at the step, each of its solids a box, coloured by class.
pub fn log_truth(rec: &RecordingStream, objects: &[convcao_sim_server::traffic::Object]) -> Result {
    let solids: Vec<(ClassId, &convcao_sim_server::solid::Solid)> =
        objects.iter().flat_map(|o| o.solids.iter().map(move |s| (o.class, s))).collect();
    let boxes = rerun::Boxes3D::from_centers_and_half_sizes(
        solids.iter().map(|(_, s)| [s.center.x as f32, s.center.y as f32, s.center.z as f32]),
        solids.iter().map(|(_, s)| [s.half[0] as f32, s.half[1] as f32, s.half[2] as f32]),
    )
    .with_rotation_axis_angles(
        solids
            .iter()
            .map(|(_, s)| rerun::RotationAxisAngle::new([0.0, 0.0, 1.0], rerun::Angle::from_radians(s.yaw as f32))),
    )
    .with_colors(solids.iter().map(|(class, _)| class_color(*class)));
    rec.log("truth/objects", &boxes)?;
    Ok(())
}

/// A membership change, as a line of the run's event log.
pub fn log_event(rec: &RecordingStream, text: &str) -> Result {
    rec.log("events", &rerun::TextLog::new(text.to_string()))?;
    Ok(())
}
