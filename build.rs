//! Records the git commit (when built from a checkout) for `run.json`.
//!
//! git is only read: `GIT_OPTIONAL_LOCKS=0` keeps `git status` from
//! refreshing the index (which would make Cargo think the index changed and
//! run this script, and compile the crate, on every build). The script runs
//! again only when HEAD moves (a commit, a checkout) or a source file
//! changes, so `cargo build --release` followed by `cargo run --release`
//! compiles nothing the second time. Works in linked worktrees, whose HEAD
//! lives outside `.git/`.
use std::path::{Path, PathBuf};
use std::process::Command;

/// The trimmed output of `git ARGS`, if git ran and succeeded.
fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .env("GIT_OPTIONAL_LOCKS", "0")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
}

/// Asks Cargo to rerun when `path` changes. Only existing paths: Cargo
/// reruns the script on every build while a watched path is missing.
fn watch(path: &Path) {
    if path.exists() {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=build.rs");
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_default();
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let value = if commit.is_empty() {
        String::new()
    } else if dirty {
        format!("{commit}-dirty")
    } else {
        commit
    };
    println!("cargo:rustc-env=CELLAGG_GIT_COMMIT={value}");
    let git_dir = git(&["rev-parse", "--absolute-git-dir"]).map(PathBuf::from);
    let common =
        git(&["rev-parse", "--path-format=absolute", "--git-common-dir"]).map(PathBuf::from);
    if let (Some(git_dir), Some(common)) = (git_dir, common) {
        let head = git_dir.join("HEAD");
        watch(&head);
        // Every commit in this checkout appends to HEAD's reflog.
        watch(&git_dir.join("logs/HEAD"));
        if let Some(branch) = std::fs::read_to_string(&head)
            .ok()
            .and_then(|h| h.trim().strip_prefix("ref: ").map(str::to_string))
        {
            watch(&common.join(branch));
        }
    }
}
