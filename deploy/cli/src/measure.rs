//! The measuring commands' arguments (`swarm experiment`, `swarm bench-scale`, `swarm eval-detector`), turned
//! into `convcao_evaluation`'s options.

use clap::Args;
use convcao_agent::detect::DetectorConfig;
use convcao_agent::peers::Neighbourhood;
use convcao_evaluation::eval_detector::EvalOptions;
use convcao_evaluation::experiment::command::{ExperimentOptions, parse_seeds};
use convcao_evaluation::experiment::suite::Suite;
use convcao_evaluation::scale::{ScaleMode, ScalePlan, parse_grow};
use convcao_in_process::Policy;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// A named suite: `paper` (the paper's figures, hours of CPU), `quick` (every figure in minutes) or
    /// `comm-range` (the decentralised swarm against the radio range between UAVs, 480 runs, about two hours
    /// of both cores)
    #[arg(long, conflicts_with = "policy", value_parser = clap::value_parser!(Suite))]
    suite: Option<Suite>,
    /// A single condition instead of a suite: this policy on --area with --uavs for --steps over --seeds
    #[arg(long, required_unless_present = "suite", value_parser = clap::value_parser!(Policy))]
    policy: Option<Policy>,
    /// Operational area of the single condition
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=3))]
    area: u8,
    /// UAVs of the single condition
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=64))]
    uavs: u32,
    /// Steps of the single condition
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    steps: u64,
    /// Seeds of the single condition, e.g. 0,1,2 or 0..10
    #[arg(long, default_value = "0..10", value_parser = seed_list)]
    seeds: SeedList,
    /// The run file every run starts from (its [run] section is set per run); default: the defaults
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory; finished runs in it are not run again
    #[arg(long)]
    out: PathBuf,
    /// An earlier suite's j.csv: take the runs of the baselines (stay, random walk, semi-exhaustive, ConvCAO in
    /// the paper's form) from it instead of flying them again, once each one's first seed, flown again, gives the
    /// same J(k) bit for bit (one differing step stops the run: the code flies that baseline differently now).
    /// --out remembers it: resuming that directory without --reuse is refused rather than flying them all
    #[arg(long)]
    reuse: Option<PathBuf>,
    /// An earlier experiment's j.csv (or its output directory): pair every condition's runs with its runs there,
    /// seed by seed (the same condition; for a single condition without one, the one other policy there on the
    /// same area and swarm size), and print the means, the seeds won and lost, the median per-seed ratio and the
    /// sign test's p-value (also in against.json; every seed's pair in against.png)
    #[arg(long)]
    against: Option<PathBuf>,
    /// Whose reports each agent scores with in the decentralised policy: `connected` (the UAVs linked to it by
    /// a chain of detections that can match; the run file's default), `matching` (only those whose detections
    /// can match its own) or `everyone`; sets [coordination] neighbours
    #[arg(long, value_parser = neighbourhood)]
    neighbours: Option<Neighbourhood>,
    /// Radio range between UAVs in the decentralised policy, metres (3-D): an agent hears nothing of a UAV
    /// farther away; sets [coordination] comm_range_m (default: unlimited)
    #[arg(long, value_parser = comm_range)]
    comm_range_m: Option<f64>,
    /// Worker threads, one run each at a time
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    workers: u64,
    /// No progress bar
    #[arg(long)]
    quiet: bool,
}

/// `--seeds`: a list of seeds.
#[derive(Debug, Clone)]
struct SeedList(Vec<u64>);

fn seed_list(s: &str) -> Result<SeedList, String> {
    parse_seeds(s).map(SeedList)
}

fn neighbourhood(s: &str) -> Result<Neighbourhood, String> {
    match s {
        "matching" => Ok(Neighbourhood::Matching),
        "connected" => Ok(Neighbourhood::Connected),
        "everyone" => Ok(Neighbourhood::Everyone),
        _ => Err(format!("{s:?} is not a neighbourhood: matching, connected or everyone")),
    }
}

fn comm_range(s: &str) -> Result<f64, String> {
    let r: f64 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if r.is_finite() && (0.1..=1e6).contains(&r) { Ok(r) } else { Err(format!("{r} m is outside 0.1..=1000000")) }
}

impl ExperimentArgs {
    pub fn options(&self) -> ExperimentOptions {
        ExperimentOptions {
            suite: self.suite,
            policy: self.policy,
            area: self.area,
            uavs: self.uavs,
            steps: self.steps,
            seeds: self.seeds.0.clone(),
            config: self.config.clone(),
            out: self.out.clone(),
            reuse: self.reuse.clone(),
            against: self.against.clone(),
            neighbours: self.neighbours,
            comm_range_m: self.comm_range_m,
            workers: self.workers as usize,
            quiet: self.quiet,
        }
    }
}

