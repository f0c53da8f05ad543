//! The `deformgen` command: the only crate that knows the command line
//! (clap) and the progress bars (indicatif). The library's modules are
//! brought to this crate's root, so `crate::pipeline::...` reads as it
//! does in the library.

#[cfg(feature = "bench")]
mod bench;
mod cli;

use deformgen::{
    analysis, episode, error, eval, experiment, fidelity, io, ipc, names, pipeline, plugin, policy,
    render, serve, sim, task, train,
};

fn main() -> std::process::ExitCode {
    cli::main()
}
