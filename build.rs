// The build's identity for dataset provenance (manifest.json, Parquet metadata, card):
// the git commit through the `git` command line (vergen-gitcl: no libgit2 or gix build),
// the rustc version and the target triple, and whether the sources built differ from that
// commit (MORPHGEN_GIT_DIRTY: "true", "false", or unset outside a git checkout).
use std::process::Command;
use vergen_gitcl::{Cargo, Emitter, Gitcl, Rustc};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let git = Gitcl::builder().sha(false).commit_timestamp(true).build();
    let rustc = Rustc::builder().semver(true).build();
    let cargo = Cargo::builder().target_triple(true).build();
    Emitter::default().add_instructions(&git)?.add_instructions(&rustc)?.add_instructions(&cargo)?.emit()?;
    // vergen watches HEAD only; in a linked worktree HEAD names the branch and a commit
    // moves the branch's ref in the common git folder, so the commit would go stale.
    let git_out = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    if let Some(head_ref) = git_out(&["rev-parse", "--symbolic-full-name", "HEAD"]).filter(|r| r.starts_with("refs/")) {
        for p in [head_ref.as_str(), "packed-refs"] {
            if let Some(path) = git_out(&["rev-parse", "--git-path", p]).filter(|p| std::path::Path::new(p).exists()) {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    // Only what goes into the binary counts: an edited doc or test does not change a row.
    // Cargo reruns this script when any of these changes, so the flag follows the edits.
    const SOURCES: [&str; 4] = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];
    for p in SOURCES {
        println!("cargo:rerun-if-changed={p}");
    }
    let mut status = vec!["status", "--porcelain", "--untracked-files=normal", "--"];
    status.extend(SOURCES);
    if let Some(changes) = git_out(&status) {
        println!("cargo:rustc-env=MORPHGEN_GIT_DIRTY={}", !changes.is_empty());
    }
    Ok(())
}
