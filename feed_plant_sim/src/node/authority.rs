//! Who may drive the axis, and with what: every received command passes [`CommandAuthority::admit`]
//! before it reaches the loop.
//!
//! A command is applied only when
//! - its voltage is finite and within the drive's ±`command_limit_v` (a 1e308 V command is a bug or
//!   an attack, not a request to saturate);
//! - it comes from *the* commanding publisher: the first writer that sends a valid command holds the
//!   axis; another writer's commands are refused (and warned about once per writer) until the
//!   holder has been silent for `takeover_ns` (a restarted controller then takes over);
//! - it answers a sample this plant published (the caller knows the stamps it sent), and did so
//!   within the takeover time (`command_timeout_s`): an answer arriving later was computed on an
//!   axis that has moved on meanwhile, typically the answer a controller had in flight when its
//!   process was stopped, or a reliable writer's repair after a link came back;
//! - its stamp is newer than the last applied one: a reordered, older command never overrides a
//!   newer one, and a duplicate is not applied twice.
//!
//! Every refusal is counted by kind ([`Refusals`]); the node reports them in its stats.

use serde::Serialize;

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("voltage must be a finite number, got {0}")]
    NonFiniteVoltage(f64),
    #[error("voltage {voltage_v} V is outside the drive's ±{limit_v} V")]
    OutOfRange { voltage_v: f64, limit_v: f64 },
    #[error("it comes from a second publisher while the commanding one is active")]
    OtherPublisher { first_time: bool },
    #[error("its stamp {stamp_ns} ns answers no sample this plant published recently")]
    UnknownStamp { stamp_ns: i64 },
    #[error("it answers a sample published {age_ns} ns ago, longer than command_timeout_s: computed on an axis that has moved on")]
    Late { age_ns: i64 },
    #[error("its stamp {stamp_ns} ns is not newer than the last applied command's ({last_ns} ns): reordered or duplicate")]
    Stale { stamp_ns: i64, last_ns: i64 },
    #[error("planned_voltage holds {len} values; at most 1 (the next period's command)")]
    PlanTooLong { len: usize },
}

/// Refused commands by kind (undecodable messages are counted by the caller's decoder path).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Refusals {
    pub non_finite: u64,
    pub out_of_range: u64,
    pub other_publisher: u64,
    pub unknown_stamp: u64,
    pub late: u64,
    pub stale: u64,
    pub undecodable: u64,
    pub plan_too_long: u64,
}

impl Refusals {
    pub fn total(&self) -> u64 {
        self.non_finite + self.out_of_range + self.other_publisher + self.unknown_stamp + self.late + self.stale + self.undecodable + self.plan_too_long
    }

    fn count(&mut self, r: &Refusal) {
        match r {
            Refusal::NonFiniteVoltage(_) => self.non_finite += 1,
            Refusal::OutOfRange { .. } => self.out_of_range += 1,
            Refusal::OtherPublisher { .. } => self.other_publisher += 1,
            Refusal::UnknownStamp { .. } => self.unknown_stamp += 1,
            Refusal::Late { .. } => self.late += 1,
            Refusal::Stale { .. } => self.stale += 1,
            Refusal::PlanTooLong { .. } => self.plan_too_long += 1,
        }
    }
}

/// What an admitted command changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admitted {
    /// From the publisher already commanding.
    Same,
    /// The first command, or a new publisher taking over after the holder's silence.
    NewCommander,
}

/// The command filter. `W` identifies a publisher (the DDS writer GUID in the node).
#[derive(Debug, Clone)]
pub struct CommandAuthority<W> {
    limit_v: f64,
    takeover_ns: i64,
    /// The commanding publisher and when its last command was admitted (monotonic ns).
    commander: Option<(W, i64)>,
    /// The last intruder warned about: warn once per publisher, not per command.
    warned: Option<W>,
    last_stamp_ns: Option<i64>,
    refusals: Refusals,
}

impl<W: Copy + Eq> CommandAuthority<W> {
    /// `limit_v`: the drive's command limit; `takeover_ns`: how long the commanding publisher must
    /// be silent before another one may take over.
    pub fn new(limit_v: f64, takeover_ns: i64) -> CommandAuthority<W> {
        CommandAuthority { limit_v, takeover_ns, commander: None, warned: None, last_stamp_ns: None, refusals: Refusals::default() }
    }

