//! `command_delay_s`: each command acts that long after its sample, the previous one holding
//! until then, as a real drive applies it after transport and compute delay.

mod common;

use common::config_with;
use feed_params::Value;
use feed_plant_sim::Plant;

fn linear(rate_hz: f64, delay_s: f64) -> Plant {
    Plant::new(&config_with(&[
        ("friction.coulomb", Value::Double(0.0)),
        ("friction.stribeck", Value::Double(0.0)),
        ("quantization", Value::Double(0.0)),
        ("rate_hz", Value::Double(rate_hz)),
        ("command_delay_s", Value::Double(delay_s)),
    ]))
    .unwrap()
}

#[test]
fn a_delayed_step_is_the_undelayed_response_shifted_by_the_delay() {
    // 1 kHz with 0.4 ms delay against an undelayed 5 kHz plant that gets the step two of its
    // periods (0.4 ms) late: both are exact, so they agree to rounding.
    let mut delayed = linear(1000.0, 4e-4);
    let mut reference = linear(5000.0, 0.0);
    reference.step(0.0);
    reference.step(0.0);
    for k in 1..=50 {
        let d = delayed.step(1.0);
        // to 5k·0.2 ms: 5k − 2 steps of 1 V after the two of 0 V
        let fine_steps = if k == 1 { 3 } else { 5 };
        let mut r = reference.state();
        for _ in 0..fine_steps {
            r = reference.step(1.0);
        }
        let scale = r.position_m.abs().max(1e-9);
        assert!((d.position_m - r.position_m).abs() <= 1e-9 * scale, "k = {k}: {} vs {}", d.position_m, r.position_m);
        assert!((d.velocity_m_s - r.velocity_m_s).abs() <= 1e-9 * r.velocity_m_s.abs().max(1e-9), "k = {k}");
    }
}

#[test]
fn no_delay_is_the_old_step_bit_for_bit_and_a_delay_of_a_period_is_refused() {
    let mut a = linear(1000.0, 0.0);
    let mut b = Plant::new(&config_with(&[
        ("friction.coulomb", Value::Double(0.0)),
        ("friction.stribeck", Value::Double(0.0)),
        ("quantization", Value::Double(0.0)),
    ]))
    .unwrap();
    for k in 0..100 {
        let u = (k as f64 * 0.1).sin();
        assert_eq!(a.step(u), b.step(u));
    }
    let mut params = feed_params::ParamSet::defaults(&feed_plant_sim::PARAMS);
    params.set("command_delay_s", &Value::Double(1e-3)).unwrap();
    let err = feed_plant_sim::PlantConfig::from_params(&params).unwrap_err();
    assert!(err.to_string().contains("command_delay_s"), "{err}");
}

#[test]
fn with_friction_the_delay_holds_the_previous_command() {
    // At rest, a breakaway command delayed by 0.9 of a period moves the axis far less in that
    // period than undelayed, and the same afterwards (sub-stepped per segment).
    let with = |delay: f64| {
        Plant::new(&config_with(&[("command_delay_s", Value::Double(delay)), ("quantization", Value::Double(0.0))])).unwrap()
    };
    let (mut late, mut now) = (with(9e-4), with(0.0));
    let (l, n) = (late.step(2.0), now.step(2.0));
    assert!(l.position_m > 0.0 && l.position_m < 0.05 * n.position_m, "{} vs {}", l.position_m, n.position_m);
}

#[test]
fn a_per_step_delay_equals_the_configured_one() {
    for delay in [0.0, 2.5e-4, 7e-4] {
        let mut configured = Plant::new(&config_with(&[("command_delay_s", Value::Double(delay))])).unwrap();
        let mut per_step = Plant::new(&config_with(&[])).unwrap();
        for k in 0..200 {
            let u = 2.0 * (k as f64 * 0.05).sin();
            let (a, b) = (configured.step(u), per_step.step_with_delay(u, delay));
            assert!((a.position_m - b.position_m).abs() <= 1e-15 + 1e-12 * a.position_m.abs(), "δ = {delay}, k = {k}");
        }
    }
}

/// The real-time loop's core driven by hand, period by period (1 kHz, no friction).
#[cfg(feature = "node")]
mod realtime_loop {
    use feed_plant_sim::node::realtime::LoopCore;
    use feed_plant_sim::node::slot::{CommandSlot, Outbox, SampleRing};

