//! The paper's three operational areas: #1 a circle of radius 70 m around the roundabout (15 393.8 m²), #2 a
//! polygon over the office complex (37 892.3 m²), #3 a polygon over the semi-urban district (56 894.9 m²).
//! The polygons are hand-drawn shapes scaled about their reference point to the paper's surfaces exactly.

use super::OperationalArea;

/// Surfaces the paper gives for areas #1, #2, #3, m².
pub const PAPER_AREAS_M2: [f64; 3] = [15_393.8, 37_892.3, 56_894.9];

/// Areas #1, #2, #3.
pub fn paper_areas() -> [OperationalArea; 3] {
    let office = [[95.0, 90.0], [235.0, 92.0], [250.0, 170.0], [228.0, 238.0], [150.0, 250.0], [88.0, 200.0]];
    let semi_urban =
        [[-305.0, -300.0], [-170.0, -315.0], [-88.0, -240.0], [-95.0, -120.0], [-190.0, -88.0], [-300.0, -150.0]];
    [
        OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 },
        scaled(&office, [165.0, 170.0], PAPER_AREAS_M2[1]),
        scaled(&semi_urban, [-200.0, -200.0], PAPER_AREAS_M2[2]),
    ]
}

/// Area `number` (1, 2 or 3), or `None` for any other number.
pub fn paper_area(number: u8) -> Option<OperationalArea> {
    let index = usize::from(number).checked_sub(1)?;
    paper_areas().into_iter().nth(index)
}

fn scaled(vertices: &[[f64; 2]], about: [f64; 2], target_m2: f64) -> OperationalArea {
    let raw = OperationalArea::Polygon { vertices: vertices.to_vec() };
    let s = (target_m2 / raw.area_m2()).sqrt();
    OperationalArea::Polygon {
        vertices: vertices
            .iter()
            .map(|v| [about[0] + s * (v[0] - about[0]), about[1] + s * (v[1] - about[1])])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn areas_match_the_paper_within_one_percent() {
        for (area, target) in paper_areas().iter().zip(PAPER_AREAS_M2) {
            area.validate().unwrap();
            let got = area.area_m2();
            assert!((got - target).abs() / target < 0.01, "{got} m² vs {target} m²");
        }
    }

    #[test]
    fn areas_lie_over_their_districts() {
        let [one, two, three] = paper_areas();
        assert!(one.contains_with_margin(0.0, 0.0, 60.0));
        assert!(two.contains_with_margin(160.0, 160.0, 10.0));
        assert!(three.contains_with_margin(-200.0, -200.0, 10.0));
        assert!(!two.contains_with_margin(0.0, 0.0, 0.0) && !three.contains_with_margin(0.0, 0.0, 0.0));
        assert_eq!(paper_area(2).as_ref(), Some(&two));
        assert!(paper_area(0).is_none() && paper_area(4).is_none());
    }
}
