//! The ONNX backend through the real ONNX Runtime, on graphs the tests write (support/onnx_graph.rs): each
//! YOLO layout decodes, letterboxed boxes map back to the image, and bad model files give clear errors.
//! Needs the runtime from `deploy/scripts/setup-onnxruntime.sh` (the test script runs it).

mod support;

use convcao_agent::detect::model::InputSize;
use convcao_agent::detect::yolo::ModelFormat;
use convcao_agent::detect::{Detector, DetectorConfig, DetectorError, ModelSpec, OnnxDetector};
use convcao_proto::ClassId;
use std::path::PathBuf;
use support::onnx_graph::{Data, Output, constant_model};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convcao-onnx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn spec(format: ModelFormat, width: u32, height: u32, classes: &[&str]) -> ModelSpec {
    ModelSpec {
        format,
        input: InputSize { width, height },
        classes: classes.iter().map(|s| s.to_string()).collect(),
        pad_value: 114,
        training: None,
    }
}

/// Writes `model` and its card, returns a config with a low threshold.
fn write(name: &str, model: &[u8], spec: &ModelSpec) -> DetectorConfig {
    let path = scratch(&format!("{name}.onnx"));
    std::fs::write(&path, model).unwrap();
    std::fs::write(path.with_extension("json"), serde_json::to_string(spec).unwrap()).unwrap();
    DetectorConfig { model: path, min_confidence: 0.25, ..Default::default() }
}

fn image(width: u32, height: u32) -> Vec<u8> {
    vec![90; (width * height * 3) as usize]
}

#[test]
fn yolov8_layout_with_letterbox() {
    // Model input 64x64; the image is 128x64, so scale 0.5 and 16 px of pad above and below.
    // Candidates (cx, cy, w, h | person, kite, car): a car at input (32, 32) 10x10, a weak person, a kite.
    #[rustfmt::skip]
    let out = vec![
        32.0, 10.0, 50.0,
        32.0, 20.0, 50.0,
        10.0, 4.0, 6.0,
        10.0, 8.0, 6.0,
        0.0, 0.1, 0.0,
        0.0, 0.0, 0.99,
        0.8, 0.0, 0.0,
    ];
    let model = constant_model(
        &[("images", vec![1, 3, 64, 64])],
        &[Output { name: "output0", dims: vec![1, 7, 3], data: Data::F32(out) }],
    );
    let config = write("v8", &model, &spec(ModelFormat::Yolov8, 64, 64, &["person", "kite", "car"]));
    let mut det = OnnxDetector::load(&config).unwrap();
    let found = det.detect(&image(128, 64), 128, 64).unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].class, ClassId::CAR);
    assert!((found[0].confidence - 0.8).abs() < 1e-6);
    // Input [27, 27, 37, 37] → image ((x − 0) / 0.5, (y − 16) / 0.5).
    assert_eq!(found[0].bbox, [54.0, 22.0, 74.0, 42.0]);
}

#[test]
fn yolov5_layout_and_nms() {
    // Two overlapping trucks (objectness × class) and a separate person; NMS keeps the better truck.
    #[rustfmt::skip]
    let out = vec![
        20.0, 20.0, 10.0, 10.0, 0.9, 0.0, 0.9, 0.0,
        21.0, 20.0, 10.0, 10.0, 0.8, 0.0, 0.9, 0.0,
        50.0, 40.0, 4.0, 8.0, 0.7, 0.0, 0.0, 0.6,
    ];
    let model = constant_model(
        &[("images", vec![1, 3, 48, 64])],
        &[Output { name: "output", dims: vec![1, 3, 8], data: Data::F32(out) }],
    );
    let config = write("v5", &model, &spec(ModelFormat::Yolov5, 64, 48, &["car", "bus", "person"]));
    let found = OnnxDetector::load(&config).unwrap().detect(&image(64, 48), 64, 48).unwrap();
    assert_eq!(found.len(), 2, "{found:?}");
    assert_eq!(found[0].class, ClassId::TRUCK);
    assert!((found[0].confidence - 0.81).abs() < 1e-6);
    assert_eq!(found[0].bbox, [15.0, 15.0, 25.0, 25.0]);
    assert_eq!(found[1].class, ClassId::PERSON);
}