    pub const PERIOD_NS: i64 = 1_000_000;

    pub struct Drive {
        slot: CommandSlot,
        ring: SampleRing,
        outbox: Outbox,
        pub core: LoopCore,
    }

    impl Drive {
        pub fn new() -> Drive {
            let (slot, ring, outbox) = (CommandSlot::new(), SampleRing::new(), Outbox::new());
            Drive { slot, ring, outbox, core: LoopCore::new(super::linear(1000.0, 0.0), PERIOD_NS, 0) }
        }
        /// Sample `k` is taken and handed over at its instant.
        pub fn sample(&mut self, k: i64) {
            self.core.hand_over(k * PERIOD_NS, &self.ring, &self.outbox, k * PERIOD_NS, &mut |_| {});
        }
        /// The answer to sample `k` arrives at `at_ns`.
        pub fn answer(&self, k: i64, voltage_v: f64, planned_v: f64, at_ns: i64) {
            self.slot.write(k * PERIOD_NS, voltage_v, planned_v, at_ns);
        }
        /// Period `k` steps (at 0.9 of it, when the loop stops waiting for its answer).
        pub fn step(&mut self, k: i64) {
            self.core.step(self.slot.read(), k * PERIOD_NS + 900_000, &mut |_| {});
        }
        pub fn position_m(&self) -> f64 {
            self.core.plant().state().position_m
        }
        /// The loop woke `late_ns` after period `k`'s deadline: it catches up the periods missed.
        pub fn wake_late(&mut self, k: i64, late_ns: i64) -> i64 {
            let (ring, outbox) = (&self.ring, &self.outbox);
            let mut hand_over = |core: &mut LoopCore, k: i64| {
                core.hand_over(k * PERIOD_NS, ring, outbox, k * PERIOD_NS, &mut |_| {});
            };
            self.core.after_wake(k, k * PERIOD_NS, k * PERIOD_NS + late_ns, None, &mut hand_over, &mut |_| {})
        }
    }

    /// Equal to rounding (the delays come as integer ns).
    pub fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }
}

/// The real-time loop (issue 13): a command acts from its arrival when it came after the sample,
/// whichever sample it answers. With 2 ± 1 ms of jitter the answer to sample k often arrives after
/// sample k+1 was taken; it used to act from k+1's instant, before it existed.
/// Sample 0 answered in time (2 V from its arrival, 0.1 ms after it, no plan), sample 1 not yet:
/// the answer to sample 0 holds over period 1, then the answer to sample 1 (−1 V, `planned_v`
/// for period 2) arrives 0.3 ms after sample 2 was taken, and period 2 steps. Returns the drive and
/// a plant that took the same first two periods.
#[cfg(feature = "node")]
fn a_late_answer_to_sample_1(planned_v: f64) -> (realtime_loop::Drive, Plant) {
    use realtime_loop::{Drive, PERIOD_NS};
    let (mut drive, mut reference) = (Drive::new(), linear(1000.0, 0.0));
    drive.sample(0);
    drive.answer(0, 2.0, f64::NAN, 100_000);
    drive.step(0);
    reference.step_with_delay(2.0, 1e-4);
    drive.sample(1);
    drive.step(1);
    reference.step(2.0);
    drive.sample(2);
    drive.answer(1, -1.0, planned_v, 2 * PERIOD_NS + 300_000);
    drive.step(2);
    (drive, reference)
}

#[cfg(feature = "node")]
#[test]
fn the_realtime_loop_applies_a_late_answer_from_its_arrival_not_from_the_sample() {
    use realtime_loop::close;
    // Without a plan the late answer itself acts, from its arrival, and a third period holds it.
    let (mut drive, mut reference) = a_late_answer_to_sample_1(f64::NAN);
    let expected = reference.step_with_delay(-1.0, 3e-4);
    drive.step(3);
    let expected_next = reference.step(-1.0);
    let got = drive.position_m();
    assert!(close(got, expected_next.position_m), "{got} vs {}", expected_next.position_m);
    assert!(!close(expected.position_m, expected_next.position_m));
    // From the sample on (the old behaviour) is another trajectory.
    let mut early = linear(1000.0, 0.0);
    early.step_with_delay(2.0, 1e-4);
    early.step(2.0);
    early.step(-1.0);
    let from_sample = early.step(-1.0).position_m;
    assert!(!close(from_sample, expected_next.position_m), "{from_sample} vs {}", expected_next.position_m);
}

