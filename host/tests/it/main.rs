//! The host's integration tests, one module a concern, linked into one
//! binary (the fuzz targets keep their own, `fuzz/`). Run one module's
//! tests with `cargo test -p deformgen --test it MODULE::`.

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
