//! Records the git revision of the build (for sweep manifests) when built from a checkout.
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    if let Ok(out) = Command::new("git")
        .args(["describe", "--always", "--abbrev=12"])
        .output()
    {
        if out.status.success() {
            let rev = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if !rev.is_empty() {
                println!("cargo:rustc-env=SKIDLAB_GIT_REVISION={rev}");
            }
        }
    }
}