/// `swarm bench-scale`.
#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// Swarm sizes, e.g. 2,4,8,16,32,64
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32,64",
          value_parser = clap::value_parser!(u32).range(1..=256))]
    pub sizes: Vec<u32>,
    /// Steps per size (the first few include start-up and are not in steps/s)
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(5..=100_000))]
    pub steps: u64,
    /// … and at least this many UAV-steps per size, so that a small swarm runs long enough for a steady rate
    /// (640: 160 steps of 4 UAVs, 40 of 16); 0 for exactly --steps everywhere
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    pub min_uav_steps: u64,
    /// From this many UAVs on, fly area #3 (the largest); below, area #1
    #[arg(long, default_value_t = 8)]
    pub large_from: u32,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory for the runs (OUT/n-<n>) and the results (scale.json, scale.md, scale.png); must not hold them
    #[arg(long)]
    pub out: PathBuf,
    /// Run the swarms without TLS and access control (measures what security costs at scale)
    #[arg(long)]
    pub insecure: bool,
    /// Send the frames over the links even on this host, not through Zenoh's shared memory (measures what it
    /// saves)
    #[arg(long)]
    pub no_shared_memory: bool,
    /// After the sizes, a run that grows mid-run, START+MORE@STEP (over area #3, --steps steps); "none" for
    /// none
    #[arg(long, default_value = "64+16@20", value_parser = grow_arg)]
    pub grow: GrowArg,
    /// Modes of coordination to fly each size in: central, decentralised (the connected neighbourhood),
    /// decentralised-matching, decentralised-everyone, e.g. central,decentralised (the table of what each agent
    /// receives compares them size by size); the growing run flies the first
    #[arg(long, value_delimiter = ',', default_value = "central", value_parser = ScaleMode::parse)]
    pub modes: Vec<ScaleMode>,
}

/// `--grow`: a growing run, or none.
#[derive(Debug, Clone, Copy)]
pub struct GrowArg(Option<(u32, u32, u64)>);

fn grow_arg(s: &str) -> Result<GrowArg, String> {
    parse_grow(s).map(GrowArg)
}

impl ScaleArgs {
    /// The plan, run by this executable (`swarm run` at each size).
    pub fn plan(&self) -> anyhow::Result<ScalePlan> {
        Ok(ScalePlan {
            sizes: self.sizes.clone(),
            steps: self.steps,
            min_uav_steps: self.min_uav_steps,
            large_from: self.large_from,
            seed: self.seed,
            out: self.out.clone(),
            swarm: std::env::current_exe()?,
            insecure: self.insecure,
            no_shared_memory: self.no_shared_memory,
            grow: self.grow.0,
            modes: self.modes.clone(),
        })
    }
}

/// Which detector to run.
#[derive(Args, Debug, Clone)]
struct DetectorArgs {
    /// The .onnx model; its card is the .json beside it [default: the bundled simdet-v1]
    #[arg(long)]
    model: Option<PathBuf>,
    /// ONNX Runtime threads (1..=64)
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// ONNX Runtime library, when not in target/onnxruntime or ORT_DYLIB_PATH
    #[arg(long)]
    onnxruntime: Option<PathBuf>,
}

impl DetectorArgs {
    fn config(&self, min_confidence: f32) -> DetectorConfig {
        let mut c = DetectorConfig { threads: self.threads, min_confidence, ..Default::default() };
        if let Some(m) = &self.model {
            c.model = m.clone();
        }
        c.onnxruntime = self.onnxruntime.clone();
        c
    }
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// World seeds (each a different city) to evaluate on, comma-separated; keep them apart from the training
    /// seeds in the model card
    #[arg(long, value_delimiter = ',', required = true)]
    seeds: Vec<u64>,
    /// Frames per seed
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: u32,
    /// Output directory for eval.json and the pictures
    #[arg(long)]
    out: PathBuf,
    /// Image width, pixels
    #[arg(long, default_value_t = 320, value_parser = clap::value_parser!(u32).range(16..=1024))]
    width: u32,
    /// Image height, pixels
    #[arg(long, default_value_t = 240, value_parser = clap::value_parser!(u32).range(16..=1024))]
    height: u32,
    /// Lowest confidence kept for the precision-recall curve
    #[arg(long, default_value_t = 0.05)]
    min_confidence: f32,
    /// Confidence at which precision and recall are reported (the agent's operating point)
    #[arg(long, default_value_t = 0.3)]
    operating_threshold: f32,
    /// Frames drawn with their detections into DIR/detections-NN.png
    #[arg(long, default_value_t = 6)]
    pictures: u32,
    #[command(flatten)]
    detector: DetectorArgs,
}

impl EvalArgs {
    pub fn options(&self) -> EvalOptions {
        EvalOptions {
            seeds: self.seeds.clone(),
            frames: self.frames,
            out: self.out.clone(),
            width: self.width,
            height: self.height,
            detector: self.detector.config(self.min_confidence),
            operating_threshold: self.operating_threshold,
            pictures: self.pictures,
        }
    }
}
