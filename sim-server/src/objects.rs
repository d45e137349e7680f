//! Objects of interest: vehicles and pedestrians, each one or more solids sharing an object id.

use crate::solid::{Material, Solid};
use convcao_proto::{ClassId, Point3};
use rand::{Rng, RngExt};

/// The kinds of vehicle, with their body dimensions (length, width, height), metres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleKind {
    Car,
    Van,
    Truck,
    Bus,
}

impl VehicleKind {
    pub fn size(self) -> [f64; 3] {
        match self {
            VehicleKind::Car => [4.5, 1.8, 1.45],
            VehicleKind::Van => [5.2, 2.0, 2.1],
            VehicleKind::Truck => [8.5, 2.5, 3.2],
            VehicleKind::Bus => [12.0, 2.55, 3.1],
        }
    }

    /// The detector's class: cars and vans are cars; trucks and buses are one class.
    pub fn class(self) -> ClassId {
        match self {
            VehicleKind::Car | VehicleKind::Van => ClassId::CAR,
            VehicleKind::Truck | VehicleKind::Bus => ClassId::TRUCK,
        }
    }

    pub fn random(rng: &mut impl Rng, heavy_share: f64) -> Self {
        let r: f64 = rng.random();
        if r < heavy_share * 0.6 {
            VehicleKind::Truck
        } else if r < heavy_share {
            VehicleKind::Bus
        } else if r < heavy_share + 0.15 {
            VehicleKind::Van
        } else {
            VehicleKind::Car
        }
    }
}

const PAINTS: [[u8; 3]; 10] = [
    [200, 30, 35],
    [230, 230, 230],
    [25, 25, 30],
    [40, 70, 160],
    [150, 150, 155],
    [230, 190, 40],
    [30, 110, 60],
    [110, 20, 30],
    [240, 120, 30],
    [90, 160, 200],
];

pub fn random_paint(rng: &mut impl Rng) -> [u8; 3] {
    PAINTS[rng.random_range(0..PAINTS.len())]
}

/// The solids of a vehicle at (x, y) heading `yaw`: the body and a glass cabin (cars, vans) or a cab (trucks).
pub fn vehicle_solids(kind: VehicleKind, x: f64, y: f64, yaw: f64, paint: [u8; 3], object: u32) -> Vec<Solid> {
    let [l, w, h] = kind.size();
    let (s, c) = yaw.sin_cos();
    let at = |along: f64, z: f64| Point3::new(x + c * along, y + s * along, z);
    let part = |center: Point3, half: [f64; 3], color, material| Solid { center, half, yaw, color, material, object };
    match kind {
        VehicleKind::Car | VehicleKind::Van => {
            let body_h = h * 0.55;
            vec![
                part(at(0.0, body_h / 2.0 + 0.15), [l / 2.0, w / 2.0, body_h / 2.0], paint, Material::Paint),
                part(
                    at(-l * 0.05, body_h + 0.15 + (h - body_h - 0.15) / 2.0),
                    [l * 0.3, w * 0.45, (h - body_h - 0.15) / 2.0],
                    [55, 65, 80],
                    Material::Glass,
                ),
            ]
        }
        VehicleKind::Truck => vec![
            part(at(-l * 0.12, h / 2.0 + 0.3), [l * 0.38, w / 2.0, h / 2.0], [220, 220, 215], Material::Paint),
            part(at(l * 0.38, (h * 0.75) / 2.0 + 0.3), [l * 0.12, w / 2.0, h * 0.75 / 2.0], paint, Material::Paint),
        ],
        VehicleKind::Bus => vec![
            part(at(0.0, h / 2.0 + 0.3), [l / 2.0, w / 2.0, h / 2.0], paint, Material::Paint),
            part(at(0.0, h * 0.7 + 0.3), [l / 2.0 + 0.01, w / 2.0 + 0.01, h * 0.12], [50, 60, 75], Material::Glass),
        ],
    }
}

/// The solids of a pedestrian standing at (x, y): legs and torso, and a head.
pub fn pedestrian_solids(x: f64, y: f64, yaw: f64, shirt: [u8; 3], object: u32) -> Vec<Solid> {
    let part = |z: f64, half: [f64; 3], color, material| Solid {
        center: Point3::new(x, y, z),
        half,
        yaw,
        color,
        material,
        object,
    };
    vec![
        part(0.45, [0.14, 0.2, 0.45], [40, 45, 70], Material::Cloth),
        part(1.2, [0.15, 0.24, 0.32], shirt, Material::Cloth),
        part(1.64, [0.11, 0.11, 0.12], [205, 165, 135], Material::Skin),
    ]
}

/// Centre of an object for ground truth: the centre of its solids' combined bounding box.
pub fn centre_of(solids: &[Solid]) -> Point3 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for s in solids {
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            for sz in [-1.0, 1.0] {
                let p = s.to_world([sx * s.half[0], sy * s.half[1], sz * s.half[2]]);
                lo = [lo[0].min(p.x), lo[1].min(p.y), lo[2].min(p.z)];
                hi = [hi[0].max(p.x), hi[1].max(p.y), hi[2].max(p.z)];
            }
        }
    }
    Point3::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0)
}
