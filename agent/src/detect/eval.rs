//! Detector quality against ground truth, as plain functions: per-class average precision at IoU 0.5
//! (VOC all-point interpolation), precision and recall at the operating threshold, the same per distance band,
//! the mean confidence of true detections by visibility and by viewing angle, and a reliability table of the
//! confidences.
//!
//! Truth boxes too occluded or too small to be labelled (`counted == false`) are "ignore" regions: a detection
//! on one is neither right nor wrong. A band's evaluation counts the truth inside the band; a false detection
//! belongs to the band of its estimated range.

use super::BoxDetection;
use super::nms::iou;
use convcao_proto::ClassId;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthBox {
    pub class: ClassId,
    pub bbox: [f32; 4],
    pub range_m: f64,
    pub visible_fraction: f64,
    /// Angle of the line of sight below the horizontal, degrees (90: straight down).
    pub depression_deg: f64,
    pub counted: bool,
}

/// One frame: the detections (with their range estimated from depth, `f64::INFINITY` when unknown) and truth.
#[derive(Debug, Clone, Default)]
pub struct FrameResult {
    pub detections: Vec<(BoxDetection, f64)>,
    pub truth: Vec<TruthBox>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    True(usize),
    False,
    Ignored,
}

/// Matches one frame's detections of `class` to its truth, most confident first; truth outside `scope` is
/// treated as an ignore region. Returns (confidence, range, outcome) per detection and the truth count in scope.
fn match_frame(
    frame: &FrameResult,
    class: ClassId,
    iou_threshold: f32,
    scope: &dyn Fn(&TruthBox) -> bool,
) -> (Vec<(f32, f64, Outcome)>, usize) {
    let truth: Vec<(usize, &TruthBox)> = frame.truth.iter().enumerate().filter(|(_, t)| t.class == class).collect();
    let mut dets: Vec<&(BoxDetection, f64)> = frame.detections.iter().filter(|(d, _)| d.class == class).collect();
    dets.sort_by(|a, b| b.0.confidence.total_cmp(&a.0.confidence));
    let mut taken = vec![false; frame.truth.len()];
    let mut out = Vec::with_capacity(dets.len());
    for (d, range) in dets {
        let best = |want_counted: bool| {
            truth
                .iter()
                .filter(|(i, t)| (t.counted && scope(t)) == want_counted && !(want_counted && taken[*i]))
                .map(|(i, t)| (*i, iou(&d.bbox, &t.bbox)))
                .filter(|(_, v)| *v >= iou_threshold)
                .max_by(|a, b| a.1.total_cmp(&b.1))
        };
        let outcome = match (best(true), best(false)) {
            (Some((i, _)), _) => {
                taken[i] = true;
                Outcome::True(i)
            }
            (None, Some(_)) => Outcome::Ignored,
            (None, None) => Outcome::False,
        };
        out.push((d.confidence, *range, outcome));
    }
    (out, truth.iter().filter(|(_, t)| t.counted && scope(t)).count())
}

/// VOC all-point AP of detections `(confidence, is_true)` against `positives` truth boxes.
pub fn average_precision(mut scored: Vec<(f32, bool)>, positives: usize) -> f64 {
    if positives == 0 {
        return 0.0;
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve: Vec<(f64, f64)> = Vec::with_capacity(scored.len()); // (recall, precision)
    for (_, ok) in scored {
        if ok {
            tp += 1
        } else {
            fp += 1
        }
        curve.push((tp as f64 / positives as f64, tp as f64 / (tp + fp) as f64));
    }
    // Precision envelope from the right, then the area under the step curve.
    for i in (0..curve.len().saturating_sub(1)).rev() {
        curve[i].1 = curve[i].1.max(curve[i + 1].1);
    }
    let mut ap = 0.0;
    let mut last_recall = 0.0;
    for (r, p) in curve {
        ap += (r - last_recall) * p;
        last_recall = r;
    }
    ap
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Quality {
    pub map50: f64,
    /// At the operating threshold.
    pub precision: f64,
    pub recall: f64,
    pub truth: usize,
    pub detections: usize,
    /// Mean confidence of the true detections.
    pub mean_true_confidence: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ClassReport {
    #[serde(flatten)]
    pub overall: Quality,
    /// Objects (and false detections) within `near_m` of the camera: the range the swarm relies on.
    pub within_near: Quality,
    /// Keyed "0-20m", "20-40m", …, by the truth's (or a false detection's estimated) range.
    pub bands: BTreeMap<String, Quality>,
    /// Mean confidence of true detections by the truth's visible fraction, e.g. "0.3-0.6".
    pub confidence_by_visibility: BTreeMap<String, Option<f64>>,
    /// Mean confidence of true detections by the depression angle of the line of sight, e.g. "0-25deg".
    pub confidence_by_depression: BTreeMap<String, Option<f64>>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CalibrationBin {
    pub from: f32,
    pub to: f32,
    pub detections: usize,
    pub mean_confidence: f64,
    /// Fraction of the bin's detections that are true.
    pub precision: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Report {
    pub classes: BTreeMap<String, ClassReport>,
    pub calibration: Vec<CalibrationBin>,
    /// Expected calibration error: Σ_bins (n_b / n) · |precision_b − mean confidence_b|.
    pub expected_calibration_error: f64,
    pub frames: usize,
    pub iou_threshold: f32,
    pub operating_threshold: f32,
    pub near_m: f64,
}

/// Evaluation settings.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    pub iou_threshold: f32,
    pub operating_threshold: f32,
    /// Band edges, metres, increasing; the last band is open-ended.
    pub band_edges_m: Vec<f64>,
    /// The range of the headline figure `within_near`, metres.
    pub near_m: f64,
    pub visibility_edges: Vec<f64>,
    pub depression_edges_deg: Vec<f64>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            iou_threshold: 0.5,
            operating_threshold: 0.3,
            band_edges_m: vec![0.0, 20.0, 40.0, 60.0],
            near_m: 40.0,
            visibility_edges: vec![0.3, 0.6, 0.9, 1.0],
            depression_edges_deg: vec![0.0, 25.0, 45.0, 90.0],
        }
    }
}

/// Named half-open bins [lo, hi) between `edges`; the last closed bin also holds its upper edge.
fn bins(edges: &[f64], unit: &str, open_end: bool) -> Vec<(String, f64, f64)> {
    let n = edges.len().saturating_sub(1);
    let mut out: Vec<(String, f64, f64)> = edges
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            let hi = if i + 1 == n && !open_end { w[1] + 1e-9 } else { w[1] };
            (format!("{}-{}{unit}", w[0], w[1]), w[0], hi)
        })
        .collect();
    if open_end && let Some(last) = edges.last() {
        out.push((format!("{last}+{unit}"), *last, f64::INFINITY));
    }
    out
}

