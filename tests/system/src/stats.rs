//! The plant's `stats_file` JSON (feed_plant_sim writes it at exit).

use serde::Deserialize;
use std::path::Path;

/// p50, p99 and max [s] of one measured duration.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct Quantiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    #[serde(default)]
    pub samples: u64,
}

/// The fields this crate reads; the file may hold more.
#[derive(Clone, Debug, Deserialize)]
pub struct PlantStats {
    #[serde(default)]
    pub mode: String,
    pub cycles: u64,
    pub missed_cycles: u64,
    /// Periods not stepped after a stall longer than the bounded catch-up (realtime only).
    #[serde(default)]
    pub skipped_cycles: u64,
    /// Wake-up time minus deadline (realtime only).
    pub jitter_s: Option<Quantiles>,
    /// Sample publish → receipt of the command answering it.
    pub latency_s: Option<Quantiles>,
    pub steps_per_s: f64,
    #[serde(default)]
    pub resends: u64,
    #[serde(default)]
    pub plant_time_s: f64,
    #[serde(default)]
    pub wall_time_s: f64,
}

impl PlantStats {
    pub fn read(path: &Path) -> Result<PlantStats, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read stats file {}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("stats file {}: {e}\n{text}", path.display()))
    }
}
