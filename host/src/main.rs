//! The `deformgen` command.

fn main() -> std::process::ExitCode {
    deformgen::cli::main()
}
