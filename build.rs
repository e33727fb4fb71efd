//! Records the build's provenance for `--version`, manifests and part metadata: the git revision
//! (with `-dirty` where the tree was modified), the rustc version and the target triple.
use std::process::Command;

fn main() {
    for p in [
        ".git/HEAD",
        ".git/refs/heads",
        ".git/index",
        "src",
        "Cargo.toml",
        "Cargo.lock",
    ] {
        println!("cargo:rerun-if-changed={p}");
    }
    let run = |cmd: &str, args: &[&str]| -> Option<String> {
        let out = Command::new(cmd).args(args).output().ok()?;
        let s = String::from_utf8_lossy(&out.stdout).trim().to_string();
        (out.status.success() && !s.is_empty()).then_some(s)
    };
    if let Some(rev) = run("git", &["describe", "--always", "--abbrev=12", "--dirty"]) {
        println!("cargo:rustc-env=SKIDLAB_GIT_REVISION={rev}");
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    if let Some(v) = run(&rustc, &["--version"]) {
        println!("cargo:rustc-env=SKIDLAB_RUSTC_VERSION={v}");
    }
    if let Ok(t) = std::env::var("TARGET") {
        println!("cargo:rustc-env=SKIDLAB_TARGET={t}");
    }
}