    /// New limits from an accepted reconfiguration; the commander and the last stamp stay.
    pub fn set_limits(&mut self, limit_v: f64, takeover_ns: i64) {
        self.limit_v = limit_v;
        self.takeover_ns = takeover_ns;
    }

    pub fn refusals(&self) -> Refusals {
        self.refusals
    }

    /// Counts a message that could not be decoded.
    pub fn refuse_undecodable(&mut self) -> u64 {
        self.refusals.undecodable += 1;
        self.refusals.total()
    }

    /// Decides on one command from `writer` stamped `stamp_ns` with its plan for the next period
    /// (`planned_v`, at most one value, each judged as the voltage is), received at `now_ns`;
    /// `published_ns` is when the plant published the sample with that stamp (None: not
    /// recently enough to remember it).
    pub fn admit(&mut self, writer: W, stamp_ns: i64, voltage_v: f64, planned_v: &[f64], published_ns: Option<i64>, now_ns: i64) -> Result<Admitted, Refusal> {
        let verdict = self.judge(writer, stamp_ns, voltage_v, planned_v, published_ns, now_ns);
        match &verdict {
            Ok(admitted) => {
                self.commander = Some((writer, now_ns));
                self.last_stamp_ns = Some(stamp_ns);
                if *admitted == Admitted::NewCommander {
                    self.warned = None;
                }
            }
            Err(r) => self.refusals.count(r),
        }
        verdict
    }

