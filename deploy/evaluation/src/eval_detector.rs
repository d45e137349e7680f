//! `swarm eval-detector`: the detector against simulator ground truth on world seeds of the user's choice.
//! A tool beside the swarm, not part of the flight agent: it needs the simulator for frames and truth.

use anyhow::{Context, bail};
use convcao_agent::detect::eval::{self, EvalConfig, FrameResult, TruthBox};
use convcao_agent::detect::localise::{LocaliseConfig, localise};
use convcao_agent::detect::{Detector, DetectorConfig, OnnxDetector};
use convcao_sim_server::camera::CameraSpec;
use convcao_sim_server::dataset::{LabelRule, SampledView, next_view};
use convcao_sim_server::truth;
use convcao_sim_server::world::World;
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;

/// What `swarm eval-detector` measures, and where it writes.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// World seeds (each a different city) to evaluate on.
    pub seeds: Vec<u64>,
    pub frames: u32,
    pub out: PathBuf,
    pub width: u32,
    pub height: u32,
    /// The detector; its `min_confidence` is the lowest confidence kept for the precision-recall curve.
    pub detector: DetectorConfig,
    /// Confidence at which precision and recall are reported (the agent's operating point).
    pub operating_threshold: f32,
    /// Frames drawn with their detections into `out/detections-NN.png`.
    pub pictures: u32,
}

pub fn run(args: &EvalOptions) -> anyhow::Result<()> {
    let min_confidence = args.detector.min_confidence;
    if !(min_confidence > 0.0 && min_confidence <= args.operating_threshold && args.operating_threshold < 1.0) {
        bail!("need 0 < --min-confidence <= --operating-threshold < 1");
    }
    let config = args.detector.clone();
    config.validate()?;
    let mut detector = OnnxDetector::load(&config)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let spec = CameraSpec { width: args.width, height: args.height, ..Default::default() };
    spec.validate()?;
    let rule = LabelRule::default();
    let total = args.seeds.len() as u64 * args.frames as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("[{elapsed_precise}] [{bar:30}] {pos}/{len} frames  {per_sec}  eta {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    let (mut frames, mut infer_s, mut drawn) = (Vec::new(), 0.0, 0);
    for &seed in &args.seeds {
        let mut world = World::new(seed, spec);
        // A stream of its own, so evaluation poses never coincide with the dataset's for the same seed.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xE7A1_0000);
        for _ in 0..args.frames {
            let SampledView { camera, objects, frame } = next_view(&mut world, &mut rng);
            let t = Instant::now();
            let boxes = detector.detect(&frame.rgb, frame.width, frame.height)?;
            infer_s += t.elapsed().as_secs_f64();
            let pose3 = camera.pose();
            let detections = boxes
                .iter()
                .map(|b| {
                    let located =
                        localise(std::slice::from_ref(b), &frame.depth, &camera.k, &pose3, &LocaliseConfig::default());
                    (*b, located.first().map_or(f64::INFINITY, |d| d.point.distance(&camera.position)))
                })
                .collect();
            let truth = truth::in_view(&camera, &frame, &objects)
                .iter()
                .map(|o| TruthBox {
                    class: o.class_id,
                    bbox: o.bbox.map(|v| v as f32),
                    range_m: o.range_m,
                    visible_fraction: o.visible_fraction,
                    depression_deg: ((camera.position.z - o.position[2]) / o.range_m)
                        .clamp(-1.0, 1.0)
                        .asin()
                        .to_degrees(),
                    counted: rule.labels(o),
                })
                .collect();
            if drawn < args.pictures && !boxes.is_empty() {
                let path = args.out.join(format!("detections-{drawn:02}.png"));
                let shown: Vec<_> =
                    boxes.iter().filter(|b| b.confidence >= args.operating_threshold).copied().collect();
                let shown = convcao_launcher::outputs::pictures::labelled(&shown);
                convcao_plot::overlay::detections(&frame.rgb, frame.width, frame.height, &shown, 2)?.save_png(&path)?;
                drawn += 1;
            }
            frames.push(FrameResult { detections, truth });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let cfg = EvalConfig { operating_threshold: args.operating_threshold, ..Default::default() };
    let report = eval::evaluate(&frames, &cfg);
    let meta = serde_json::json!({
        "model": config.model.display().to_string(),
        "seeds": args.seeds,
        "frames_per_seed": args.frames,
        "image": {"width": args.width, "height": args.height},
        "min_confidence": min_confidence,
        "mean_inference_ms": 1000.0 * infer_s / frames.len().max(1) as f64,
        "threads": config.threads,
    });
    let mut json = serde_json::to_value(&report)?;
    json["evaluation"] = meta;
    let path = args.out.join("eval.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    print_table(&report);
    println!("wrote {}", path.display());
    Ok(())
}

fn print_table(report: &eval::Report) {
    println!(
        "{:<8} {:<8} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9}",
        "class", "band", "mAP50", "prec", "recall", "truth", "dets", "mean conf"
    );
    for (name, c) in &report.classes {
        let rows = [("all".to_string(), &c.overall), (format!("0-{}m", report.near_m), &c.within_near)]
            .into_iter()
            .chain(c.bands.iter().map(|(b, q)| (b.clone(), q)));
        for (band, q) in rows {
            println!(
                "{name:<8} {band:<8} {:>6.3} {:>6.3} {:>6.3} {:>6} {:>6} {:>9.3}",
                q.map50, q.precision, q.recall, q.truth, q.detections, q.mean_true_confidence
            );
        }
    }
    println!("calibration (confidence bin: mean confidence → precision, detections):");
    for b in &report.calibration {
        println!("  {:.1}-{:.1}: {:.3} → {:.3} ({})", b.from, b.to, b.mean_confidence, b.precision, b.detections);
    }
    println!("expected calibration error {:.3}", report.expected_calibration_error);
}
