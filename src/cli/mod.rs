//! The `skidlab` command line, as a library so that a downstream crate gets all of it with its
//! own laws added ([`main_with`]). `main` reads as the pipeline: parse the arguments ([`args`]),
//! resolve them into validated library types and run one subcommand (`commands`), print any
//! error once with its cause chain, exit with the documented code.
//!
//! Nothing in the simulation core depends on this module; it is the only user of `anyhow`.

pub mod args;
mod commands;
mod common;
mod error;
mod export;
mod interrupt;
mod output;
mod prelude;
mod progress;

pub use args::Cli;
pub use error::UsageError;

use crate::registry::Registry;
use args::Command;
use clap::{CommandFactory, FromArgMatches};
use output::errln;
use std::process::ExitCode;

/// The complete skidlab command line with the laws of `registry`: what the `skidlab` binary
/// runs with [`Registry::builtin`], and what a downstream binary runs with its own law added.
/// Parses `std::env::args`, runs the subcommand, prints any error once with its cause chain, and
/// returns the documented exit code (see [`Cli`]).
///
/// ```no_run
/// use skidlab::Registry;
/// fn main() -> std::process::ExitCode {
///     skidlab::cli::main_with(Registry::builtin())
/// }
/// ```
pub fn main_with(registry: Registry) -> ExitCode {
    // `--version` names the revision, compiler and instruction set (known only at run time).
    let long: &'static str = Box::leak(crate::build_info::long_version().into_boxed_str());
    // `--color` must reach clap before it parses (its own errors are coloured too).
    // `args_os`: an argument that is not UTF-8 (a file name) must reach clap, which names it,
    // not panic here.
    let color = color_choice(std::env::args_os().map(|a| a.to_string_lossy().into_owned()));
    let matches = match command(&registry)
        .long_version(long)
        .color(color)
        .try_get_matches()
    {
        Ok(m) => m,
        Err(e) => return clap_exit(&e),
    };
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match dispatch(cli, &registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let kind = error::ErrorKind::of(&e);
            if let error::ErrorKind::Interrupted(_) = kind {
                // Not a failure: what is on disk and how to finish, as it is.
                errln!("{e}");
                return ExitCode::from(kind.exit_code());
            }
            let styled = match color {
                clap::ColorChoice::Always => true,
                clap::ColorChoice::Never => false,
                clap::ColorChoice::Auto => {
                    use std::io::IsTerminal;
                    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
                }
            };
            for line in error_lines(&e) {
                match line.strip_prefix("error:") {
                    // Bold red, as clap's own `error:`.
                    Some(rest) if styled => errln!("\x1b[1;31merror:\x1b[0m{rest}"),
                    _ => errln!("{line}"),
                }
            }
            ExitCode::from(kind.exit_code())
        }
    }
}

/// What clap's own exit does, but with a failed write of `--help` or `--version` (a full
/// device) an error, exit 1: clap's `exit` ignores it and exits 0.
fn clap_exit(e: &clap::Error) -> ExitCode {
    use std::io::Write;
    let printed = e.print().and_then(|()| std::io::stdout().flush());
    match printed {
        Err(err) if !e.use_stderr() => {
            errln!("error: writing to standard output: {err}");
            ExitCode::from(1)
        }
        _ => ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2)),
    }
}

/// The command line, with the registry's law and reference names as the possible values of
/// `simulate --controller` and `--reference`: clap then lists them in `--help`, refuses
/// others with that list, and shell completion offers them (not file names).
fn command(registry: &Registry) -> clap::Command {
    use clap::builder::PossibleValuesParser;
    let laws = registry.controller_names();
    let kinds = registry.reference_kinds();
    Cli::command().mut_subcommand("simulate", |s| {
        s.mut_arg("controller", |a| {
            a.value_parser(PossibleValuesParser::new(laws))
        })
        .mut_arg("reference", |a| {
            a.value_parser(PossibleValuesParser::new(kinds))
        })
    })
}

/// `--color WHEN` (or `--color=WHEN`) from the raw arguments; `auto` honours NO_COLOR.
fn color_choice(args: impl Iterator<Item = String>) -> clap::ColorChoice {
    let args: Vec<String> = args.collect();
    let mut when = None;
    for (i, a) in args.iter().enumerate() {
        if let Some(v) = a.strip_prefix("--color=") {
            when = Some(v.to_string());
        } else if a == "--color" {
            when = args.get(i + 1).cloned();
        }
    }
    match when.as_deref() {
        Some("always") => clap::ColorChoice::Always,
        Some("never") => clap::ColorChoice::Never,
        _ if std::env::var_os("NO_COLOR").is_some() => clap::ColorChoice::Never,
        _ => clap::ColorChoice::Auto,
    }
}

/// The error and its causes, each once: wrappers often repeat their source's text ("…: Read-only
/// file system" caused by "Read-only file system"), which says nothing new.
fn error_lines(e: &anyhow::Error) -> Vec<String> {
    let mut printed = escape_controls(&e.to_string());
    let mut lines = vec![format!("error: {printed}")];
    for cause in e.chain().skip(1) {
        let c = escape_controls(&cause.to_string());
        if !printed.contains(&c) {
            lines.push(format!("  caused by: {c}"));
            printed.push_str(&c);
        }
    }
    lines
}

/// `s` with its control characters escaped (`\u{1b}`), so that a name or path in a message
/// can never move the cursor or clear the terminal; line breaks are kept.
pub(crate) fn escape_controls(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() && c != '\n' {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Run one parsed command line.
fn dispatch(cli: Cli, reg: &Registry) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => commands::simulate::simulate(a, reg),
        Command::Paper(a) => commands::paper::paper(a, reg),
        Command::Run(a) => commands::run::run_experiment(a, reg),
        Command::Plan(a) => commands::plan::plan(a, reg),
        Command::Summarize(a) => commands::summarize::summarize(a, reg),
        Command::Check(a) => commands::check::check(a, reg),
        Command::Report(a) => commands::report::report(a, reg),
        Command::Replay(a) => commands::replay::replay(a, reg),
        Command::Bench(a) => commands::bench::bench(a, reg),
        Command::Design(a) => commands::design::design(a),
        Command::Compare(a) => commands::compare::compare(a),
        Command::Sensitivity(a) => commands::sensitivity::sensitivity(a, reg),
        Command::Completions(a) => {
            let mut script = vec![];
            clap_complete::generate(a.shell, &mut command(reg), "skidlab", &mut script);
            output::write_stdout(&String::from_utf8_lossy(&script))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::from_raw_os_error(30); // EROFS
        #[derive(Debug, thiserror::Error)]
        #[error("out/x/_manifest.json: {source}")]
        struct Wrapped {
            source: std::io::Error,
        }
        let e = anyhow::Error::new(Wrapped { source: io }).context("writing the manifest");
        let lines = error_lines(&e);
        assert_eq!(
            lines,
            vec![
                "error: writing the manifest".to_string(),
                format!(
                    "  caused by: out/x/_manifest.json: {}",
                    std::io::Error::from_raw_os_error(30)
                ),
            ],
            "the OS error appears once"
        );
    }
}
