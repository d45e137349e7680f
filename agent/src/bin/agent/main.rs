//! The agent process of the ConvCAO swarm, and its detector tools.

mod eval_detector;
mod run;

use clap::{Args, Parser, Subcommand};
use convcao_agent::detect::DetectorConfig;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "agent", version, about = "A ConvCAO UAV agent: detection, 3-D localisation and Algorithm 2")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly one UAV of the swarm: detect, localise, publish detections, take Δ_i, decide and command the next
    /// pose, every step, over Zenoh.
    Run(run::RunArgs),
    /// Measure the detector on simulator frames of world seeds (cities) not used in training: precision,
    /// recall and mAP@0.5 per class and distance band, confidence calibration; writes DIR/eval.json and a few
    /// pictures of frames with their detections.
    EvalDetector(eval_detector::EvalArgs),
}

/// Which detector to run.
#[derive(Args, Debug, Clone)]
pub struct DetectorArgs {
    /// The .onnx model; its card is the .json beside it [default: the bundled simdet-v1]
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// ONNX Runtime threads (1..=64)
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// ONNX Runtime library, when not in target/onnxruntime or ORT_DYLIB_PATH
    #[arg(long)]
    pub onnxruntime: Option<PathBuf>,
}

impl DetectorArgs {
    pub fn config(&self, min_confidence: f32) -> DetectorConfig {
        let mut c = DetectorConfig { threads: self.threads, min_confidence, ..Default::default() };
        if let Some(m) = &self.model {
            c.model = m.clone();
        }
        c.onnxruntime = self.onnxruntime.clone();
        c
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,ort=warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let result = match Cli::parse().command {
        Command::Run(args) => run::run(&args),
        Command::EvalDetector(args) => eval_detector::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent: {e}");
            ExitCode::FAILURE
        }
    }
}
