//! `swarm`: the command line of the ConvCAO swarm — its arguments and the dispatch to the libraries that do
//! the work (`convcao_launcher` for running and inspecting the distributed swarm, `convcao_evaluation` for
//! measuring it).

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use convcao_launcher::launch::{Grow, LaunchOptions, View, launch, rate_phrase, secure};
use convcao_launcher::process::Binaries;
use convcao_launcher::viewer::{ViewOptions, view_run};
use convcao_run_file::{Overrides, SwarmFile};
use std::path::PathBuf;
use std::process::ExitCode;

mod measure;

#[derive(Parser)]
#[command(name = "swarm", version, about = "Launches and inspects ConvCAO swarm runs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the swarm: the launcher's Zenoh router, the sim-server, the coordinator and one agent per UAV as
    /// separate processes on loopback (explicit endpoints, no multicast). Leaves in DIR: swarm.toml (the run's
    /// effective file), run.jsonl (one line per step), agents/, logs/, sim-steps.jsonl (the sim-server's
    /// timeline), summary.json, report.html (the run on one page), j.png, trajectories.png and views/uav-N.png
    /// (each UAV's final view with its detections); with --save, the Rerun recording.
    Run(RunArgs),
    /// Print the run's file with every default filled in (a starting point for --config).
    DefaultConfig,
    /// Make a swarm's certificates for runs across hosts: a new CA (ca.pem, ca.key: keep the key on this host)
    /// and a certificate and key per identity (launcher — also the router's server certificate —, sim,
    /// coordinator, agent-0 … agent-N-1). Point `[zenoh] certs` of the run's file at a copy of the directory on
    /// each host (an agent host needs ca.pem and its own agent-N.pem and agent-N.key only).
    Certs(CertsArgs),
    /// The run's Zenoh router alone, for a swarm spread over hosts: listens on `[zenoh] router` of the run's file
    /// with the run's access-control list, prints each step, and ends after the last step (or Ctrl-C/SIGTERM;
    /// an error after --idle-s without a step). Start the sim-server, the coordinator and the agents on their
    /// hosts with the same file.
    Router(RouterArgs),
    /// Run the distributed swarm (`swarm run`) at growing sizes and compare its steps/s with the rate its own
    /// render and detection times allow on this machine's cores; with each process kind's resident memory.
    /// Writes OUT/scale.json, OUT/scale.md and OUT/scale.png, and each size's run in OUT/n-<n>.
    BenchScale(measure::ScaleArgs),
    /// Print the run's router configuration for `zenohd -c FILE` (the same endpoint, the launcher's TLS files and
    /// the access-control list `swarm router` uses), to run Eclipse Zenoh's own router instead
    ZenohdConfig {
        /// The run's TOML file
        #[arg(long)]
        config: PathBuf,
    },
    /// Everything one agent host needs, in a new directory to copy to it: bin/agent, ONNX Runtime, the detector
    /// model and card, the run's file with paths relative to the bundle, ca.pem and that agent's certificate and
    /// key, and run.sh to start it (`DIR/run.sh` on the host).
    Bundle(BundleArgs),
    /// Recompute every step's J and Δ of a finished run from the detections in its log (DIR/run.jsonl, with
    /// the [coordinator] section of DIR/swarm.toml) and check them against the logged values, bit for bit.
    Replay {
        /// The run directory
        dir: PathBuf,
    },
    /// Write DIR/report.html again from a finished run's summary.json, run.jsonl and pictures: one
    /// self-contained page (summary, J and Δ charts, trajectories, last views, membership, refusals)
    Report {
        /// The run directory
        dir: PathBuf,
    },
    /// A finished run's directory in Rerun, from its logs (no re-run): starts a viewer, or with --save writes
    /// an .rrd (runs `convcao-view replay`)
    View {
        /// The run directory
        dir: PathBuf,
        /// Write the recording here instead of starting a viewer
        #[arg(long)]
        save: Option<PathBuf>,
        /// Also show the simulator's ground truth (`truth/objects`)
        #[arg(long)]
        truth: bool,
    },
    /// Measure the detector on simulator frames of world seeds (cities) not used in training: precision,
    /// recall and mAP@0.5 per class and distance band, confidence calibration; writes DIR/eval.json and a few
    /// pictures of frames with their detections.
    EvalDetector(measure::EvalArgs),
    /// Run the paper's evaluation in-process (the swarm's own agent nodes, coordinator and simulator, no
    /// Zenoh, both cores): a suite (`--suite paper|quick`) or one condition (`--policy … --area … --uavs …
    /// --steps … --seeds …`) against the baselines, resumable; writes per-run logs, final.csv, curves.csv,
    /// summary.json, the figures and REPORT.md into --out.
    Experiment(measure::ExperimentArgs),
}