    fn judge(&mut self, writer: W, stamp_ns: i64, voltage_v: f64, planned_v: &[f64], published_ns: Option<i64>, now_ns: i64) -> Result<Admitted, Refusal> {
        for &v in std::iter::once(&voltage_v).chain(planned_v) {
            if !v.is_finite() {
                return Err(Refusal::NonFiniteVoltage(v));
            }
            if v.abs() > self.limit_v {
                return Err(Refusal::OutOfRange { voltage_v: v, limit_v: self.limit_v });
            }
        }
        if planned_v.len() > 1 {
            return Err(Refusal::PlanTooLong { len: planned_v.len() });
        }
        let admitted = match self.commander {
            Some((holder, _)) if holder == writer => Admitted::Same,
            Some((_, last_ns)) if now_ns - last_ns <= self.takeover_ns => {
                let first_time = self.warned != Some(writer);
                self.warned = Some(writer);
                return Err(Refusal::OtherPublisher { first_time });
            }
            _ => Admitted::NewCommander,
        };
        let Some(published_ns) = published_ns else {
            return Err(Refusal::UnknownStamp { stamp_ns });
        };
        if now_ns - published_ns > self.takeover_ns {
            return Err(Refusal::Late { age_ns: now_ns - published_ns });
        }
        if let Some(last_ns) = self.last_stamp_ns {
            if stamp_ns <= last_ns {
                return Err(Refusal::Stale { stamp_ns, last_ns });
            }
        }
        Ok(admitted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    fn authority() -> CommandAuthority<u8> {
        CommandAuthority::new(10.0, 100 * MS)
    }

    #[test]
    fn absurd_and_non_finite_voltages_are_refused_and_counted() {
        let mut a = authority();
        assert_eq!(a.admit(1, MS, 1e308, &[], Some(0), 0), Err(Refusal::OutOfRange { voltage_v: 1e308, limit_v: 10.0 }));
        assert_eq!(a.admit(1, MS, -10.5, &[], Some(0), 0).unwrap_err().to_string(), "voltage -10.5 V is outside the drive's ±10 V");
        assert!(matches!(a.admit(1, MS, f64::NAN, &[], Some(0), 0), Err(Refusal::NonFiniteVoltage(_))));
        assert_eq!(a.admit(1, MS, 10.0, &[], Some(0), 0), Ok(Admitted::NewCommander), "the limit itself is a valid command");
        assert_eq!(a.refusals(), Refusals { non_finite: 1, out_of_range: 2, ..Refusals::default() });
    }

    #[test]
    fn a_plan_is_judged_as_the_command_is() {
        let mut a = authority();
        assert_eq!(a.admit(1, MS, 1.0, &[1e308], Some(0), 0), Err(Refusal::OutOfRange { voltage_v: 1e308, limit_v: 10.0 }));
        assert!(matches!(a.admit(1, MS, 1.0, &[f64::NAN], Some(0), 0), Err(Refusal::NonFiniteVoltage(_))));
        assert_eq!(a.admit(1, MS, 1.0, &[1.0, 2.0], Some(0), 0), Err(Refusal::PlanTooLong { len: 2 }));
        assert_eq!(a.refusals(), Refusals { non_finite: 1, out_of_range: 1, plan_too_long: 1, ..Refusals::default() });
        assert_eq!(a.admit(1, MS, 1.0, &[-10.0], Some(0), 0), Ok(Admitted::NewCommander));
    }

    #[test]
    fn only_answers_to_published_samples_in_stamp_order_are_applied() {
        let mut a = authority();
        assert!(matches!(a.admit(1, 5 * MS, 1.0, &[], None, 0), Err(Refusal::UnknownStamp { .. })));
        assert_eq!(a.admit(1, 5 * MS, 1.0, &[], Some(0), 0), Ok(Admitted::NewCommander));
        assert_eq!(a.admit(1, 7 * MS, 1.0, &[], Some(MS), MS), Ok(Admitted::Same));
        // Reordered: the answer to sample 6 arrives after the one to sample 7.
        assert_eq!(a.admit(1, 6 * MS, 1.0, &[], Some(2 * MS), 2 * MS), Err(Refusal::Stale { stamp_ns: 6 * MS, last_ns: 7 * MS }));
        assert!(matches!(a.admit(1, 7 * MS, 1.0, &[], Some(2 * MS), 2 * MS), Err(Refusal::Stale { .. })), "a duplicate is not applied twice");
        assert_eq!(a.admit(1, 8 * MS, 1.0, &[], Some(3 * MS), 3 * MS), Ok(Admitted::Same));
        assert_eq!(a.refusals(), Refusals { unknown_stamp: 1, stale: 2, ..Refusals::default() });
    }

    #[test]
    fn a_second_publisher_is_refused_and_warned_once_until_the_holder_falls_silent() {
        let mut a = authority();
        assert_eq!(a.admit(1, MS, 0.0, &[], Some(0), 0), Ok(Admitted::NewCommander));
        assert_eq!(a.admit(2, 2 * MS, 10.0, &[], Some(MS), MS), Err(Refusal::OtherPublisher { first_time: true }));
        assert_eq!(a.admit(2, 3 * MS, 10.0, &[], Some(2 * MS), 2 * MS), Err(Refusal::OtherPublisher { first_time: false }));
        assert_eq!(a.admit(1, 3 * MS, 0.0, &[], Some(2 * MS), 2 * MS), Ok(Admitted::Same));
        assert_eq!(a.admit(3, 4 * MS, 10.0, &[], Some(3 * MS), 3 * MS), Err(Refusal::OtherPublisher { first_time: true }), "each intruder is named");
        // The holder has been silent for longer than the takeover time: a restarted controller takes over.
        assert_eq!(a.admit(2, 200 * MS, 1.0, &[], Some(103 * MS), 103 * MS), Ok(Admitted::NewCommander));
        assert_eq!(a.admit(1, 201 * MS, 0.0, &[], Some(104 * MS), 104 * MS), Err(Refusal::OtherPublisher { first_time: true }));
        assert_eq!(a.refusals().other_publisher, 4);
        assert_eq!(a.refusals().total(), 4);
    }

    #[test]
    fn an_answer_arriving_after_the_takeover_time_is_refused_as_late() {
        let mut a = authority();
        assert_eq!(a.admit(1, MS, 1.0, &[], Some(MS), 2 * MS), Ok(Admitted::NewCommander));
        // The answer to sample 2 ms, in flight while the controller was stopped, arrives 0.76 s on.
        assert_eq!(a.admit(1, 2 * MS, 2.5, &[], Some(2 * MS), 762 * MS), Err(Refusal::Late { age_ns: 760 * MS }));
        // The controller's first answer after it, to a fresh sample, is applied.
        assert_eq!(a.admit(1, 761 * MS, 0.0, &[], Some(761 * MS), 763 * MS), Ok(Admitted::Same));
        assert_eq!(a.refusals(), Refusals { late: 1, ..Refusals::default() });
    }
}
