//! The `skidlab` binary: the library's command line with the built-in laws (see
//! `skidlab::main_with`, which a downstream binary calls with its own).

fn main() -> std::process::ExitCode {
    skidlab::main_with(skidlab::Registry::builtin())
}
