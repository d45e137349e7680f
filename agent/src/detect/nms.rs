//! Intersection over union and per-class non-maximum suppression, restricted to the classes of interest.
//! (The authors' code ran class-agnostic NMS over all 80 COCO classes, so a box of a class nobody counts
//! could suppress a car; here only boxes of the same class suppress each other.)

use super::BoxDetection;
use convcao_proto::ClassId;

/// IoU of two boxes [x0, y0, x1, y1); 0 for disjoint or touching boxes and for empty ones.
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    if inter <= 0.0 {
        return 0.0;
    }
    let area = |r: &[f32; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Keeps, per class of `classes`, the boxes not overlapping a more confident box of the same class by more
/// than `iou_threshold`; drops boxes below `min_confidence`, non-finite ones and other classes. The output is
/// ordered by decreasing confidence (ties by position), so the result does not depend on the input order.
pub fn non_max_suppression(
    boxes: &[BoxDetection],
    classes: &[ClassId],
    min_confidence: f32,
    iou_threshold: f32,
) -> Vec<BoxDetection> {
    let mut candidates: Vec<BoxDetection> = boxes
        .iter()
        .filter(|b| {
            classes.contains(&b.class)
                && b.confidence.is_finite()
                && b.confidence >= min_confidence
                && b.bbox.iter().all(|v| v.is_finite())
                && b.area() > 0.0
        })
        .copied()
        .collect();
    candidates.sort_by(|a, b| {
        b.confidence.total_cmp(&a.confidence).then(a.class.cmp(&b.class)).then_with(|| {
            a.bbox.iter().zip(&b.bbox).fold(std::cmp::Ordering::Equal, |o, (x, y)| o.then(x.total_cmp(y)))
        })
    });
    let mut kept: Vec<BoxDetection> = Vec::new();
    for c in candidates {
        if kept.iter().all(|k| k.class != c.class || iou(&k.bbox, &c.bbox) <= iou_threshold) {
            kept.push(c);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(class: ClassId, confidence: f32, bbox: [f32; 4]) -> BoxDetection {
        BoxDetection { class, confidence, bbox }
    }

    #[test]
    fn iou_edge_cases() {
        assert_eq!(iou(&[0.0, 0.0, 10.0, 10.0], &[0.0, 0.0, 10.0, 10.0]), 1.0);
        assert_eq!(iou(&[0.0, 0.0, 10.0, 10.0], &[10.0, 0.0, 20.0, 10.0]), 0.0, "touching");
        assert_eq!(iou(&[0.0, 0.0, 10.0, 10.0], &[20.0, 20.0, 30.0, 30.0]), 0.0, "disjoint: no positive overlap");
        assert_eq!(iou(&[0.0, 0.0, 10.0, 10.0], &[-30.0, -30.0, -20.0, -20.0]), 0.0, "disjoint on both axes");
        assert_eq!(iou(&[0.0, 0.0, 0.0, 10.0], &[0.0, 0.0, 10.0, 10.0]), 0.0, "empty box");
        assert!((iou(&[0.0, 0.0, 10.0, 10.0], &[5.0, 0.0, 15.0, 10.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert!((iou(&[0.0, 0.0, 10.0, 10.0], &[2.0, 2.0, 8.0, 8.0]) - 0.36).abs() < 1e-6, "nested");
    }

    #[test]
    fn nms_is_per_class_and_restricted() {
        let boxes = [
            b(ClassId::CAR, 0.9, [0.0, 0.0, 10.0, 10.0]),
            b(ClassId::CAR, 0.8, [1.0, 1.0, 11.0, 11.0]), // suppressed by the first
            b(ClassId::PERSON, 0.7, [1.0, 1.0, 11.0, 11.0]), // other class: kept
            b(ClassId(57), 0.99, [0.0, 0.0, 10.0, 10.0]), // not of interest: ignored, suppresses nothing
            b(ClassId::CAR, 0.6, [30.0, 0.0, 40.0, 10.0]), // far away: kept
            b(ClassId::CAR, 0.2, [60.0, 0.0, 70.0, 10.0]), // below threshold
            b(ClassId::CAR, f32::NAN, [80.0, 0.0, 90.0, 10.0]),
        ];
        let kept = non_max_suppression(&boxes, &ClassId::OF_INTEREST, 0.25, 0.45);
        let summary: Vec<(ClassId, f32)> = kept.iter().map(|k| (k.class, k.confidence)).collect();
        assert_eq!(summary, vec![(ClassId::CAR, 0.9), (ClassId::PERSON, 0.7), (ClassId::CAR, 0.6)]);
        let mut reversed = boxes;
        reversed.reverse();
        assert_eq!(non_max_suppression(&reversed, &ClassId::OF_INTEREST, 0.25, 0.45), kept);
    }
}
