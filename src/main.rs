//! The `skidlab` binary: parse the command line, run the subcommand, print any error once with
//! its cause chain, and exit with the documented code (see `cli::Cli`).

mod app;
mod cli;
mod interrupt;
mod progress;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match app::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            for line in error_lines(&e) {
                eprintln!("{line}");
            }
            ExitCode::from(app::exit_code(&e))
        }
    }
}

/// The error and its causes, each once: wrappers often repeat their source's text ("…: Read-only
/// file system" caused by "Read-only file system"), which says nothing new.
fn error_lines(e: &anyhow::Error) -> Vec<String> {
    let mut printed = e.to_string();
    let mut lines = vec![format!("error: {printed}")];
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !printed.contains(&c) {
            lines.push(format!("  caused by: {c}"));
            printed.push_str(&c);
        }
    }
    lines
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
