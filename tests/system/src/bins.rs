//! Where the feed executables are.
//!
//! Order: `$FEED_BIN_DIR` (tests/run.sh sets it to `target/release` after one
//! `cargo build --release --workspace --all-targets`); the profile directory of the running test or
//! bench itself (so `cargo test --workspace` uses the binaries of the same build); then
//! `<workspace>/target/release` and `<workspace>/target/debug`.

use std::path::PathBuf;

/// The directories searched, in order.
pub fn search_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("FEED_BIN_DIR").filter(|d| !d.is_empty()) {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        // target/<profile>/deps/<test>-<hash> or target/<profile>/<bin>
        for up in exe.ancestors().skip(1).take(2) {
            if up.file_name().is_some_and(|n| n != "deps") {
                dirs.push(up.to_path_buf());
                break;
            }
        }
    }
    let root = crate::workspace_root();
    dirs.push(root.join("target/release"));
    dirs.push(root.join("target/debug"));
    dirs.dedup();
    dirs
}

/// The path of executable `name`, or an error that says how to build it.
pub fn find(name: &str) -> Result<PathBuf, String> {
    let dirs = search_dirs();
    for d in &dirs {
        let p = d.join(name);
        if p.is_file() {
            return Ok(p);
        }
    }
    Err(format!(
        "executable '{name}' not found in {}: build first with `cargo build --release --workspace --all-targets` \
         (or set FEED_BIN_DIR to the directory holding it)",
        dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
    ))
}

/// Like [`find`], panicking with the message (for tests).
pub fn require(name: &str) -> PathBuf {
    find(name).unwrap_or_else(|e| panic!("{e}"))
}