#[test]
fn yolov3_zoo_layout() {
    // Boxes are (y0, x0, y1, x1); indices (batch, class, box).
    let boxes = vec![8.0, 4.0, 24.0, 36.0, 0.0, 0.0, 2.0, 2.0];
    let scores = vec![0.0, 0.0, 0.0, 0.0, 0.75, 0.1];
    let indices = vec![0, 2, 0, 0, 2, 1];
    let model = constant_model(
        &[("input_1", vec![1, 3, 32, 32]), ("image_shape", vec![1, 2])],
        &[
            Output { name: "boxes", dims: vec![1, 2, 4], data: Data::F32(boxes) },
            Output { name: "scores", dims: vec![1, 3, 2], data: Data::F32(scores) },
            Output { name: "indices", dims: vec![2, 3], data: Data::I32(indices) },
        ],
    );
    let config = write("v3", &model, &spec(ModelFormat::Yolov3Zoo, 32, 32, &["person", "bicycle", "car"]));
    let found = OnnxDetector::load(&config).unwrap().detect(&image(32, 32), 32, 32).unwrap();
    assert_eq!(found.len(), 1, "the second index scores 0.1, under the threshold: {found:?}");
    assert_eq!((found[0].class, found[0].bbox), (ClassId::CAR, [4.0, 8.0, 36.0f32.min(32.0), 24.0]));
}

#[test]
fn bad_model_files_give_clear_errors() {
    let card = spec(ModelFormat::Yolov8, 64, 64, &["car"]);
    // Not a model at all.
    let config = write("corrupt", b"this is not an ONNX protobuf", &card);
    let err = OnnxDetector::load(&config).err().unwrap();
    assert!(matches!(err, DetectorError::Model(_)), "{err}");
    assert!(err.to_string().contains("corrupt.onnx") && err.to_string().contains("not a loadable"), "{err}");
    // Truncated half-way.
    let good = constant_model(
        &[("images", vec![1, 3, 64, 64])],
        &[Output { name: "output0", dims: vec![1, 5, 1], data: Data::F32(vec![0.0; 5]) }],
    );
    let config = write("truncated", &good[..good.len() / 2], &card);
    assert!(matches!(OnnxDetector::load(&config), Err(DetectorError::Model(_))));
    // Missing file, missing card.
    let missing = DetectorConfig { model: scratch("absent.onnx"), ..Default::default() };
    let err = OnnxDetector::load(&missing).err().unwrap();
    assert!(err.to_string().contains("absent.onnx") && err.to_string().contains("does not exist"), "{err}");
    let no_card = scratch("nocard.onnx");
    std::fs::write(&no_card, &good).unwrap();
    let err = OnnxDetector::load(&DetectorConfig { model: no_card, ..Default::default() }).err().unwrap();
    assert!(err.to_string().contains("nocard.json"), "{err}");
    // A card that disagrees with the graph's input.
    let config = write("mismatch", &good, &spec(ModelFormat::Yolov8, 32, 64, &["car"]));
    let err = OnnxDetector::load(&config).err().unwrap();
    assert!(err.to_string().contains("input shape"), "{err}");
    // An output that does not have the card's layout fails at inference with the shapes named.
    let config = write("layout", &good, &spec(ModelFormat::Yolov8, 64, 64, &["car", "truck"]));
    let err = OnnxDetector::load(&config).unwrap().detect(&image(64, 64), 64, 64).unwrap_err();
    assert!(err.to_string().contains("[1, 6, N]"), "{err}");
    // A wrong-size image is refused before inference.
    let config = write("v8ok", &good, &card);
    let err = OnnxDetector::load(&config).unwrap().detect(&image(8, 8), 9, 8).unwrap_err();
    assert!(matches!(err, DetectorError::BadImage { .. }));
}
