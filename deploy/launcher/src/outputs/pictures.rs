//! The run's pictures: J(k) as a line chart, the UAVs' trajectories over the bird's-eye map with the area, and
//! each UAV's final camera view with its detections.

use convcao_agent::detect::BoxDetection;
use convcao_coordinator::runlog::StepRecord;
use convcao_plot::RGBColor;
use convcao_plot::chart::{Axis, LineChart, Mark, Series};
use convcao_plot::figure::{Image, PlotResult, render};
use convcao_plot::map::{Frame, MapChart, Track};
use convcao_plot::overlay::LabelledBox;
use convcao_plot::palette::{class_color, rgb, uav_color};
use convcao_proto::{MonitorPose, OperationalArea, UavId};
use convcao_sim_server::camera::{Camera, CameraSpec};
use convcao_sim_server::city::City;
use convcao_sim_server::map::{self, MapFrame};
use std::collections::BTreeMap;

/// How far the final camera footprints are drawn: the range within which the detector is reliable.
const FOOTPRINT_RANGE_M: f64 = 40.0;

/// The steps of the moving mean drawn over J(k).
pub const MEAN_STEPS: usize = 10;

/// J(k) over the run (thin), its 10-step moving mean (thick), and vertical marks where members joined (green)
/// or left (red): the chart of `j.png` and of `report.html`.
pub fn j_chart(rows: &[StepRecord]) -> LineChart {
    let last = rows.last().map_or(1, |r| r.step.max(1)) as f64;
    let j: Vec<(f64, f64)> = rows.iter().map(|r| (r.step as f64, r.j)).collect();
    let mean: Vec<(f64, f64)> = (0..rows.len())
        .map(|i| {
            let window = &rows[i.saturating_sub(MEAN_STEPS - 1)..=i];
            (rows[i].step as f64, window.iter().map(|r| r.j).sum::<f64>() / window.len() as f64)
        })
        .collect();
    let mut chart = LineChart::new(
        "J(k), the swarm's unique-object score, step by step",
        Axis::new("step k", (0.0, last)),
        Axis::from_zero("J (unique-object score)", rows.iter().map(|r| r.j)),
    )
    .series(Series::line("J(k)", RGBColor(150, 180, 235), j).width(1))
    .series(Series::line(format!("{MEAN_STEPS}-step mean"), RGBColor(20, 60, 170), mean).width(3));
    for r in rows.iter().filter(|r| !r.joined.is_empty() || !r.left.is_empty()).skip(1) {
        let (color, label) = if r.left.is_empty() {
            (RGBColor(90, 180, 90), "a member joined")
        } else {
            (RGBColor(220, 90, 90), "a member left")
        };
        chart.marks.push(Mark { x: r.step as f64, color, label: label.into() });
    }
    chart
}

/// `j.png`.
pub fn j_picture(rows: &[StepRecord]) -> PlotResult<Image> {
    render(900, 440, |area| j_chart(rows).draw(area))
}

/// The city from above for a picture's `frame`, with `areas[i]` outlined in area i's colour.
pub fn city_background(city: &City, areas: &[OperationalArea], frame: Frame) -> Vec<u8> {
    let frame = MapFrame { min: frame.min, m_per_px: frame.m_per_px, width: frame.width, height: frame.height };
    let mut c = map::draw_city(city, &frame);
    map::draw_areas(&mut c, &frame, areas);
    c.rgb
}

/// The area's neighbourhood from above, each UAV's path in its colour (start ○, the final camera footprint out
/// to 40 m at the end).
pub fn trajectories(
    city: &City,
    area: &OperationalArea,
    area_index: usize,
    tracks: &BTreeMap<UavId, Vec<MonitorPose>>,
    finals: &BTreeMap<UavId, Camera>,
) -> PlotResult<Image> {
    let (lo, hi) = area.bounding_box();
    let margin = 25.0;
    let title = format!("Where the UAVs flew over area #{}: start ○, last camera footprint", area_index + 1);
    let mut chart = MapChart::new(title, ((lo[0] - margin, hi[0] + margin), (lo[1] - margin, hi[1] + margin)));
    chart.tracks = tracks
        .iter()
        .map(|(uav, track)| Track {
            label: format!("UAV {}", uav.0),
            color: rgb(uav_color(*uav)),
            points: track.iter().map(|p| (p.x, p.y)).collect(),
        })
        .collect();
    let mut areas = vec![OperationalArea::Circle { center: [1e9, 1e9], radius: 1.0 }; 3];
    areas[area_index] = area.clone();
    render(900, 860, |a| {
        chart.draw(a, |f| {
            let rgb = city_background(city, &areas, f);
            let frame = MapFrame { min: f.min, m_per_px: f.m_per_px, width: f.width, height: f.height };
            let mut canvas = convcao_sim_server::image_io::Canvas { width: f.width, height: f.height, rgb };
            for (uav, camera) in finals {
                map::draw_uav(&mut canvas, &frame, camera, uav_color(*uav), FOOTPRINT_RANGE_M);
            }
            canvas.rgb
        })
    })
}

/// The camera a UAV had at `pose`, for its footprint on the map.
pub fn camera_at(spec: CameraSpec, pose: MonitorPose, altitude: f64) -> Camera {
    Camera::new(spec, convcao_proto::Point3::new(pose.x, pose.y, altitude), pose.yaw)
}

/// The detector's boxes as the overlay draws them: in the class's colour, labelled with class and confidence.
pub fn labelled(boxes: &[BoxDetection]) -> Vec<LabelledBox> {
    boxes
        .iter()
        .map(|b| LabelledBox {
            bbox: b.bbox,
            color: class_color(b.class),
            label: format!("{} {:.2}", b.class.name().unwrap_or("object"), b.confidence),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_coordinator::runlog::UavRecord;

    fn record(step: u64, j: f64, joined: &[u32]) -> StepRecord {
        StepRecord {
            run_id: "t".into(),
            step,
            j,
            unique_objects: 0,
            detections: 0,
            members: vec![UavId(0)],
            joined: joined.iter().map(|&i| UavId(i)).collect(),
            left: vec![],
            missing: vec![],
            uavs: Vec::<UavRecord>::new(),
            wait_ms: 0.0,
            compute_ms: 0.0,
            rejected: Default::default(),
            flagged: Vec::new(),
            resumed: false,
            sim_restarted: false,
            timeline: None,
        }
    }

    #[test]
    fn the_j_chart_holds_every_j_its_moving_mean_and_the_later_joins() {
        let rows: Vec<StepRecord> = (0..30)
            .map(|k| {
                record(
                    k,
                    k as f64,
                    if k == 0 {
                        &[0]
                    } else if k == 20 {
                        &[1]
                    } else {
                        &[]
                    },
                )
            })
            .collect();
        let chart = j_chart(&rows);
        assert_eq!(chart.series[0].points[29], (29.0, 29.0));
        // The mean of J over steps 20..=29.
        assert_eq!(chart.series[1].points[29], (29.0, 24.5));
        assert_eq!(chart.series[1].points[3], (3.0, 1.5), "fewer than ten steps: the mean so far");
        assert_eq!(chart.marks.len(), 1, "the start is no join");
        assert_eq!(chart.marks[0].x, 20.0);
        let image = j_picture(&rows).unwrap();
        assert_eq!((image.width, image.height), (900, 440));
    }
}
