//! Ground truth, for training and evaluation only — never for agents or the coordinator: every object of
//! interest in a frame with its class, world position, 2-D box and visible fraction, and every object inside
//! each operational area.

use crate::camera::Camera;
use crate::objects::centre_of;
use crate::render::{self, Frame};
use crate::solid::Solid;
use crate::traffic::Object;
use convcao_proto::messages::{GroundTruth, TruthObject};
use convcao_proto::{ClassId, OperationalArea, Point3};
use serde::Serialize;
use std::collections::HashMap;

/// One object of interest as a frame shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectInView {
    pub id: u32,
    pub class: &'static str,
    #[serde(skip)]
    pub class_id: ClassId,
    pub position: [f64; 3],
    /// Amodal box (what the object would cover unoccluded), clipped to the image: [u0, v0, u1, v1), pixels.
    pub bbox: [u32; 4],
    pub visible_px: usize,
    pub amodal_px: usize,
    /// visible_px / amodal_px: 1 fully visible, 0 fully occluded.
    pub visible_fraction: f64,
    /// Range from the camera to the object's centre, metres.
    pub range_m: f64,
}

/// The objects of interest in `frame`, taken from `camera`, most visible first.
pub fn in_view(camera: &Camera, frame: &Frame, objects: &[Object]) -> Vec<ObjectInView> {
    let mut visible: HashMap<u32, usize> = HashMap::new();
    for &id in frame.ids.iter().filter(|id| **id != 0) {
        *visible.entry(id).or_default() += 1;
    }
    let mut out: Vec<ObjectInView> = objects
        .iter()
        .filter_map(|o| {
            let solids: Vec<&Solid> = o.solids.iter().collect();
            let centre = centre_of(&o.solids);
            let c = camera.to_camera(&centre);
            if c[2] <= 0.0 || c[2] > render::MAX_RANGE_M {
                return None;
            }
            let (amodal, bbox) = render::coverage(camera, &solids);
            let bbox = bbox?;
            let seen = visible.get(&o.id).copied().unwrap_or(0);
            Some(ObjectInView {
                id: o.id,
                class: o.class.name().unwrap_or("other"),
                class_id: o.class,
                position: [centre.x, centre.y, centre.z],
                bbox,
                visible_px: seen,
                amodal_px: amodal,
                visible_fraction: seen as f64 / amodal.max(1) as f64,
                range_m: centre.distance(&camera.position),
            })
        })
        .collect();
    out.sort_by(|a, b| b.visible_px.cmp(&a.visible_px).then(a.id.cmp(&b.id)));
    out
}

/// Every object of interest with the operational areas it lies in.
pub fn in_areas(step: u64, objects: &[Object], areas: &[OperationalArea]) -> GroundTruth {
    GroundTruth {
        step,
        objects: objects
            .iter()
            .map(|o| {
                let p: Point3 = centre_of(&o.solids);
                let areas = areas
                    .iter()
                    .enumerate()
                    .fold(0u8, |m, (i, a)| if a.contains_with_margin(p.x, p.y, 0.0) { m | 1 << i } else { m });
                TruthObject { id: o.id as u64, class: o.class, position: p, areas }
            })
            .collect(),
    }
}
