//! Records the commit the binary is built from, so benchmark results name
//! it wherever the binary runs (e.g. carried to a machine with a GPU). A
//! build from sources that differ from that commit (`src`, the manifests,
//! this file) is marked `-dirty`, so that figures never name a commit
//! whose code they did not run.

use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let commit = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    // `git diff --quiet` exits 1 when the sources differ from HEAD.
    let dirty = !commit.is_empty()
        && Command::new("git")
            .args(["diff", "--quiet", "HEAD", "--"])
            .args(["src", "Cargo.toml", "Cargo.lock", "build.rs"])
            .status()
            .is_ok_and(|s| s.code() == Some(1));
    let suffix = if dirty { "-dirty" } else { "" };
    println!("cargo:rustc-env=JOSTLE_COMMIT={commit}{suffix}");
}
