//! What a detector model is and how it runs, as configuration: the model card beside the `.onnx` (a JSON
//! file of the same name) says its output layout, input size and class names; the agent's configuration says
//! where it is, how many threads it gets and its thresholds. A user's COCO YOLO model plugs in by writing its
//! card, with no code change.

use super::yolo::ModelFormat;
use convcao_proto::ClassId;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The model card: what the graph expects and produces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    pub format: ModelFormat,
    pub input: InputSize,
    /// The model's class names in its output order; those that name a class of interest (see
    /// [`ClassId::from_model_label`]) are kept, the rest ignored.
    pub classes: Vec<String>,
    /// Grey level of the letterbox pad.
    #[serde(default = "default_pad")]
    pub pad_value: u8,
    /// Free-form provenance (data, seeds, metrics); not read by the agent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<serde_json::Value>,
}

fn default_pad() -> u8 {
    114
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSize {
    pub width: u32,
    pub height: u32,
}

/// How the agent runs its detector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// The `.onnx` file. Its card is `model` with the extension `.json`, unless `spec` is given.
    pub model: PathBuf,
    /// The model card inline, overriding the file beside the model.
    pub spec: Option<ModelSpec>,
    /// ONNX Runtime intra-op threads.
    pub threads: usize,
    /// Least confidence of a reported detection.
    pub min_confidence: f32,
    /// Boxes of a class overlapping a better one by more than this IoU are suppressed.
    pub nms_iou: f32,
    /// The ONNX Runtime library, when not found by itself (see [`super::runtime`]).
    pub onnxruntime: Option<PathBuf>,
}

/// The model the repository ships, relative to the repository root.
pub const BUNDLED_MODEL: &str = "agent/models/simdet-v1.onnx";

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            model: bundled_model_path(),
            spec: None,
            threads: 1,
            min_confidence: 0.3,
            nms_iou: 0.5,
            onnxruntime: None,
        }
    }
}

/// The bundled model, found from the crate's source directory at build time (a checkout), else relative to
/// the working directory.
pub fn bundled_model_path() -> PathBuf {
    let from_source = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/simdet-v1.onnx");
    if from_source.is_file() { from_source } else { PathBuf::from(BUNDLED_MODEL) }
}

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("model file {0} does not exist")]
    ModelMissing(PathBuf),
    #[error("model card {path}: {reason}")]
    Card { path: PathBuf, reason: String },
    #[error("detector.{field}: {reason}")]
    Field { field: &'static str, reason: String },
}

impl ModelSpec {
    pub fn validate(&self) -> Result<(), String> {
        let InputSize { width, height } = self.input;
        if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
            return Err(format!("input {width}x{height} is outside 16..=4096"));
        }
        if self.classes.is_empty() || self.classes.len() > 4096 {
            return Err(format!("{} classes; expected 1..=4096", self.classes.len()));
        }
        if self.class_map().iter().all(Option::is_none) {
            return Err(format!(
                "none of the classes {:?} is a class of interest (car, truck, bus, person)",
                self.classes
            ));
        }
        Ok(())
    }

    /// What each of the model's classes means to the swarm.
    pub fn class_map(&self) -> Vec<Option<ClassId>> {
        self.classes.iter().map(|n| ClassId::from_model_label(n)).collect()
    }

    /// Reads and validates a model card.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let card = |reason: String| ConfigError::Card { path: path.to_path_buf(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| card(e.to_string()))?;
        let spec: ModelSpec = serde_json::from_str(&text).map_err(|e| card(e.to_string()))?;
        spec.validate().map_err(card)?;
        Ok(spec)
    }
}

impl DetectorConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let field = |field, reason: String| Err(ConfigError::Field { field, reason });
        if !(1..=64).contains(&self.threads) {
            return field("threads", format!("{} is outside 1..=64", self.threads));
        }
        if !(self.min_confidence > 0.0 && self.min_confidence < 1.0) {
            return field("min_confidence", format!("{} is outside (0, 1)", self.min_confidence));
        }
        if !(self.nms_iou > 0.0 && self.nms_iou <= 1.0) {
            return field("nms_iou", format!("{} is outside (0, 1]", self.nms_iou));
        }
        if let Some(spec) = &self.spec {
            spec.validate().map_err(|reason| ConfigError::Field { field: "spec", reason })?;
        }
        Ok(())
    }

    /// The model card: inline, or the `.json` beside the model.
    pub fn resolve_spec(&self) -> Result<ModelSpec, ConfigError> {
        if !self.model.is_file() {
            return Err(ConfigError::ModelMissing(self.model.clone()));
        }
        match &self.spec {
            Some(spec) => Ok(spec.clone()),
            None => ModelSpec::load(&self.model.with_extension("json")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn card(json: &str) -> Result<ModelSpec, String> {
        let spec: ModelSpec = serde_json::from_str(json).map_err(|e| e.to_string())?;
        spec.validate().map(|()| spec)
    }

    #[test]
    fn cards_parse_and_map_coco_names() {
        let spec = card(
            r#"{"format":"yolov5","input":{"width":640,"height":640},"classes":["person","bicycle","car","bus"]}"#,
        )
        .unwrap();
        assert_eq!(spec.pad_value, 114);
        assert_eq!(spec.class_map(), vec![Some(ClassId::PERSON), None, Some(ClassId::CAR), Some(ClassId::TRUCK)]);
    }

    #[test]
    fn bad_cards_say_what_is_wrong() {
        let e = card(r#"{"format":"yolov9","input":{"width":64,"height":64},"classes":["car"]}"#).unwrap_err();
        assert!(e.contains("yolov9"), "{e}");
        let e = card(r#"{"format":"yolov8","input":{"width":8,"height":64},"classes":["car"]}"#).unwrap_err();
        assert!(e.contains("8x64"), "{e}");
        let e = card(r#"{"format":"yolov8","input":{"width":64,"height":64},"classes":["kite"]}"#).unwrap_err();
        assert!(e.contains("class of interest"), "{e}");
        let e = card(r#"{"format":"yolov8","input":{"width":64,"height":64},"classes":["car"],"colour":1}"#);
        assert!(e.unwrap_err().contains("colour"));
    }

    #[test]
    fn config_fields_are_checked() {
        let bad = DetectorConfig { threads: 0, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("detector.threads"));
        let bad = DetectorConfig { min_confidence: f32::NAN, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("min_confidence"));
        let missing = DetectorConfig { model: "/nonexistent.onnx".into(), ..Default::default() };
        assert!(matches!(missing.resolve_spec(), Err(ConfigError::ModelMissing(_))));
    }
}
