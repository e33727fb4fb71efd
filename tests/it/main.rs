//! The integration tests, one binary (one link against the library and its dependencies,
//! instead of one per file): each file is a module, named as the file was when it was its own
//! test crate, so `cargo test --test it determinism::` runs what `--test determinism` ran.

mod adaptive;
mod architecture;
mod cli;
mod cli_sweep;
mod closed_loop;
mod common;
mod custom_controller;
mod determinism;
/// The example's third law (`examples/custom_controller.rs`), for the tests of the extension
/// point and of the shipped experiment file that uses it.
#[allow(dead_code)]
#[path = "../../examples/custom_controller.rs"]
mod example_law;
mod experiment_errors;
mod failure_rules;
mod formats;
mod fuzz_experiment;
mod gain_axes;
mod hostile_handled;
mod hostile_inputs;
mod hostile_regressions;
mod hostile_verdicts;
mod integrity;
mod machine_formats;
mod overnight;
mod rare_event;
mod references;
mod replay;
mod report;
mod schemas;
mod search_integrity;
mod sensitivity;
mod summary;
mod sweep;
mod trace_integrity;
mod worst_case;
