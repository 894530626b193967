//! What the node reads from its parameters besides the library's [`ControllerConfig`] (built and
//! validated whole by `ControllerConfig::from_params`, from the table in `crate::params`).

use crate::params::ControllerConfig;
use crate::supervisor::check_law_for_cycle;
use feed_params::ParamSet;
use std::time::Duration;

/// The start-up and run-time check of a whole parameter set, with or without a drill cycle
/// running (the loop keeps that flag).
pub fn validate(p: &ParamSet, cycle_running: bool) -> Result<(), String> {
    let config = ControllerConfig::from_params(p).map_err(|e| e.to_string())?;
    check_law_for_cycle(&config, cycle_running).map_err(|e| e.to_string())
}

/// How often the loop checks the measurement's age: four times per timeout, at most 1 kHz.
pub fn tick_period(config: &ControllerConfig) -> Duration {
    Duration::from_secs_f64((config.measurement_timeout_s / 4.0).max(1e-3))
}

/// `name=value` of every parameter of `new` whose value differs in `old`.
pub fn changes(old: &ParamSet, new: &ParamSet) -> Vec<String> {
    new.iter().filter(|(spec, v)| old.get(spec.name) != Some(*v)).map(|(spec, v)| format!("{}={v}", spec.name)).collect()
}
