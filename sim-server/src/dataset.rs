//! Detector training data: frames from poses sampled as the swarm would fly them, with labels in the YOLO
//! text format (one `class cx cy w h` line per object, normalised to the image).

use crate::camera::{Camera, CameraSpec};
use crate::image_io;
use crate::render::Frame;
use crate::traffic::Object;
use crate::truth::{self, ObjectInView};
use crate::world::World;
use convcao_proto::{ClassId, MonitorPose, OperationalArea, UavId};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::Path;

/// Which objects get a label.
#[derive(Debug, Clone, Copy)]
pub struct LabelRule {
    /// Least visible fraction of the object.
    pub min_visible_fraction: f64,
    /// Least visible pixels.
    pub min_visible_px: usize,
}

impl Default for LabelRule {
    fn default() -> Self {
        Self { min_visible_fraction: 0.3, min_visible_px: 12 }
    }
}

impl LabelRule {
    /// Whether `object` is visible enough to be labelled.
    pub fn labels(&self, object: &ObjectInView) -> bool {
        object.visible_fraction >= self.min_visible_fraction && object.visible_px >= self.min_visible_px
    }
}

/// The YOLO label lines of one frame.
pub fn yolo_labels(objects: &[ObjectInView], width: u32, height: u32, rule: &LabelRule) -> String {
    let mut out = String::new();
    for o in objects.iter().filter(|o| rule.labels(o)) {
        let Some(class) = ClassId::OF_INTEREST.iter().position(|c| *c == o.class_id) else { continue };
        let [u0, v0, u1, v1] = o.bbox;
        let (w, h) = (width as f64, height as f64);
        let _ = writeln!(
            out,
            "{class} {:.6} {:.6} {:.6} {:.6}",
            (u0 + u1) as f64 / 2.0 / w,
            (v0 + v1) as f64 / 2.0 / h,
            (u1 - u0) as f64 / w,
            (v1 - v0) as f64 / h
        );
    }
    out
}

/// A pose inside `area` (1 m from its edge), uniform over the area, with a uniform yaw.
pub fn sample_pose(rng: &mut ChaCha8Rng, area: &OperationalArea) -> MonitorPose {
    let (lo, hi) = area.bounding_box();
    loop {
        let (x, y) = (rng.random_range(lo[0]..hi[0]), rng.random_range(lo[1]..hi[1]));
        if area.contains_with_margin(x, y, 1.0) {
            return MonitorPose::new(x, y, rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
        }
    }
}

/// One view of a sampled frame: the camera, the objects of interest as they stand, and the rendering.
pub struct SampledView {
    pub camera: Camera,
    pub objects: Vec<Object>,
    pub frame: Frame,
}

/// Advances the world one step, then renders it from a new pose: uniform over one of the three areas, at a
/// random flight slot, any yaw (UAV 0 is moved there).
pub fn next_view(world: &mut World, rng: &mut ChaCha8Rng) -> SampledView {
    world.advance();
    let area = world.city.areas[rng.random_range(0..world.city.areas.len())].clone();
    let pose = sample_pose(rng, &area);
    world.despawn(UavId(0));
    world.spawn(UavId(0), rng.random_range(0..8), pose);
    let camera = world.camera_of(&world.uavs[&UavId(0)]);
    let objects = world.traffic.objects();
    let frame = world.render(&camera, &objects);
    SampledView { camera, objects, frame }
}

/// Writes `frames` frames to `out/images/NNNNNN.png`, `out/labels/NNNNNN.txt` (and the depth as
/// `out/depth/NNNNNN.pfm`), plus `out/classes.txt`. Calls `progress(done, total)` after every frame.
pub fn export(
    seed: u64,
    frames: u32,
    spec: CameraSpec,
    out: &Path,
    mut progress: impl FnMut(u32, u32),
) -> std::io::Result<usize> {
    for sub in ["images", "labels", "depth"] {
        std::fs::create_dir_all(out.join(sub))?;
    }
    let names: Vec<&str> = ClassId::OF_INTEREST.iter().filter_map(|c| c.name()).collect();
    std::fs::write(out.join("classes.txt"), names.join("\n") + "\n")?;
    let mut world = World::new(seed, spec);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xDA7A);
    let rule = LabelRule::default();
    let mut labels = 0;
    for i in 0..frames {
        // Traffic moves on between frames; each frame a new pose.
        let SampledView { camera, objects, frame } = next_view(&mut world, &mut rng);
        let name = format!("{i:06}");
        image_io::write_png(
            &out.join("images").join(format!("{name}.png")),
            frame.width,
            frame.height,
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            &frame.rgb,
        )?;
        image_io::write_pfm(&out.join("depth").join(format!("{name}.pfm")), frame.width, frame.height, &frame.depth)?;
        let text = yolo_labels(&truth::in_view(&camera, &frame, &objects), frame.width, frame.height, &rule);
        labels += text.lines().count();
        std::fs::write(out.join("labels").join(format!("{name}.txt")), text)?;
        progress(i + 1, frames);
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_writes_images_and_labels_deterministically() {
        let dir = std::env::temp_dir().join(format!("convcao-dataset-{}", std::process::id()));
        let spec = CameraSpec { width: 96, height: 72, ..Default::default() };
        let labels = export(1, 4, spec, &dir, |_, _| ()).unwrap();
        assert!(labels > 0, "four frames over the city hold some objects");
        let first = std::fs::read(dir.join("images/000000.png")).unwrap();
        let again_dir = dir.with_extension("again");
        export(1, 1, spec, &again_dir, |_, _| ()).unwrap();
        assert_eq!(first, std::fs::read(again_dir.join("images/000000.png")).unwrap());
        for line in std::fs::read_to_string(dir.join("labels/000000.txt")).unwrap().lines() {
            let v: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 5);
            assert!(v[0] < 3.0 && v[1..].iter().all(|x| (0.0..=1.0).contains(x)));
        }
        std::fs::remove_dir_all(&dir).ok();
        std::fs::remove_dir_all(&again_dir).ok();
    }
}
