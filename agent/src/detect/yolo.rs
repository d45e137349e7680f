//! Decoders for the output layouts of standard YOLO exports, as plain functions over output tensors.
//!
//! Every decoder returns boxes `[x0, y0, x1, y1]` in model-input pixels, one per anchor/cell whose best score
//! among the classes of interest reaches `min_score`; classes the model knows but the swarm does not care
//! about are ignored. NMS and the letterbox inverse come after (see [`super::onnx`]).

use super::BoxDetection;
use convcao_proto::ClassId;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which output layout a model has. Chosen in the model's configuration, not in code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelFormat {
    /// One output `[1, 4 + C, N]`: cx, cy, w, h, then C class scores (Ultralytics YOLOv8/v11, and simdet).
    Yolov8,
    /// One output `[1, N, 5 + C]`: cx, cy, w, h, objectness, then C class probabilities (YOLOv5/v7).
    Yolov5,
    /// The ONNX model zoo's YOLOv3: inputs image and `image_shape`; outputs boxes `[1, B, 4]` (y0, x0, y1, x1),
    /// scores `[1, C, B]` and selected indices `[M, 3]` (batch, class, box), NMS already applied.
    Yolov3Zoo,
}

/// A tensor as the decoders see it.
#[derive(Debug, Clone, Copy)]
pub struct View<'a, T> {
    pub shape: &'a [usize],
    pub data: &'a [T],
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum LayoutError {
    #[error("output `{output}` has shape {got:?}, expected {expected}")]
    Shape { output: &'static str, got: Vec<usize>, expected: String },
    #[error("output `{output}` holds {got} values but its shape {shape:?} needs {needed}")]
    Length { output: &'static str, got: usize, shape: Vec<usize>, needed: usize },
}

fn check<T>(v: &View<T>, output: &'static str, ok: bool, expected: impl FnOnce() -> String) -> Result<(), LayoutError> {
    if !ok {
        return Err(LayoutError::Shape { output, got: v.shape.to_vec(), expected: expected() });
    }
    let needed: usize = v.shape.iter().product();
    if needed != v.data.len() {
        return Err(LayoutError::Length { output, got: v.data.len(), shape: v.shape.to_vec(), needed });
    }
    Ok(())
}

/// The best class of interest of one box: `score(c)` is the model's score for its class `c`.
fn best(classes: &[Option<ClassId>], score: impl Fn(usize) -> f32) -> Option<(ClassId, f32)> {
    let mut out: Option<(ClassId, f32)> = None;
    for (c, id) in classes.iter().enumerate() {
        let (Some(id), s) = (id, score(c)) else { continue };
        // NaN scores never win (the comparison is false).
        if s.is_finite() && out.is_none_or(|(_, b)| s > b) {
            out = Some((*id, s));
        }
    }
    out
}

fn from_centre(class: ClassId, confidence: f32, cx: f32, cy: f32, w: f32, h: f32) -> Option<BoxDetection> {
    let bbox = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
    (bbox.iter().all(|v| v.is_finite()) && w > 0.0 && h > 0.0).then_some(BoxDetection { class, confidence, bbox })
}

/// YOLOv8 layout `[1, 4 + C, N]`. `classes[c]` is what the model's class `c` means to the swarm.
pub fn decode_v8(
    out: View<f32>,
    classes: &[Option<ClassId>],
    min_score: f32,
) -> Result<Vec<BoxDetection>, LayoutError> {
    let c = classes.len();
    let s = out.shape;
    check(&out, "output0", s.len() == 3 && s[0] == 1 && s[1] == 4 + c, || format!("[1, {}, N]", 4 + c))?;
    let n = s[2];
    let at = |row: usize, i: usize| out.data[row * n + i];
    let mut found = Vec::new();
    for i in 0..n {
        let Some((class, score)) = best(classes, |k| at(4 + k, i)) else { continue };
        if score >= min_score {
            found.extend(from_centre(class, score, at(0, i), at(1, i), at(2, i), at(3, i)));
        }
    }
    Ok(found)
}

/// YOLOv5 layout `[1, N, 5 + C]`; the confidence is objectness × class probability.
pub fn decode_v5(
    out: View<f32>,
    classes: &[Option<ClassId>],
    min_score: f32,
) -> Result<Vec<BoxDetection>, LayoutError> {
    let c = classes.len();
    let s = out.shape;
    check(&out, "output0", s.len() == 3 && s[0] == 1 && s[2] == 5 + c, || format!("[1, N, {}]", 5 + c))?;
    let mut found = Vec::new();
    for row in out.data.chunks_exact(5 + c) {
        let objectness = row[4];
        let Some((class, score)) = best(classes, |k| objectness * row[5 + k]) else { continue };
        if score >= min_score {
            found.extend(from_centre(class, score, row[0], row[1], row[2], row[3]));
        }
    }
    Ok(found)
}

/// ONNX-zoo YOLOv3: the boxes that the model's own NMS selected. Indices out of range are skipped.
pub fn decode_v3_zoo(
    boxes: View<f32>,
    scores: View<f32>,
    indices: View<i32>,
    classes: &[Option<ClassId>],
    min_score: f32,
) -> Result<Vec<BoxDetection>, LayoutError> {
    let c = classes.len();
    let (bs, ss, is) = (boxes.shape, scores.shape, indices.shape);
    check(&boxes, "boxes", bs.len() == 3 && bs[0] == 1 && bs[2] == 4, || "[1, B, 4]".into())?;
    let b = bs[1];
    check(&scores, "scores", ss == [1, c, b], || format!("[1, {c}, {b}]"))?;
    let triples = is.len() >= 2 && is[is.len() - 1] == 3 && is[..is.len() - 1].iter().product::<usize>() > 0;
    if indices.data.is_empty() {
        return Ok(Vec::new()); // nothing selected: shapes like [0, 3] or [1, 0, 3]
    }
    check(&indices, "indices", triples, || "[M, 3] or [1, M, 3]".into())?;
    let mut found = Vec::new();
    for t in indices.data.chunks_exact(3) {
        let (batch, class, i) = (t[0], t[1], t[2]);
        if batch != 0 || class < 0 || i < 0 || class as usize >= c || i as usize >= b {
            continue;
        }
        let (class, i) = (class as usize, i as usize);
        let (Some(id), score) = (classes[class], scores.data[class * b + i]) else { continue };
        let r = &boxes.data[i * 4..i * 4 + 4];
        let bbox = [r[1], r[0], r[3], r[2]];
        if score >= min_score && bbox.iter().all(|v| v.is_finite()) && bbox[2] > bbox[0] && bbox[3] > bbox[1] {
            found.push(BoxDetection { class: id, confidence: score, bbox });
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    const INTEREST: [Option<ClassId>; 3] = [Some(ClassId::PERSON), None, Some(ClassId::CAR)];

    #[test]
    fn v8_reads_columns_and_skips_classes_not_of_interest() {
        // 3 candidates; rows: cx, cy, w, h, person, kite, car.
        #[rustfmt::skip]
        let data = [
            10.0, 50.0, 90.0,
            20.0, 50.0, 90.0,
            4.0, 10.0, 8.0,
            6.0, 10.0, 8.0,
            0.9, 0.1, 0.1,
            0.0, 0.95, 0.0,
            0.2, 0.1, 0.6,
        ];
        let found = decode_v8(View { shape: &[1, 7, 3], data: &data }, &INTEREST, 0.25).unwrap();
        assert_eq!(found.len(), 2, "the kite-only candidate is dropped");
        assert_eq!(found[0], BoxDetection { class: ClassId::PERSON, confidence: 0.9, bbox: [8.0, 17.0, 12.0, 23.0] });
        assert_eq!(found[1].class, ClassId::CAR);
        assert_eq!(found[1].bbox, [86.0, 86.0, 94.0, 94.0]);
    }

    #[test]
    fn v5_multiplies_objectness() {
        let data = [50.0, 40.0, 10.0, 20.0, 0.5, 0.2, 0.0, 0.9, 1.0, 1.0, 1.0, 1.0, f32::NAN, 1.0, 1.0, 1.0];
        let found = decode_v5(View { shape: &[1, 2, 8], data: &data }, &INTEREST, 0.3).unwrap();
        assert_eq!(found.len(), 1, "NaN objectness is no detection");
        assert_eq!(found[0].class, ClassId::CAR);
        assert!((found[0].confidence - 0.45).abs() < 1e-6);
        assert_eq!(found[0].bbox, [45.0, 30.0, 55.0, 50.0]);
    }

    #[test]
    fn v3_zoo_follows_the_selected_indices() {
        let boxes = [10.0, 20.0, 30.0, 60.0, 0.0, 0.0, 5.0, 5.0];
        let scores = [0.8, 0.3, 0.0, 0.0, 0.1, 0.7];
        let indices = [0, 0, 0, 0, 2, 1, 0, 1, 1, 0, 2, 7];
        let found = decode_v3_zoo(
            View { shape: &[1, 2, 4], data: &boxes },
            View { shape: &[1, 3, 2], data: &scores },
            View { shape: &[4, 3], data: &indices },
            &INTEREST,
            0.25,
        )
        .unwrap();
        // Index (0, 1, 1) is a class not of interest; (0, 2, 7) is out of range.
        assert_eq!(found.len(), 2);
        assert_eq!(found[0], BoxDetection { class: ClassId::PERSON, confidence: 0.8, bbox: [20.0, 10.0, 60.0, 30.0] });
        assert_eq!((found[1].class, found[1].bbox), (ClassId::CAR, [0.0, 0.0, 5.0, 5.0]));
        let none = decode_v3_zoo(
            View { shape: &[1, 2, 4], data: &boxes },
            View { shape: &[1, 3, 2], data: &scores },
            View { shape: &[0, 3], data: &[] },
            &INTEREST,
            0.25,
        );
        assert_eq!(none, Ok(Vec::new()));
    }

    #[test]
    fn wrong_layouts_are_typed_errors() {
        let data = [0.0; 14];
        let err = decode_v8(View { shape: &[1, 14, 1], data: &data }, &INTEREST, 0.1).unwrap_err();
        assert!(matches!(err, LayoutError::Shape { .. }), "{err}");
        assert!(err.to_string().contains("[1, 7, N]"));
        let err = decode_v8(View { shape: &[1, 7, 3], data: &data }, &INTEREST, 0.1).unwrap_err();
        assert!(matches!(err, LayoutError::Length { needed: 21, got: 14, .. }));
        assert!(decode_v5(View { shape: &[1, 7, 2], data: &data }, &INTEREST, 0.1).is_err());
    }
}
