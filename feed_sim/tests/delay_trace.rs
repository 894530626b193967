//! `--delay-trace`: a replayed command timing is the plant's own rule, period by period. A trace
//! of constant delays is the run with that `command_delay_s`, bit for bit; one whose answers all
//! come a period late is a run one period behind; a malformed trace is refused with its reason.

use feed_plant_sim::command_timing::{AppliedCommand, CommandTiming};
use feed_sim::{SetupError, SimArgs, SimSetup};

const SECONDS: f64 = 1.0;

fn trace_file(name: &str, timing: &CommandTiming) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("feed_sim_delay_trace_{name}_{}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(timing).unwrap()).unwrap();
    path
}

fn positions(sets: &[&str], trace: Option<std::path::PathBuf>) -> Vec<f64> {
    let args = SimArgs {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        duration_s: Some(SECONDS),
        delay_trace: trace,
        ..SimArgs::default()
    };
    let setup = SimSetup::from_args(&args).unwrap();
    let mut y = Vec::new();
    feed_sim::run(&setup, |r| y.push(r.measured_m)).unwrap();
    y
}

fn periods(n: usize, lag: i32, delay_s: f64) -> CommandTiming {
    CommandTiming { period_s: 1e-3, first_stamp_ns: None, periods: vec![AppliedCommand { lag, delay_s, planned: false }; n], unanswered: vec![], positions_m: vec![] }
}

#[test]
fn constant_delays_replay_command_delay_s_exactly() {
    let trace = trace_file("constant", &periods(1000, 0, 0.0003));
    let replayed = positions(&[], Some(trace));
    let configured = positions(&["feed_plant_sim.command_delay_s=0.0003"], None);
    let undelayed = positions(&[], None);
    assert_eq!(replayed.len(), configured.len());
    assert!(replayed.iter().zip(&configured).all(|(a, b)| a.to_bits() == b.to_bits()), "the replay is not the configured delay's run");
    assert!(replayed != undelayed, "the delay changed nothing: the comparison is empty");
}

#[test]
fn leading_periods_without_a_command_hold_the_plant_at_rest() {
    // 20 periods of 0 V (a controller still discovering the plant), then its answers at once:
    // the loop closes at the sample its first command answered, on a plant 20 periods older.
    let mut t = periods(1020, 0, 0.0);
    for p in &mut t.periods[..20] {
        *p = AppliedCommand::NONE;
    }
    let replayed = positions(&[], Some(trace_file("rest", &t)));
    assert_eq!(replayed.len(), 1000);
    let fresh = positions(&[], None);
    // No noise by default: a plant at rest 20 periods is the same plant.
    assert!(replayed.iter().zip(&fresh).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn answers_a_period_late_are_another_run() {
    let late = positions(&[], Some(trace_file("late", &periods(1000, 1, 0.0))));
    let on_time = positions(&[], None);
    let peak = |y: &[f64]| y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(late != on_time && peak(&late) > 0.01, "peak {} m", peak(&late));
}

#[test]
fn a_trace_of_another_rate_or_an_impossible_delay_is_refused() {
    let other_rate = CommandTiming { period_s: 5e-4, ..periods(10, 0, 0.0) };
    let too_long = periods(10, 0, 0.002);
    for (name, t, words) in [("rate", other_rate, "period of 0.0005 s"), ("delay", too_long, "period 0: delay 0.002 s")] {
        let args = SimArgs { delay_trace: Some(trace_file(name, &t)), ..SimArgs::default() };
        match SimSetup::from_args(&args) {
            Err(e @ SetupError::DelayTrace { .. }) => assert!(e.to_string().contains(words), "{e}"),
            other => panic!("{name}: {other:?}"),
        }
    }
    let args = SimArgs { delay_trace: Some("/nonexistent/trace.json".into()), ..SimArgs::default() };
    assert!(matches!(SimSetup::from_args(&args), Err(SetupError::DelayTrace { .. })));
}

#[test]
fn a_sample_the_controller_never_answered_is_skipped_as_the_node_skipped_it() {
    // Sample 5's answer never came (the node answered the newer sample 6 of a burst): the drive
    // held answer 4 through period 5, and the controller's next cycle spans two periods.
    let mut t = periods(1000, 0, 0.0002);
    t.periods[5] = AppliedCommand { lag: 1, delay_s: 0.0, planned: false };
    t.unanswered = vec![5];
    let path = trace_file("unanswered", &t);
    let args = SimArgs { duration_s: Some(SECONDS), delay_trace: Some(path.clone()), ..SimArgs::default() };
    let mut records = Vec::new();
    feed_sim::run(&SimSetup::from_args(&args).unwrap(), |r| records.push((r.answered, r.output.command_v, r.output.reference_m))).unwrap();
    assert_eq!(records.iter().filter(|r| !r.0).count(), 1);
    assert!(!records[5].0 && records[4].0 && records[6].0);
    // Its record repeats the last cycle's output; the next cycle is computed on sample 6.
    assert_eq!(records[5].1.to_bits(), records[4].1.to_bits());
    assert_ne!(records[6].2.to_bits(), records[4].2.to_bits());
    // Skipping changed the run: the comparison is not empty.
    let mut all_answered = t.clone();
    all_answered.unanswered.clear();
    let other = positions(&[], Some(trace_file("answered", &all_answered)));
    let skipped = positions(&[], Some(path));
    assert!(skipped != other);
    // Anchored at a later stamp than the first period's, the loop closes there.
    t.first_stamp_ns = Some(0);
    let from = SimArgs { delay_trace: Some(trace_file("from", &t)), delay_trace_from_ns: Some(3_000_000), ..args.clone() };
    assert_eq!(SimSetup::from_args(&from).unwrap().rest_periods, 3);
    let not_a_period = SimArgs { delay_trace_from_ns: Some(3_000_001), ..from };
    let e = SimSetup::from_args(&not_a_period).unwrap_err();
    assert!(e.to_string().contains("not the stamp of one of its periods"), "{e}");
}
