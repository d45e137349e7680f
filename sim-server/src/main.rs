use clap::Parser;

/// The ConvCAO city simulator (not yet implemented: see the sim-server issue).
#[derive(Parser)]
#[command(version, about)]
struct Cli {}

fn main() -> std::process::ExitCode {
    let _ = Cli::parse();
    eprintln!("sim-server: the simulator is not implemented yet");
    std::process::ExitCode::FAILURE
}
