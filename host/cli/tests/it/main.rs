//! The integration tests of the binary and the library under it, one
//! module a concern, linked into one binary (the fuzz targets keep their
//! own, `fuzz/`). They live in the binary's package because Cargo gives
//! the binary's path to its own package's tests only. Run one module's
//! tests with `cargo test -p deformgen-cli --test it MODULE::`.

mod cli;
mod common;
mod experiment;
mod fidelity;
mod generate;
mod layers;
mod lerobot;
mod plugin_processes;
mod plugins;
mod policy;
mod ray_launcher;
mod render;
mod serve;
mod strategies;
mod train;
mod warps;