#[cfg(feature = "node")]
#[test]
fn the_realtime_loop_applies_a_commands_plan_when_its_successor_does_not_come() {
    use realtime_loop::{close, Drive};
    let (mut drive, mut reference) = (Drive::new(), linear(1000.0, 0.0));
    // Sample 0 answered 0.1 ms after it with 2 V and a plan of 3 V; samples 1 and 2 never
    // answered: period 1 applies the plan from 0.1 ms after its sample (as late as the answer
    // came), period 2 holds it.
    drive.sample(0);
    drive.answer(0, 2.0, 3.0, 100_000);
    drive.step(0);
    reference.step_with_delay(2.0, 1e-4);
    drive.sample(1);
    drive.step(1);
    reference.step_with_delay(3.0, 1e-4);
    drive.sample(2);
    drive.step(2);
    let expected = reference.step(3.0);
    let got = drive.position_m();
    assert!(close(got, expected.position_m), "{got} vs {}", expected.position_m);
    assert_eq!(drive.core.stats().planned, 1, "the plan is applied once, then held");
    // Holding the command instead is another trajectory.
    let mut held = linear(1000.0, 0.0);
    held.step_with_delay(2.0, 1e-4);
    held.step(2.0);
    let held = held.step(2.0).position_m;
    assert!(!close(held, expected.position_m), "{held} vs {}", expected.position_m);
}

#[cfg(feature = "node")]
#[test]
fn an_answer_a_period_late_brings_its_plan_for_the_period_it_arrives_in() {
    use realtime_loop::close;
    // The late answer to sample 1 came with 0.5 V planned for period 2: that acts, from its arrival.
    let (drive, mut reference) = a_late_answer_to_sample_1(0.5);
    let expected = reference.step_with_delay(0.5, 3e-4);
    let got = drive.position_m();
    assert!(close(got, expected.position_m), "{got} vs {}", expected.position_m);
    assert_eq!(drive.core.stats().planned, 1);
}

/// The delay trace (`delay_trace_file`) says what each period applied, held periods and a stall's
/// catch-up included: a held plan is the plan (not its command), one period older each period.
#[cfg(feature = "node")]
#[test]
fn the_delay_trace_records_held_plans_and_caught_up_periods() {
    use feed_plant_sim::command_timing::AppliedCommand;
    use realtime_loop::{Drive, PERIOD_NS};
    let mut drive = Drive::new();
    drive.core.record_timing(10);
    let mut positions_m = Vec::new();
    drive.sample(0);
    drive.answer(0, 2.0, 1.5, 100_000);
    drive.step(0);
    positions_m.push(drive.position_m());
    drive.sample(1);
    drive.step(1); // no answer: sample 0's plan
    positions_m.push(drive.position_m());
    drive.sample(2);
    drive.step(2); // none still: the plan holds
    positions_m.push(drive.position_m());
    // The loop wakes 2.5 periods late for period 3: periods 3 and 4 are caught up under the held plan.
    let k = drive.wake_late(3, 2 * PERIOD_NS + PERIOD_NS / 2);
    assert_eq!(k, 5);
    let trace = drive.core.take_timing();
    let a = |lag, delay_s, planned| AppliedCommand { lag, delay_s, planned };
    assert_eq!(trace.periods, vec![a(0, 1e-4, false), a(1, 1e-4, true), a(2, 0.0, true), a(3, 0.0, true), a(4, 0.0, true)]);
    assert_eq!(trace.first_stamp_ns, Some(0));
    // Each period's end position, the caught-up ones too (the last is where the plant is now).
    assert_eq!(trace.positions_m.len(), 5);
    assert_eq!(trace.positions_m[..3], positions_m[..]);
    assert_eq!(trace.positions_m[4], drive.position_m());
    assert!(positions_m.windows(2).all(|w| w[0] != w[1]) && trace.positions_m[3] != trace.positions_m[4], "the axis moves: {:?}", trace.positions_m);
}
