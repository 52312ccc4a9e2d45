//! Minimal command line for the network stage: `train` and `eval` (the full CLI wires the
//! same argument structs).

use clap::{Parser, Subcommand};
use preselect::nn::cli::{EvalArgs, TrainArgs, run_eval, run_train};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Neural inverse kinematics trained on preselected Monte-Carlo data"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train networks on a dataset.csv (or fine-tune one near a path).
    Train(TrainArgs),
    /// Evaluate a network on a scenario's path (SPEC 9 table).
    Eval(EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Train(a) => run_train(a),
        Command::Eval(a) => run_eval(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(if preselect::nn::is_bad_input(&e) {
                2
            } else {
                1
            })
        }
    }
}
