//! feed_system_tests: the system tests and benchmarks of the feed axis. They start the REAL
//! executables (`feed_plant_sim`, `feed_controller`, …) as separate processes on their own
//! ROS_DOMAIN_ID and talk to them over DDS from a ros2-client peer, comparing what they do with
//! `feed_sim`'s library run of the same setup.
//!
//! - [`bins`]: where the executables are (`FEED_BIN_DIR`, else this build's own target directory,
//!   else `<workspace>/target/release`, then `target/debug`).
//! - [`process`]: a started node, stopped with SIGINT (then killed) when dropped, its output kept
//!   in a log file that failure messages quote.
//! - [`peer`]: the test's own ROS 2 node (ros2-client): typed subscriptions that record every
//!   message, publishers, matched-count waits, and a client of the six parameter services.
//! - [`stats`]: the plant's `stats_file` JSON.
//! - [`network`]: a private network namespace (loopback only) for the real-time runs.
//! - [`readme`]: the README's generated sections (parameter tables, topics table).

pub mod bins;
pub mod network;
pub mod peer;
pub mod process;
pub mod readme;
pub mod rig;
pub mod stats;

use std::path::{Path, PathBuf};

/// The workspace root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("workspace root")
}

/// The paper's params file, given to both nodes as feed_sim applies it (`feed_sim::PAPER_PARAMS_YAML`).
pub fn paper_params_file() -> PathBuf {
    workspace_root().join("launch_scripts/params/paper.yaml")
}

/// A fresh directory for one test's logs and output files.
pub fn scratch_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("feed_system_tests").join(format!("{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}

/// Percentile (0..=100) of a sample by nearest rank; NaN when empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((p / 100.0 * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}
