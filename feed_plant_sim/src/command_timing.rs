//! Which command the drive applied in each period, and from when: the real-time node's record of
//! its loop's timing (`delay_trace_file`), which feed_sim replays (`--delay-trace`) so that an
//! offline run sees the very transport delays, late answers and held commands a DDS run saw.
//! A constant `command_delay_s` at the median latency misses the spread around it, and at
//! precision.yaml's few µm of RMS that spread is as large as the median (issue 11).

use serde::{Deserialize, Serialize};

/// One period: the command applied answered the sample `lag` periods before this period's own
/// (0: its own answer; 1: the previous one, held or late), acting from `delay_s` after the
/// sample (the one before holding until then); `planned`: not that answer's command but its
/// plan for the next period (its successor did not come). `lag < 0`: no command, 0 V (before
/// the first command, after the command timeout).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AppliedCommand {
    pub lag: i32,
    pub delay_s: f64,
    #[serde(default)]
    pub planned: bool,
}

impl AppliedCommand {
    pub const NONE: AppliedCommand = AppliedCommand { lag: -1, delay_s: 0.0, planned: false };
}

/// A run's periods in order, from the plant's first step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CommandTiming {
    pub period_s: f64,
    /// The stamp of the first period's sample [ns]; those after it follow a period apart (on the
    /// system clock; with use_sim_time they are /clock's). None in a trace that did not say.
    #[serde(default)]
    pub first_stamp_ns: Option<i64>,
    pub periods: Vec<AppliedCommand>,
    /// The periods (indices into `periods`, ascending) whose sample no command answered: the
    /// controller never ran its laws on it (it answered a newer one of a burst, or it had not
    /// matched yet). A replay skips the controller there, as the node did.
    #[serde(default)]
    pub unanswered: Vec<usize>,
    /// The plant's true position at the end of each recorded period [m]: what a replay's plant
    /// must reproduce to the bit for the replay to be the run (then its tracking errors are the
    /// run's too: no observer of the loop needed). Empty in a trace that did not record them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub positions_m: Vec<f64>,
}

impl CommandTiming {
    /// Where a replay starts: the periods the drive held 0 V on an axis at rest before the sample
    /// its first applied command answered (the controller was still discovering the plant), and
    /// the periods from that sample on. An offline run steps its plant through the first at 0 V
    /// (the same noise and time as the node's plant) and closes its loop at the second.
    pub fn from_first_answer(&self) -> (usize, &[AppliedCommand]) {
        let first = self.periods.iter().enumerate().find_map(|(k, p)| usize::try_from(p.lag).ok().map(|lag| k.saturating_sub(lag)));
        let rest = first.unwrap_or(self.periods.len());
        (rest, &self.periods[rest..])
    }

    /// Marks every period whose stamp is not among `answered_ns` (the stamps of the commands the
    /// drive received) as unanswered. Needs `first_stamp_ns` (stamps a period apart from it).
    pub fn mark_unanswered(&mut self, answered_ns: &[i64]) {
        let (Some(first_ns), period_ns) = (self.first_stamp_ns, (self.period_s * 1e9).round() as i64) else { return };
        let answered: std::collections::HashSet<i64> = answered_ns.iter().copied().collect();
        self.unanswered = (0..self.periods.len()).filter(|&k| !answered.contains(&(first_ns + k as i64 * period_ns))).collect();
    }

    /// As [`CommandTiming::from_first_answer`], the loop closing at the sample stamped
    /// `stamp_ns` instead: the controller's first (its first ControllerState), when its first
    /// answers never reached the drive (they went out before the drive's subscription matched
    /// the controller's publisher) and the controller had already run its laws on those samples.
    /// None when the trace has no first stamp or `stamp_ns` is not one of its periods'.
    pub fn from_stamp(&self, stamp_ns: i64) -> Option<(usize, &[AppliedCommand])> {
        let period_ns = (self.period_s * 1e9).round() as i64;
        let since_ns = stamp_ns.checked_sub(self.first_stamp_ns?)?;
        if period_ns <= 0 || since_ns < 0 || since_ns % period_ns != 0 {
            return None;
        }
        let rest = usize::try_from(since_ns / period_ns).ok().filter(|&k| k < self.periods.len())?;
        Some((rest, &self.periods[rest..]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replay_starts_at_the_sample_the_first_command_answered() {
        let p = |lag, delay_s| AppliedCommand { lag, delay_s, planned: false };
        let t = CommandTiming {
            period_s: 1e-3,
            first_stamp_ns: Some(7_000_000),
            periods: vec![AppliedCommand::NONE, AppliedCommand::NONE, AppliedCommand::NONE, p(1, 0.0004), p(0, 0.0002)],
            unanswered: vec![],
            positions_m: vec![],
        };
        let (rest, periods) = t.from_first_answer();
        assert_eq!(rest, 2);
        assert_eq!(periods, &[AppliedCommand::NONE, p(1, 0.0004), p(0, 0.0002)]);
        let none = CommandTiming { period_s: 1e-3, first_stamp_ns: None, periods: vec![AppliedCommand::NONE; 3], unanswered: vec![], positions_m: vec![] };
        assert_eq!(none.from_first_answer(), (3, &[][..]));
        // The controller's first sample was the second period's: its answer was lost.
        assert_eq!(t.from_stamp(8_000_000), Some((1, &t.periods[1..])));
        assert_eq!(t.from_stamp(8_500_000), None, "not a period's stamp");
        assert_eq!(t.from_stamp(6_000_000), None, "before the first period");
        assert_eq!(t.from_stamp(12_000_000), None, "after the last period");
        assert_eq!(none.from_stamp(8_000_000), None, "no first stamp recorded");
    }

    #[test]
    fn the_periods_no_command_answered_are_marked() {
        let mut t = CommandTiming { period_s: 1e-3, first_stamp_ns: Some(5_000_000), periods: vec![AppliedCommand::NONE; 5], unanswered: vec![], positions_m: vec![] };
        // Answers to the 2nd and 5th samples; one to a stamp not of this run changes nothing.
        t.mark_unanswered(&[6_000_000, 9_000_000, 6_000_000, 123]);
        assert_eq!(t.unanswered, vec![0, 2, 3]);
    }
}