#[derive(Args)]
struct RunArgs {
    /// The run's TOML file; the options below override it
    #[arg(long)]
    config: Option<PathBuf>,
    /// Number of UAVs (one agent process each)
    #[arg(long)]
    uavs: Option<u32>,
    /// Operational area: 1 (roundabout), 2 (office complex) or 3 (semi-urban district)
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=3))]
    area: Option<u8>,
    /// Steps to run
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of the world and of every agent's random choices
    #[arg(long)]
    seed: Option<u64>,
    /// Router endpoint the launcher listens on and every process connects to, e.g. tls/127.0.0.1:7447
    #[arg(long)]
    router: Option<String>,
    /// No TLS and no access control: any program that reaches the router can fly the UAVs. For debugging only;
    /// by default every link is mutual TLS with certificates the launcher makes for the run (DIR/certs)
    #[arg(long)]
    insecure: bool,
    /// Run directory (must not hold a run already)
    #[arg(long, default_value = "runs/latest")]
    out: PathBuf,
    /// Directory of the sim-server, coordinator and agent binaries [default: beside this executable]
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// No progress bar (for logs and CI)
    #[arg(long)]
    quiet: bool,
    /// Grow the swarm mid-run: launch this many more agents (ids after the run's own) …
    #[arg(long, requires = "add_at_step", value_parser = clap::value_parser!(u32).range(1..=255))]
    add_uavs: Option<u32>,
    /// … once this step is scored
    #[arg(long, requires = "add_uavs")]
    add_at_step: Option<u64>,
    /// Watch the run live in Rerun: start a viewer (`rerun` from `pip install rerun-sdk==0.36.3`;
    /// deploy/scripts/setup-rerun.sh fetches it) fed by a read-only observer process
    #[arg(long)]
    rerun: bool,
    /// Record the run for Rerun in this .rrd file (relative: inside --out); open it with `rerun FILE`
    #[arg(long)]
    save: Option<PathBuf>,
    /// With --rerun or --save: also show the simulator's ground truth (`truth/objects`)
    #[arg(long)]
    truth: bool,
}

#[derive(Args)]
struct BundleArgs {
    /// The agent's id
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..256))]
    agent: u32,
    /// The run's TOML file (secured: a tls/ router)
    #[arg(long)]
    config: PathBuf,
    /// The swarm's certificates (`swarm certs`)
    #[arg(long)]
    certs: PathBuf,
    /// The bundle's directory (must not exist)
    #[arg(long)]
    out: PathBuf,
    /// Directory of the agent binary [default: beside this executable]
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Also the host's own router: `bin/swarm`, the router's certificate and `router.sh`, which starts
    /// `swarm router` on the file's `[zenoh] router`, linked to its `[zenoh] mesh` (a router per host)
    #[arg(long)]
    with_router: bool,
}

#[derive(Args)]
struct RouterArgs {
    /// The run's TOML file
    #[arg(long)]
    config: PathBuf,
    /// The directory of the router's certificate, overriding [zenoh] certs (a systemd unit passes its
    /// credentials directory, %d)
    #[arg(long)]
    certs: Option<PathBuf>,
    /// Fail when no step comes for this long once the run has started, seconds
    #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u64).range(1..=86_400))]
    idle_s: u64,
    /// Allow a plain tcp/ endpoint: a router without TLS and without access control. Without it a tcp/ router
    /// is refused
    #[arg(long)]
    insecure: bool,
}

#[derive(Args)]
struct CertsArgs {
    /// Directory to create them in (must not hold a CA already)
    #[arg(long)]
    out: PathBuf,
    /// Agents to make certificates for (ids 0..N)
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=256))]
    agents: u32,
    /// Address or DNS name the router listens on (repeatable), besides 127.0.0.1 and localhost
    #[arg(long)]
    router_host: Vec<String>,
    /// The run's name, as its file's [run] name: bound into every certificate, so that the router of a run
    /// refuses a member of another run issued by the same CA
    #[arg(long, default_value = "swarm")]
    run: String,
    /// Days the certificates are valid (1 to 3650)
    #[arg(long, default_value_t = convcao_launcher::certs::DEFAULT_VALID_DAYS)]
    valid_days: u32,
    /// Where to write the new CA's private key, to issue more later (mode 0600; not inside --out, which every
    /// process reads). Without it the key is not kept. With --from-ca, the key of that CA to issue with
    #[arg(long)]
    ca_key: Option<PathBuf>,
    /// Issue with this earlier CA (its ca.pem) and its --ca-key instead of a new one: more agents or another
    /// run under the same trust
    #[arg(long, requires = "ca_key")]
    from_ca: Option<PathBuf>,
}

