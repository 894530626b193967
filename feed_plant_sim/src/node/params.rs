//! What the node reads from its parameters: the plant's configuration ([`PlantConfig::from_params`],
//! the table is [`crate::PARAMS`]) and the node's own settings beside it.

use crate::PlantConfig;
use feed_params::ParamSet;

/// The start-up and run-time check of a whole parameter set.
pub fn validate(p: &ParamSet) -> Result<(), String> {
    PlantConfig::from_params(p).map(|_| ()).map_err(|e| e.to_string())
}

/// Builds the new plant configuration from an accepted parameter set (the shell already validated
/// it with the same builder, so an error here is a bug worth a log line, not a crash).
pub(crate) fn config_of(p: &ParamSet) -> Result<PlantConfig, String> {
    PlantConfig::from_params(p).map_err(|e| e.to_string())
}

/// The node's own settings, beside the plant's configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// 0 = until stopped.
    pub duration_s: f64,
    pub lockstep_resend_s: f64,
    pub spin_s: f64,
    /// The node's SCHED_FIFO priority (0 = normal scheduling).
    pub thread_priority: i64,
    /// "" = none.
    pub stats_file: String,
    /// realtime: each period's applied command and delay, as JSON ("" = none).
    pub delay_trace_file: String,
}

impl Settings {
    /// Reads the node rows of a set already checked against the table.
    pub fn from_params(p: &ParamSet) -> Settings {
        Settings {
            duration_s: p.f64("duration_s"),
            lockstep_resend_s: p.f64("lockstep_resend_s"),
            spin_s: p.f64("spin_s"),
            thread_priority: p.i64(feed_params::scheduling::THREAD_PRIORITY.name),
            stats_file: p.str("stats_file").to_string(),
            delay_trace_file: p.str("delay_trace_file").to_string(),
        }
    }

    /// Plant steps in `duration_s` (rounded as feed_sim does), `None` for an unlimited run.
    pub fn steps(&self, period_ns: i64) -> Option<u64> {
        (self.duration_s > 0.0).then(|| (self.duration_s * 1e9 / period_ns as f64).round() as u64)
    }
}

/// One period in integer nanoseconds, as stamps are kept (the same rounding as `feed_sim`).
pub fn period_ns(rate_hz: f64) -> i64 {
    (1e9 / rate_hz).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PARAMS;

    #[test]
    fn settings_and_steps() {
        let mut p = ParamSet::defaults(&PARAMS);
        let s = Settings::from_params(&p);
        assert_eq!((s.duration_s, s.lockstep_resend_s, s.spin_s, s.stats_file.as_str()), (0.0, 0.5, 0.0, ""));
        assert_eq!(s.steps(1_000_000), None);
        p.set("duration_s", &feed_params::Value::Double(0.25)).unwrap();
        assert_eq!(Settings::from_params(&p).steps(period_ns(1000.0)), Some(250));
        assert_eq!(period_ns(3000.0), 333_333);
    }
}
