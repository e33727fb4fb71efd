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
            // Each cause once: wrappers often repeat their source's text ("Read-only file
            // system" twice), which says nothing new.
            let mut printed = e.to_string();
            eprintln!("error: {printed}");
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !printed.contains(&c) {
                    eprintln!("  caused by: {c}");
                    printed.push_str(&c);
                }
            }
            ExitCode::from(app::exit_code(&e))
        }
    }
}