fn main() -> ExitCode {
    convcao_process::main_with("swarm", "warn", || match Cli::parse().command {
        Command::Run(args) => run(args),
        Command::DefaultConfig => {
            print!("{}", SwarmFile::default().to_toml());
            Ok(())
        }
        Command::Replay { dir } => replay(&dir),
        Command::View { dir, save, truth } => view_run(&dir, &ViewOptions { save, truth }),
        Command::Report { dir } => {
            let page = convcao_launcher::launch::rewrite_report(&dir)?;
            println!("wrote {}", page.display());
            Ok(())
        }
        Command::ZenohdConfig { config } => {
            let file = SwarmFile::load(&config)?;
            file.validate().context("invalid run file")?;
            println!("{}", convcao_launcher::router::zenohd_config(&file)?);
            Ok(())
        }
        Command::BenchScale(args) => convcao_evaluation::scale::command(&args.plan()?),
        Command::Router(args) => {
            let mut file = SwarmFile::load(&args.config)?;
            if let Some(certs) = args.certs {
                file.zenoh.certs = Some(certs);
            }
            file.validate().context("invalid run file")?;
            convcao_process::require_secured(&file.zenoh, args.insecure)?;
            let idle = std::time::Duration::from_secs(args.idle_s);
            convcao_process::runtime(1)?.block_on(convcao_launcher::router::route(&file, idle))
        }
        Command::Bundle(args) => {
            let bin_dir = match args.bin_dir {
                Some(d) => d,
                None => std::env::current_exe()?.parent().context("the executable has no directory")?.to_path_buf(),
            };
            let options = convcao_launcher::bundle::BundleOptions {
                config: args.config,
                certs: args.certs,
                agent: args.agent,
                out: args.out,
                bin_dir,
                with_router: args.with_router,
            };
            let run = convcao_launcher::bundle::bundle(&options)?;
            let router = if options.with_router {
                format!("{} & then ", options.out.join("router.sh").display())
            } else {
                String::new()
            };
            println!("agent {} bundled; on its host: {router}{}", options.agent, run.display());
            Ok(())
        }
        Command::Certs(args) => {
            let identities = convcao_process::security::Identity::of_run(args.agents);
            let issue = convcao_launcher::certs::Issue {
                run: &args.run,
                identities: &identities,
                hosts: &args.router_host,
                valid_days: args.valid_days,
                ca: match (&args.from_ca, &args.ca_key) {
                    (Some(pem), Some(key)) => convcao_launcher::certs::Ca::Existing { pem, key },
                    _ => convcao_launcher::certs::Ca::New { key_out: args.ca_key.as_deref() },
                },
            };
            convcao_launcher::certs::issue(&args.out, &issue)?;
            println!(
                "{} certificates for run {:?} and their CA in {}, valid {} days",
                identities.len(),
                args.run,
                args.out.display(),
                args.valid_days
            );
            Ok(())
        }
        Command::EvalDetector(args) => convcao_evaluation::eval_detector::run(&args.options()),
        Command::Experiment(args) => convcao_evaluation::experiment::command::run(&args.options()),
    })
}

fn run(args: RunArgs) -> anyhow::Result<()> {
    let mut file = SwarmFile::load_or_default(args.config.as_deref())?;
    let overrides =
        Overrides { uavs: args.uavs, area: args.area, steps: args.steps, seed: args.seed, router: args.router.clone() };
    overrides.apply(&mut file);
    let issue_certs = secure(&mut file, args.insecure, &args.out)?;
    // Refused before any process starts, with the field named.
    file.validate().context("invalid run file")?;
    file.resolve_model_path()?;
    let bins = match &args.bin_dir {
        Some(d) => Binaries::in_dir(d)?,
        None => Binaries::beside_current_exe()?,
    };
    let out = args.out.clone();
    let runtime = convcao_process::runtime(2)?;
    let grow = args.add_uavs.zip(args.add_at_step).map(|(uavs, at_step)| Grow { uavs, at_step });
    let save = args.save.map(|p| if p.is_relative() { args.out.join(p) } else { p });
    anyhow::ensure!(
        !args.truth || args.rerun || save.is_some(),
        "--truth shows ground truth in the viewer: add --rerun or --save FILE"
    );
    let view = (args.rerun || save.is_some()).then_some(View { spawn: args.rerun, save, truth: args.truth });
    let options = LaunchOptions { file, out: args.out, bins, progress: !args.quiet, issue_certs, grow, view };
    let summary = runtime.block_on(launch(options))?;
    println!(
        "{} steps with {} UAVs on area #{}: J from {:.2} (first {} steps) to {:.2} (last {}), {}, coordination \
         overhead {:.2} ms (median)",
        summary.steps,
        summary.uavs,
        summary.area,
        summary.initial_j,
        summary.steps.min(5),
        summary.final_j,
        summary.steps.min(50),
        rate_phrase(summary.steps_per_s, summary.ideal_steps_per_s, summary.cores),
        summary.coordination_overhead_ms.median
    );
    println!("results in {}: report.html, summary.json, run.jsonl, j.png, trajectories.png, views/", out.display());
    Ok(())
}

fn replay(dir: &std::path::Path) -> anyhow::Result<()> {
    let report = convcao_launcher::replay::replay_dir(dir)?;
    if report.matched() {
        println!(
            "replayed {} steps of {}: J and all {} Δ values matched the log, bit for bit",
            report.steps,
            dir.display(),
            report.deltas
        );
        return Ok(());
    }
    for m in report.mismatches.iter().take(20) {
        println!("step {}: {} logged {} but replays as {}", m.step, m.what, m.logged, m.replayed);
    }
    anyhow::bail!("{} of {} steps' values did not match the log", report.mismatches.len(), report.steps)
}
