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
    pub periods: Vec<AppliedCommand>,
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replay_starts_at_the_sample_the_first_command_answered() {
        let p = |lag, delay_s| AppliedCommand { lag, delay_s, planned: false };
        let t = CommandTiming { period_s: 1e-3, periods: vec![AppliedCommand::NONE, AppliedCommand::NONE, AppliedCommand::NONE, p(1, 0.0004), p(0, 0.0002)] };
        let (rest, periods) = t.from_first_answer();
        assert_eq!(rest, 2);
        assert_eq!(periods, &[AppliedCommand::NONE, p(1, 0.0004), p(0, 0.0002)]);
        let none = CommandTiming { period_s: 1e-3, periods: vec![AppliedCommand::NONE; 3] };
        assert_eq!(none.from_first_answer(), (3, &[][..]));
    }
}
