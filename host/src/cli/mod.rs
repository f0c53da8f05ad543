//! The `deformgen` command line.

mod bench;
mod tasks;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// The bundled assets, next to the workspace root.
const BUNDLED_ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets");

/// deformgen: many physically valid deformable-object demonstrations from one.
#[derive(Debug, Parser)]
#[command(name = "deformgen", version, about)]
struct Cli {
    /// Folder of task, object and demo assets (default: the bundled ones).
    #[arg(long, global = true, env = "DEFORMGEN_ASSETS")]
    assets: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Measure speed.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// List the bundled tasks.
    Tasks,
}

/// Runs the command line and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let assets = cli.assets.unwrap_or_else(|| PathBuf::from(BUNDLED_ASSETS));
    let result = match cli.command {
        Command::Bench(command) => bench::run(&assets, command),
        Command::Tasks => tasks::run(&assets),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
