//! `sim-server dataset`: labelled frames for training a detector, with a progress bar.

use crate::ImageArgs;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct DatasetArgs {
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    frames: u32,
    #[command(flatten)]
    image: ImageArgs,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &DatasetArgs) -> anyhow::Result<()> {
    let spec = args.image.spec()?;
    let bar = ProgressBar::new(args.frames as u64).with_style(
        ProgressStyle::with_template("[{elapsed_precise}] [{bar:30}] {pos}/{len} frames  {per_sec}  eta {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    let labels = convcao_sim_server::dataset::export(args.seed, args.frames, spec, &args.out, |done, _| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("cannot write the dataset into {}", args.out.display()))?;
    bar.finish_and_clear();
    println!("wrote {} frames with {labels} labels into {}", args.frames, args.out.display());
    Ok(())
}
