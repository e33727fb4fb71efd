//! The `skidlab` binary: the library's command line with the built-in laws (see
//! `skidlab::cli::main_with`, which a downstream binary calls with its own).

fn main() -> std::process::ExitCode {
    skidlab::cli::main_with(skidlab::Registry::builtin())
}
