//! The binary's half: clap arguments ([`args`]), validated configurations ([`config`]),
//! exit codes ([`exit`]), progress bars ([`progress`]), signal handling ([`interrupt`]),
//! what is printed ([`print`]) and the commands. The library prints nothing.

mod args;
mod commands;
mod config;
mod exit;
mod interrupt;
mod print;
mod progress;
mod solve;
mod train;

use args::{Cli, Command, ScenarioCommand};
use clap::Parser;
use std::process::ExitCode;

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install(match &cli.command {
        Command::Run(_) | Command::Generate(_) | Command::Train(_) => interrupt::Writes::Folder,
        _ => interrupt::Writes::Files,
    });
    let result = match &cli.command {
        Command::Run(a) => commands::run(a),
        Command::Generate(a) => commands::generate(a),
        Command::Train(a) => train::train(a),
        Command::Eval(a) => train::eval(a),
        Command::Solve(a) => solve::solve(a),
        Command::Bench(a) => commands::bench(a),
        Command::View(a) => commands::view(a),
        Command::Scenarios => commands::scenarios(),
        Command::Scenario {
            what: ScenarioCommand::Show { name },
        } => commands::show(name),
    };
    match result {
        Ok(code) => code.into(),
        Err(e) => exit::report(&e),
    }
}
