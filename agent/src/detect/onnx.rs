//! The [`Detector`] backed by an ONNX model through ONNX Runtime: letterbox, run, decode the layout the model
//! card names, map boxes back to the image, per-class NMS over the classes of interest.

use super::letterbox::Letterbox;
use super::model::{DetectorConfig, ModelSpec};
use super::nms::non_max_suppression;
use super::yolo::{self, ModelFormat, View};
use super::{BoxDetection, Detector, DetectorError};
use convcao_proto::ClassId;
use convcao_proto::messages::MAX_DETECTIONS;
use ort::session::Session;
use ort::value::TensorRef;

pub struct OnnxDetector {
    session: Session,
    spec: ModelSpec,
    classes: Vec<Option<ClassId>>,
    config: DetectorConfig,
    input_names: Vec<String>,
    output_names: Vec<String>,
    input: Vec<f32>,
}

fn model_error(config: &DetectorConfig, what: impl std::fmt::Display) -> DetectorError {
    DetectorError::Model(format!("{}: {what}", config.model.display()))
}

impl OnnxDetector {
    /// Loads ONNX Runtime (once per process), the model card and the model, and checks that the graph's inputs
    /// and outputs agree with the card.
    pub fn load(config: &DetectorConfig) -> Result<Self, DetectorError> {
        config.validate()?;
        let spec = config.resolve_spec()?;
        let env = super::runtime::environment(config.onnxruntime.as_deref())?;
        let err = |e: ort::Error| model_error(config, e);
        let session = Session::builder(&env)
            .map_err(err)?
            .with_intra_threads(config.threads)
            .map_err(|e| model_error(config, e))?
            .with_inter_threads(1)
            .map_err(|e| model_error(config, e))?
            .commit_from_file(&config.model)
            .map_err(|e| model_error(config, format!("not a loadable ONNX model ({e})")))?;
        let input_names: Vec<String> = session.inputs().iter().map(|i| i.name().to_string()).collect();
        let output_names: Vec<String> = session.outputs().iter().map(|o| o.name().to_string()).collect();
        let (want_in, want_out) = match spec.format {
            ModelFormat::Yolov8 | ModelFormat::Yolov5 => (1, 1),
            ModelFormat::Yolov3Zoo => (2, 3),
        };
        if input_names.len() != want_in || output_names.len() < want_out {
            return Err(model_error(
                config,
                format!(
                    "{:?} expects {want_in} input(s) and {want_out} output(s); the graph has inputs {input_names:?} and outputs {output_names:?}",
                    spec.format
                ),
            ));
        }
        if let Some(shape) = session.inputs()[0].dtype().tensor_shape() {
            let (w, h) = (spec.input.width as i64, spec.input.height as i64);
            let fits =
                shape.len() == 4 && [1, 3, h, w].iter().zip(shape.iter()).all(|(want, got)| *got < 0 || got == want);
            if !fits {
                return Err(model_error(
                    config,
                    format!("input shape {:?}, but the card says [1, 3, {h}, {w}]", &**shape),
                ));
            }
        }
        let classes = spec.class_map();
        Ok(Self { session, spec, classes, config: config.clone(), input_names, output_names, input: Vec::new() })
    }

    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }
}

impl Detector for OnnxDetector {
    fn detect(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<BoxDetection>, DetectorError> {
        let expected = width as usize * height as usize * 3;
        if rgb.len() != expected || width == 0 || height == 0 {
            return Err(DetectorError::BadImage { got: rgb.len(), expected, width, height });
        }
        let (iw, ih) = (self.spec.input.width, self.spec.input.height);
        let lb = Letterbox::new((width, height), (iw, ih));
        lb.apply(rgb, self.spec.pad_value, &mut self.input);
        let shape = [1usize, 3, ih as usize, iw as usize];
        let run_err = |e: ort::Error| DetectorError::Model(format!("inference failed: {e}"));
        let image = TensorRef::from_array_view((shape, &self.input[..])).map_err(run_err)?;
        let min = self.config.min_confidence;
        let classes = &self.classes;
        let layout = |e: yolo::LayoutError| DetectorError::Model(e.to_string());
        let found = match self.spec.format {
            ModelFormat::Yolov8 | ModelFormat::Yolov5 => {
                let out = self.session.run(ort::inputs![self.input_names[0].as_str() => image]).map_err(run_err)?;
                let (s, data) = out[self.output_names[0].as_str()].try_extract_tensor::<f32>().map_err(run_err)?;
                let shape: Vec<usize> = s.iter().map(|d| *d as usize).collect();
                let view = View { shape: &shape, data };
                if self.spec.format == ModelFormat::Yolov8 {
                    yolo::decode_v8(view, classes, min).map_err(layout)?
                } else {
                    yolo::decode_v5(view, classes, min).map_err(layout)?
                }
            }
            ModelFormat::Yolov3Zoo => {
                // The input size as the "original" shape: boxes come back in input pixels, unmapped below.
                let size = [ih as f32, iw as f32];
                let image_shape = TensorRef::from_array_view(([1usize, 2], &size[..])).map_err(run_err)?;
                let out = self
                    .session
                    .run(ort::inputs![
                        self.input_names[0].as_str() => image,
                        self.input_names[1].as_str() => image_shape,
                    ])
                    .map_err(run_err)?;
                let dims = |s: &ort::value::Shape| s.iter().map(|d| *d as usize).collect::<Vec<usize>>();
                let (bs, boxes) = out[self.output_names[0].as_str()].try_extract_tensor::<f32>().map_err(run_err)?;
                let (ss, scores) = out[self.output_names[1].as_str()].try_extract_tensor::<f32>().map_err(run_err)?;
                let (is, indices) = out[self.output_names[2].as_str()].try_extract_tensor::<i32>().map_err(run_err)?;
                let (bs, ss, is) = (dims(bs), dims(ss), dims(is));
                yolo::decode_v3_zoo(
                    View { shape: &bs, data: boxes },
                    View { shape: &ss, data: scores },
                    View { shape: &is, data: indices },
                    classes,
                    min,
                )
                .map_err(layout)?
            }
        };
        let mapped: Vec<BoxDetection> =
            found.into_iter().map(|b| BoxDetection { bbox: lb.unmap(b.bbox), ..b }).collect();
        let mut kept = non_max_suppression(&mapped, &ClassId::OF_INTEREST, min, self.config.nms_iou);
        kept.truncate(MAX_DETECTIONS);
        Ok(kept)
    }
}
