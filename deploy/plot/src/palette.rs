//! The colours every picture and the viewer share: one per UAV, one per class.

use convcao_proto::{ClassId, UavId};

/// A colour per UAV, cycling.
pub fn uav_color(uav: UavId) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [255, 225, 25],
    ];
    PALETTE[uav.0 as usize % PALETTE.len()]
}

/// A colour per class of interest.
pub fn class_color(class: ClassId) -> [u8; 3] {
    match class {
        ClassId::CAR => [255, 60, 40],
        ClassId::TRUCK => [255, 200, 0],
        ClassId::PERSON => [40, 220, 255],
        _ => [255, 255, 255],
    }
}

/// A colour of this palette as plotters takes it.
pub fn rgb([r, g, b]: [u8; 3]) -> plotters::style::RGBColor {
    plotters::style::RGBColor(r, g, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uavs_cycle_through_eight_distinct_colours_and_classes_have_their_own() {
        let first: Vec<[u8; 3]> = (0..8).map(|i| uav_color(UavId(i))).collect();
        let mut distinct = first.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 8);
        assert_eq!(uav_color(UavId(8)), first[0]);
        assert_ne!(class_color(ClassId::CAR), class_color(ClassId::PERSON));
        assert_eq!(rgb([1, 2, 3]), plotters::style::RGBColor(1, 2, 3));
    }
}
