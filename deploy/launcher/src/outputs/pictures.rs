//! The run's pictures: J(k) as a line chart, the UAVs' trajectories over the bird's-eye map with the area, and
//! each UAV's final camera view with its detections.

use convcao_coordinator::runlog::StepRecord;
use convcao_plot::palette::uav_color;
use convcao_proto::{MonitorPose, OperationalArea, UavId};
use convcao_sim_server::camera::{Camera, CameraSpec};
use convcao_sim_server::city::City;
use convcao_sim_server::font::text_width;
use convcao_sim_server::image_io::Canvas;
use convcao_sim_server::map::{self, MapFrame};
use std::collections::BTreeMap;

/// How far the final camera footprints are drawn: the range within which the detector is reliable.
const FOOTPRINT_RANGE_M: f64 = 40.0;

/// J(k) over the run (thin), its 10-step moving mean (thick), and vertical marks where members joined (green)
/// or left (red).
pub fn j_chart(rows: &[StepRecord]) -> Canvas {
    let (w, h, left, right, top, bottom) = (900u32, 420u32, 70.0, 20.0, 40.0, 50.0);
    let mut c = Canvas::new(w, h, [255, 255, 255]);
    let (pw, ph) = (w as f64 - left - right, h as f64 - top - bottom);
    let max_step = rows.last().map_or(1, |r| (r.step + 1).max(1)) as f64;
    let max_j = rows.iter().map(|r| r.j).fold(0.0f64, f64::max).max(1e-9) * 1.1;
    let at = |step: f64, j: f64| (left + pw * step / max_step, top + ph * (1.0 - j / max_j));
    // Grid and axes.
    for i in 0..=5 {
        let j = max_j * i as f64 / 5.0;
        let (_, y) = at(0.0, j);
        c.line((left, y), (left + pw, y), [225, 225, 225], 1);
        let label = format!("{j:.1}");
        c.text(left as i64 - 8 - text_width(&label, 2) as i64, y as i64 - 5, &label, [60, 60, 60], 2);
    }
    for i in 0..=5 {
        let s = max_step * i as f64 / 5.0;
        let (x, _) = at(s, 0.0);
        let label = format!("{}", s.round() as u64);
        c.text(x as i64 - text_width(&label, 2) as i64 / 2, (top + ph) as i64 + 8, &label, [60, 60, 60], 2);
    }
    c.line((left, top), (left, top + ph), [0, 0, 0], 2);
    c.line((left, top + ph), (left + pw, top + ph), [0, 0, 0], 2);
    for r in rows.iter().filter(|r| !r.joined.is_empty() || !r.left.is_empty()).skip(1) {
        let (x, _) = at(r.step as f64, 0.0);
        let color = if r.left.is_empty() { [120, 200, 120] } else { [230, 120, 120] };
        c.line((x, top), (x, top + ph), color, 1);
    }
    for pair in rows.windows(2) {
        c.line(at(pair[0].step as f64, pair[0].j), at(pair[1].step as f64, pair[1].j), [150, 180, 235], 1);
    }
    let smooth: Vec<(f64, f64)> = (0..rows.len())
        .map(|i| {
            let window = &rows[i.saturating_sub(9)..=i];
            (rows[i].step as f64, window.iter().map(|r| r.j).sum::<f64>() / window.len() as f64)
        })
        .collect();
    for pair in smooth.windows(2) {
        c.line(at(pair[0].0, pair[0].1), at(pair[1].0, pair[1].1), [20, 60, 170], 3);
    }
    let legend = "THIN: J(K)   THICK: 10-STEP MEAN";
    c.text((left + pw) as i64 - text_width(legend, 2) as i64, 12, legend, [20, 60, 170], 2);
    c.text(left as i64, 12, "J(K): UNIQUE-OBJECT SCORE PER STEP", [0, 0, 0], 2);
    let x_label = "STEP K";
    c.text((left + pw) as i64 - text_width(x_label, 2) as i64, h as i64 - 18, x_label, [0, 0, 0], 2);
    c
}

/// The area's neighbourhood from above, each UAV's path in its colour (start ○, end ● with the final camera
/// footprint out to 40 m).
pub fn trajectories(
    city: &City,
    area: &OperationalArea,
    area_index: usize,
    tracks: &BTreeMap<UavId, Vec<MonitorPose>>,
    finals: &BTreeMap<UavId, Camera>,
) -> Canvas {
    let (lo, hi) = area.bounding_box();
    let margin = 25.0;
    let m_per_px = ((hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * margin) / 800.0;
    let frame = MapFrame {
        min: [lo[0] - margin, lo[1] - margin],
        m_per_px,
        width: ((hi[0] - lo[0] + 2.0 * margin) / m_per_px).ceil() as u32,
        height: ((hi[1] - lo[1] + 2.0 * margin) / m_per_px).ceil() as u32,
    };
    let mut c = map::draw_city(city, &frame);
    let mut areas = vec![OperationalArea::Circle { center: [1e9, 1e9], radius: 1.0 }; 3];
    areas[area_index] = area.clone();
    map::draw_areas(&mut c, &frame, &areas);
    for (uav, camera) in finals {
        map::draw_uav(&mut c, &frame, camera, uav_color(*uav), FOOTPRINT_RANGE_M);
    }
    for (uav, track) in tracks {
        let color = uav_color(*uav);
        let pts: Vec<(f64, f64)> = track.iter().map(|p| frame.to_px(p.x, p.y)).collect();
        for pair in pts.windows(2) {
            c.line(pair[0], pair[1], color, 2);
        }
        if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
            c.disc(*first, 5.0, [255, 255, 255]);
            c.disc(*first, 3.5, color);
            c.label(last.0 as i64 + 7, last.1 as i64 - 7, &format!("UAV {}", uav.0), [0, 0, 0], color, 2);
        }
    }
    c
}

/// The camera a UAV had at `pose`, for its footprint on the map.
pub fn camera_at(spec: CameraSpec, pose: MonitorPose, altitude: f64) -> Camera {
    Camera::new(spec, convcao_proto::Point3::new(pose.x, pose.y, altitude), pose.yaw)
}