fn quality(frames: &[FrameResult], class: ClassId, cfg: &EvalConfig, lo: f64, hi: f64) -> Quality {
    let in_band = |r: f64| r >= lo && r < hi;
    let scope = |t: &TruthBox| in_band(t.range_m);
    let (mut scored, mut truth, mut true_conf) = (Vec::new(), 0, Vec::new());
    for f in frames {
        let (m, n) = match_frame(f, class, cfg.iou_threshold, &scope);
        truth += n;
        for (conf, range, outcome) in m {
            match outcome {
                Outcome::True(_) => {
                    scored.push((conf, true));
                    true_conf.push(conf as f64);
                }
                Outcome::False if in_band(range) => scored.push((conf, false)),
                _ => {}
            }
        }
    }
    let op: Vec<&(f32, bool)> = scored.iter().filter(|(c, _)| *c >= cfg.operating_threshold).collect();
    let tp = op.iter().filter(|(_, ok)| *ok).count();
    Quality {
        map50: average_precision(scored.clone(), truth),
        precision: if op.is_empty() { 0.0 } else { tp as f64 / op.len() as f64 },
        recall: if truth == 0 { 0.0 } else { tp as f64 / truth as f64 },
        truth,
        detections: op.len(),
        mean_true_confidence: mean(&true_conf).unwrap_or(0.0),
    }
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Mean confidence of the true detections of `class`, grouped by `key(truth)` into `edges`.
fn confidence_by(
    frames: &[FrameResult],
    class: ClassId,
    cfg: &EvalConfig,
    edges: &[(String, f64, f64)],
    key: impl Fn(&TruthBox) -> f64,
) -> BTreeMap<String, Option<f64>> {
    let mut groups: Vec<Vec<f64>> = vec![Vec::new(); edges.len()];
    for f in frames {
        for (conf, _, outcome) in match_frame(f, class, cfg.iou_threshold, &|_| true).0 {
            let Outcome::True(i) = outcome else { continue };
            let k = key(&f.truth[i]);
            if let Some(g) = edges.iter().position(|(_, lo, hi)| k >= *lo && k < *hi) {
                groups[g].push(conf as f64);
            }
        }
    }
    edges.iter().zip(groups).map(|((name, _, _), g)| (name.clone(), mean(&g))).collect()
}

pub fn evaluate(frames: &[FrameResult], cfg: &EvalConfig) -> Report {
    let bands = bins(&cfg.band_edges_m, "m", true);
    let vis = bins(&cfg.visibility_edges, "", false);
    let dep = bins(&cfg.depression_edges_deg, "deg", false);
    let mut classes = BTreeMap::new();
    for class in ClassId::OF_INTEREST {
        let report = ClassReport {
            overall: quality(frames, class, cfg, f64::NEG_INFINITY, f64::INFINITY),
            within_near: quality(frames, class, cfg, 0.0, cfg.near_m),
            bands: bands.iter().map(|(n, lo, hi)| (n.clone(), quality(frames, class, cfg, *lo, *hi))).collect(),
            confidence_by_visibility: confidence_by(frames, class, cfg, &vis, |t| t.visible_fraction),
            confidence_by_depression: confidence_by(frames, class, cfg, &dep, |t| t.depression_deg),
        };
        classes.insert(class.name().unwrap_or("other").to_string(), report);
    }
    let (calibration, ece) = calibrate(frames, cfg);
    Report {
        classes,
        calibration,
        expected_calibration_error: ece,
        frames: frames.len(),
        iou_threshold: cfg.iou_threshold,
        operating_threshold: cfg.operating_threshold,
        near_m: cfg.near_m,
    }
}

/// Reliability table in tenths of confidence over all classes (ignored detections left out).
fn calibrate(frames: &[FrameResult], cfg: &EvalConfig) -> (Vec<CalibrationBin>, f64) {
    let mut sums = [(0usize, 0.0f64, 0usize); 10];
    for f in frames {
        for class in ClassId::OF_INTEREST {
            for (conf, _, outcome) in match_frame(f, class, cfg.iou_threshold, &|_| true).0 {
                if outcome == Outcome::Ignored {
                    continue;
                }
                let b = ((conf * 10.0) as usize).min(9);
                sums[b].0 += 1;
                sums[b].1 += conf as f64;
                sums[b].2 += matches!(outcome, Outcome::True(_)) as usize;
            }
        }
    }
    let total: usize = sums.iter().map(|s| s.0).sum();
    let mut ece = 0.0;
    let table = sums
        .iter()
        .enumerate()
        .filter(|(_, s)| s.0 > 0)
        .map(|(i, &(n, conf, ok))| {
            let (mean_confidence, precision) = (conf / n as f64, ok as f64 / n as f64);
            ece += n as f64 / total as f64 * (precision - mean_confidence).abs();
            CalibrationBin {
                from: i as f32 / 10.0,
                to: (i + 1) as f32 / 10.0,
                detections: n,
                mean_confidence,
                precision,
            }
        })
        .collect();
    (table, ece)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(bbox: [f32; 4], range_m: f64, counted: bool) -> TruthBox {
        TruthBox { class: ClassId::CAR, bbox, range_m, visible_fraction: 1.0, depression_deg: 30.0, counted }
    }

    fn det(bbox: [f32; 4], confidence: f32, range: f64) -> (BoxDetection, f64) {
        (BoxDetection { class: ClassId::CAR, confidence, bbox }, range)
    }

    #[test]
    fn ap_of_a_perfect_and_of_a_mixed_ranking() {
        assert_eq!(average_precision(vec![(0.9, true), (0.8, true)], 2), 1.0);
        // true, false, true over 2 positives: recall 0.5 at precision 1, then 1.0 at 2/3.
        let ap = average_precision(vec![(0.9, true), (0.8, false), (0.7, true)], 2);
        assert!((ap - (0.5 + 0.5 * 2.0 / 3.0)).abs() < 1e-12);
        assert_eq!(average_precision(vec![], 3), 0.0);
    }

    #[test]
    fn duplicates_are_false_and_ignore_regions_do_not_count() {
        let frame = FrameResult {
            truth: vec![truth([0.0, 0.0, 10.0, 10.0], 15.0, true), truth([50.0, 50.0, 60.0, 60.0], 30.0, false)],
            detections: vec![
                det([0.0, 0.0, 10.0, 10.0], 0.9, 15.0),
                det([1.0, 0.0, 10.0, 10.0], 0.8, 15.0),   // duplicate of the first
                det([50.0, 50.0, 60.0, 60.0], 0.7, 30.0), // on the ignore region
            ],
        };
        let r = evaluate(&[frame], &EvalConfig::default());
        let car = &r.classes["car"];
        assert_eq!((car.overall.truth, car.overall.detections), (1, 2));
        assert_eq!((car.overall.precision, car.overall.recall, car.overall.map50), (0.5, 1.0, 1.0));
        // The 20-40 m band has no counted truth and no false detection: the ignored one is not false.
        assert_eq!(car.bands["20-40m"].detections, 0);
        assert_eq!(car.bands["0-20m"].truth, 1);
        assert_eq!(r.classes["person"].overall.truth, 0);
    }

    #[test]
    fn bands_split_truth_and_false_detections_by_range() {
        let frame = FrameResult {
            truth: vec![truth([0.0, 0.0, 10.0, 10.0], 15.0, true), truth([30.0, 0.0, 40.0, 10.0], 45.0, true)],
            detections: vec![det([0.0, 0.0, 10.0, 10.0], 0.9, 15.0), det([80.0, 80.0, 90.0, 90.0], 0.6, 50.0)],
        };
        let r = evaluate(&[frame], &EvalConfig::default());
        let car = &r.classes["car"];
        assert_eq!(car.bands["0-20m"].map50, 1.0);
        let far = &car.bands["40-60m"];
        assert_eq!((far.truth, far.detections, far.precision, far.recall), (1, 1, 0.0, 0.0));
        assert_eq!(car.overall.recall, 0.5);
        assert_eq!(car.confidence_by_visibility["0.9-1"], Some(0.9f32 as f64), "fully visible is in the last bin");
        assert_eq!(car.within_near.truth, 1);
        // Calibration: one true at 0.9, one false at 0.6.
        assert_eq!(r.calibration.len(), 2);
        assert!((r.expected_calibration_error - (0.5 * 0.1 + 0.5 * 0.6)).abs() < 1e-6);
    }
}
