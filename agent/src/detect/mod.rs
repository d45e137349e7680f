//! From an image to 3-D detections: a [`Detector`] finds boxes with a class and a confidence; [`nms`] keeps
//! the best of overlapping boxes per class; [`localise`] lifts each box to a world point with the depth image.
//!
//! The ONNX backend ([`onnx::OnnxDetector`]) runs any model whose card ([`model::ModelSpec`]) names one of the
//! [`yolo`] output layouts, after [`letterbox`] pre-processing; [`runtime`] finds ONNX Runtime itself.

pub mod eval;
pub mod letterbox;
pub mod localise;
pub mod model;
pub mod nms;
pub mod onnx;
pub mod runtime;
pub mod yolo;

use convcao_proto::ClassId;
use thiserror::Error;

pub use model::{DetectorConfig, ModelSpec};
pub use onnx::OnnxDetector;

/// A detected box in pixel coordinates: [x0, y0, x1, y1), x to the right, y down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxDetection {
    pub class: ClassId,
    pub confidence: f32,
    pub bbox: [f32; 4],
}

impl BoxDetection {
    pub fn area(&self) -> f32 {
        (self.bbox[2] - self.bbox[0]).max(0.0) * (self.bbox[3] - self.bbox[1]).max(0.0)
    }
}

#[derive(Debug, Error)]
pub enum DetectorError {
    #[error("image of {got} bytes, expected {expected} for {width}x{height} RGB")]
    BadImage { got: usize, expected: usize, width: u32, height: u32 },
    #[error("model: {0}")]
    Model(String),
    #[error(transparent)]
    Config(#[from] model::ConfigError),
    #[error(transparent)]
    Runtime(#[from] runtime::RuntimeError),
}

/// Anything that finds objects of interest in an RGB image (row-major, 3 bytes per pixel).
pub trait Detector {
    fn detect(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<BoxDetection>, DetectorError>;
}
