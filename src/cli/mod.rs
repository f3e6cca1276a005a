//! The command line. Turns arguments into calls of the library, prints results and maps errors
//! to exit codes. The only module that prints.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// trackdet: Monte-Carlo forecasts of railway track geometry deterioration under traffic.
#[derive(Debug, Parser)]
#[command(name = "trackdet", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {}

/// Runs the command line with the process arguments.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Command) -> crate::Result<()> {
    match command {}
}
