//! The `skidlab` binary: parse the command line, run the subcommand, print any error once with
//! its cause chain, and exit with the documented code (see `cli::Cli`).

mod app;
mod cli;
mod progress;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match app::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(app::exit_code(&e))
        }
    }
}
