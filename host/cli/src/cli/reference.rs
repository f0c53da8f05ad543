//! `docs/cli.md`: every command's `--help`, generated from the clap
//! definitions, so that the reference cannot drift from the binary (a
//! test compares the file with what this gives).

use clap::CommandFactory;

use super::Cli;

/// The markdown reference of every command and subcommand, in the order
/// `--help` lists them; environment values are hidden so that the text is
/// the same on every machine.
pub fn markdown() -> String {
    let mut root = Cli::command();
    root.build();
    let mut out = String::from(
        "# Command-line reference\n\n\
         Generated from the binary's own definitions: each command's `--help`.\n\
         Regenerate with `DEFORMGEN_WRITE_CLI_DOCS=1 cargo test -p deformgen-cli --bin deformgen cli_reference`.\n",
    );
    section(&mut root, "deformgen", &mut out);
    out
}

/// Appends `command`'s help under `path`, then each visible subcommand's.
fn section(command: &mut clap::Command, path: &str, out: &mut String) {
    let mut plain = command
        .clone()
        .mut_args(|arg| arg.hide_env_values(true))
        .bin_name(path);
    let help = plain.render_long_help().to_string();
    out.push_str(&format!(
        "\n## `{path}`\n\n```text\n{}\n```\n",
        help.trim_end()
    ));
    let names: Vec<String> = command
        .get_subcommands()
        .filter(|sub| !sub.is_hide_set() && sub.get_name() != "help")
        .map(|sub| sub.get_name().to_string())
        .collect();
    for name in names {
        if let Some(sub) = command.find_subcommand_mut(&name) {
            section(sub, &format!("{path} {name}"), out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed reference, beside the workspace root.
    const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/cli.md");

    #[test]
    #[cfg(feature = "bench")]
    fn cli_reference_is_what_clap_generates() {
        let generated = markdown();
        if std::env::var_os("DEFORMGEN_WRITE_CLI_DOCS").is_some() {
            std::fs::write(FILE, &generated).unwrap();
        }
        let committed = std::fs::read_to_string(FILE).unwrap_or_default();
        assert!(
            committed == generated,
            "docs/cli.md is out of date with the commands' definitions: run \
             `DEFORMGEN_WRITE_CLI_DOCS=1 cargo test -p deformgen-cli --bin deformgen cli_reference` and commit it"
        );
    }

    #[test]
    fn every_visible_command_has_a_section() {
        let text = markdown();
        for name in ["generate", "experiment", "eval", "bench physics", "train"] {
            let heading = format!("## `deformgen {name}`");
            if name.starts_with("bench") && !cfg!(feature = "bench") {
                continue;
            }
            assert!(text.contains(&heading), "{heading} missing");
        }
        assert!(
            !text.contains("hold-after"),
            "hidden test hooks stay hidden"
        );
    }
}
