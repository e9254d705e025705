//! The `foldsformer` command line: a thin layer over the library crates.

mod sim_cmd;

use clap::{Parser, Subcommand};

/// Foldsformer workbench: cloth simulation, demonstrations, training and evaluation.
#[derive(Debug, Parser)]
#[command(name = "foldsformer", version, about)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The cloth simulator on its own.
    Sim {
        #[command(subcommand)]
        command: sim_cmd::SimCommand,
    },
}

fn main() {
    let args = Args::parse();
    let result = match args.command {
        Command::Sim { command } => sim_cmd::run(command),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}
