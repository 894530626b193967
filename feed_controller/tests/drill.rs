//! The drill cycle run by the supervisor around the plant simulator (no DDS): phases in order,
//! rejections with reasons, cancel as a retract, each fault aborting with its reason. The depth
//! accuracy against the plant's workpiece and thrust is feed_sim's test (`feed_sim/tests/drill.rs`).

use feed_controller::drill::{AbortReason, DrillGoal, GoalRejection, Outcome, Phase};
use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::supervisor::{ControllerOutput, Supervisor};
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig};

fn supervisor(changes: &[(&str, Value)]) -> Supervisor {
    let mut set = ParamSet::defaults(&PARAMS);
    set.set("observer.kind", &Value::string("extended_state")).unwrap();
    set.set("pole_placement.feedforward", &Value::Bool(true)).unwrap();
    for (name, value) in changes {
        set.set(name, value).unwrap();
    }
    Supervisor::new(&ControllerConfig::from_params(&set).unwrap()).unwrap()
}

fn plant() -> Plant {
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap()
}

const GOAL: DrillGoal = DrillGoal {
    surface_position_m: 0.02,
    depth_m: 0.005,
    feed_rate_m_s: 0.002,
    approach_clearance_m: 0.0,
    rapid_velocity_m_s: 0.0,
    dwell_time_s: 0.2,
    retract_position_m: 0.0,
    peck_depth_m: 0.0,
};

/// Cycles at 1 kHz until the cycle's result (at most `max_steps`); `each(k, sup, plant)` acts
/// before cycle k. Returns every output with the cycle's phase after it.
fn run(sup: &mut Supervisor, plant: &mut Plant, max_steps: usize, mut each: impl FnMut(usize, &mut Supervisor, &mut Plant)) -> Vec<(ControllerOutput, Option<Phase>)> {
    let dt = sup.config().period_s;
    let mut out = Vec::new();
    for k in 0..max_steps {
        each(k, sup, plant);
        let o = sup.update(k as f64 * dt, dt, plant.measured_position_m());
        plant.step(o.command_v);
        out.push((o, sup.cycle().map(|c| c.phase())));
        if sup.cycle().is_some_and(|c| c.finished()) {
            break;
        }
    }
    out
}

fn phases(out: &[(ControllerOutput, Option<Phase>)]) -> Vec<Phase> {
    let mut seen: Vec<Phase> = Vec::new();
    for p in out.iter().filter_map(|(_, p)| *p) {
        if seen.last() != Some(&p) {
            seen.push(p);
        }
    }
    seen
}

/// Settles the axis at rest first (the cycle starts from a measured position).
fn settled(sup: &mut Supervisor, plant: &mut Plant) {
    run(sup, plant, 50, |_, _, _| {});
}

#[test]
fn a_cycle_goes_through_its_phases_and_ends_at_the_retract_position() {
    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    let out = run(&mut sup, &mut p, 20_000, |_, _, _| {});
    assert_eq!(phases(&out), [Phase::Approach, Phase::Feed, Phase::Dwell, Phase::Retract]);
    let result = sup.take_cycle_result().expect("the cycle ended");
    assert!(result.success(), "{}", result.message());
    assert!(result.depth_error_m.abs() < 5e-5, "{result:?}");
    assert!((p.state().position_m - GOAL.retract_position_m).abs() < 1e-4);
    // 19 mm rapid, 6 mm at 2 mm/s (3 s), 0.2 s dwell, 25 mm rapid back.
    assert!(result.cycle_time_s > 3.2 && result.cycle_time_s < 3.6, "{result:?}");
    assert!(!sup.cycle_running() && sup.take_cycle_result().is_none());
}

#[test]
fn pecks_retract_and_return_between_feeds() {
    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&DrillGoal { peck_depth_m: 0.002, ..GOAL }).unwrap();
    let out = run(&mut sup, &mut p, 30_000, |_, _, _| {});
    use Phase::*;
    assert_eq!(phases(&out), [Approach, Feed, PeckRetract, PeckReturn, Feed, PeckRetract, PeckReturn, Feed, Dwell, Retract]);
    assert!(sup.take_cycle_result().unwrap().success());
}

#[test]
fn goals_are_rejected_with_their_reason_and_change_nothing() {
    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    let cases: [(DrillGoal, &str); 9] = [
        (DrillGoal { depth_m: 0.0, ..GOAL }, "depth must be > 0"),
        (DrillGoal { feed_rate_m_s: -0.001, ..GOAL }, "feed_rate must be > 0"),
        (DrillGoal { feed_rate_m_s: 2.0, ..GOAL }, "exceeds limits.max_velocity_m_s"),
        (DrillGoal { surface_position_m: f64::NAN, ..GOAL }, "finite"),
        (DrillGoal { depth_m: 0.2, ..GOAL }, "hole bottom"),
        (DrillGoal { retract_position_m: 0.03, ..GOAL }, "inside the material"),
        (DrillGoal { retract_position_m: -0.5, ..GOAL }, "retract position"),
        (DrillGoal { dwell_time_s: -1.0, ..GOAL }, "dwell_time must be ≥ 0"),
        (DrillGoal { surface_position_m: -0.0005, retract_position_m: -0.01, ..GOAL }, "past the approach point"),
    ];
    for (goal, needle) in cases {
        let e = sup.start_cycle(&goal).unwrap_err().to_string();
        assert!(e.contains(needle), "{goal:?}: {e}");
        assert!(!sup.cycle_running());
    }
    sup.start_cycle(&GOAL).unwrap();
    assert_eq!(sup.start_cycle(&GOAL), Err(GoalRejection::Busy));
    assert!(sup.set_setpoint(0.01).unwrap_err().to_string().contains("drill cycle is running"));
}

#[test]
fn a_preempting_goal_ends_the_running_one() {
    let (mut sup, mut p) = (supervisor(&[("drill.preempt", Value::Bool(true))]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    sup.start_cycle(&DrillGoal { depth_m: 0.003, ..GOAL }).unwrap();
    let out = run(&mut sup, &mut p, 20_000, |_, _, _| {});
    let result = sup.take_cycle_result().unwrap();
    assert!(result.success() && (result.depth_reached_m - 0.003).abs() < 5e-5, "{result:?}");
    assert!(out.len() > 1000);
}

#[test]
fn cancel_mid_feed_retracts_and_says_cancelled() {
    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    let mut cancelled_at = None;
    let out = run(&mut sup, &mut p, 20_000, |_, sup, plant| {
        let deep = plant.state().position_m > GOAL.surface_position_m + 0.002;
        if cancelled_at.is_none() && deep && sup.cycle().map(|c| c.phase()) == Some(Phase::Feed) {
            assert!(sup.cancel_cycle());
            cancelled_at = Some(plant.state().position_m);
        }
    });
    assert!(cancelled_at.is_some(), "reached the feed");
    assert_eq!(phases(&out), [Phase::Approach, Phase::Feed, Phase::Retract]);
    let result = sup.take_cycle_result().unwrap();
    assert_eq!(result.outcome, Outcome::Cancelled);
    assert!(result.message().contains("cancelled"));
    assert!(result.depth_reached_m.is_nan(), "no dwell: {result:?}");
    assert!((p.state().position_m - GOAL.retract_position_m).abs() < 1e-4, "retracted: {}", p.state().position_m);
}

/// Runs a cycle with `fault(k, plant)` acting before every cycle; returns the abort reason and
/// where the axis ended.
fn aborted(changes: &[(&str, Value)], mut fault: impl FnMut(&mut Plant, Phase) -> bool) -> (AbortReason, String, f64) {
    let (mut sup, mut p) = (supervisor(changes), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    let mut stale = false;
    let dt = sup.config().period_s;
    for k in 0..20_000 {
        let phase = sup.cycle().unwrap().phase();
        stale |= fault(&mut p, phase);
        let t = (50 + k) as f64 * dt;
        let o = if stale { sup.update_measured(t, dt, p.measured_position_m(), 0.0) } else { sup.update(t, dt, p.measured_position_m()) };
        p.step(o.command_v);
        if sup.cycle().unwrap().finished() {
            break;
        }
    }
    let r = sup.take_cycle_result().expect("the cycle ended");
    match r.outcome {
        Outcome::Aborted(reason) => (reason, r.message(), p.state().position_m),
        other => panic!("{changes:?}: not aborted: {other:?} {r:?}"),
    }
}

#[test]
fn each_fault_aborts_with_its_reason_and_retracts_when_it_can() {
    // Thrust while feeding in the material, none once the cycle retracts (as the plant's
    // workpiece model acts only while the tool advances).
    let in_feed = |p: &mut Plant, phase: Phase, v: f64| {
        let cutting = phase == Phase::Feed && p.state().position_m > GOAL.surface_position_m;
        p.set_disturbance_v(if cutting { v } else { 0.0 }).unwrap();
        false
    };
    // A jammed bit: 6 V of thrust.
    let (reason, message, end) = aborted(&[], |p, ph| in_feed(p, ph, 6.0));
    assert!(matches!(reason, AbortReason::Thrust { .. }), "{reason:?}");
    assert!(message.contains("drill.max_thrust_v"), "{message}");
    assert!(end.abs() < 1e-4, "retracted: {end}");
    // The axis cannot follow: a following-error bound below what the feed's thrust costs.
    let (reason, message, _) = aborted(&[("drill.max_following_error_m", Value::Double(1e-7))], |_, _| false);
    assert!(matches!(reason, AbortReason::FollowingError { .. }), "{reason:?}");
    assert!(message.contains("drill.max_following_error_m"), "{message}");
    // Saturation: a thrust the drive cannot overcome (12 V > 10 V), with the thrust bound above it.
    // It acts all through the feed (pushed back out, the axis would otherwise chatter at the surface).
    let stall = |p: &mut Plant, phase: Phase| {
        p.set_disturbance_v(if phase == Phase::Feed { 12.0 } else { 0.0 }).unwrap();
        false
    };
    let (reason, message, _) = aborted(&[("drill.max_thrust_v", Value::Double(50.0)), ("drill.max_following_error_m", Value::Double(0.1))], stall);
    assert!(matches!(reason, AbortReason::Saturation { .. }), "{reason:?}");
    assert!(message.contains("drill.max_saturation_s"), "{message}");
    // No measurement: aborts at once, nothing to retract with.
    let (reason, message, end) = aborted(&[], |p, ph| ph == Phase::Feed && p.state().position_m > GOAL.surface_position_m);
    assert_eq!(reason, AbortReason::MeasurementTimeout);
    assert!(message.contains("measurement timeout"), "{message}");
    assert!(end > GOAL.surface_position_m - 1e-3, "stays where it was: {end}");
}

#[test]
fn the_papers_design_drills_too_and_ends_though_friction_holds_it_short() {
    // The paper's reduced-order observer, no feed-forward: it lags and sticks short of a hold,
    // so the retract ends on drill.settle_timeout_s rather than in position.
    let mut set = ParamSet::defaults(&PARAMS);
    set.set("drill.max_following_error_m", &Value::Double(0.01)).unwrap();
    let mut sup = Supervisor::new(&ControllerConfig::from_params(&set).unwrap()).unwrap();
    let mut p = plant();
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    let out = run(&mut sup, &mut p, 20_000, |_, _, _| {});
    assert_eq!(phases(&out), [Phase::Approach, Phase::Feed, Phase::Dwell, Phase::Retract]);
    let r = sup.take_cycle_result().expect("ended");
    assert!(r.success(), "{}", r.message());
    assert!(r.depth_error_m.abs() < 1e-3, "{r:?}");
}

#[test]
fn the_action_messages_carry_the_librarys_values() {
    use feed_controller::messages::{drill_feedback, drill_goal, drill_result};
    let msg = feed_msgs::action::DrillCycleGoal { surface_position: 0.02, depth: 0.005, feed_rate: 0.002, dwell_time: 0.2, peck_depth: 0.001, ..Default::default() };
    assert_eq!(drill_goal(&msg), DrillGoal { peck_depth_m: 0.001, ..GOAL });
    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    run(&mut sup, &mut p, 100, |_, _, _| {});
    let f = drill_feedback(&sup.cycle_feedback().unwrap());
    assert_eq!(f.phase, "approach");
    assert!(f.position > 0.0 && (f.depth_remaining - (0.025 - f.position)).abs() < 1e-12);
    assert!(sup.cancel_cycle());
    run(&mut sup, &mut p, 5000, |_, _, _| {});
    let r = drill_result(&sup.take_cycle_result().unwrap());
    assert!(!r.success && r.message.contains("cancelled") && r.depth_reached.is_nan() && r.cycle_time > 0.0, "{r:?}");
}

#[test]
fn the_thrust_estimate_reads_the_thrust_also_where_adaptive_friction_compensation_takes_part_of_it() {
    // 1.5 V against the feed while cutting; the plant's friction compensated (fixed: the nominal
    // amplitudes, which are the plant's; adaptive, as in drill.yaml,
    // learns what opposes the feed as Coulomb friction, so the ESO's residual alone reads
    // far less than the thrust).
    let thrust_v = 1.5;
    for mode in ["fixed", "adaptive"] {
        let mut sup = supervisor(&[("friction_compensation.mode", Value::string(mode))]);
        let mut p = plant();
        settled(&mut sup, &mut p);
        sup.start_cycle(&GOAL).unwrap();
        let out = run(&mut sup, &mut p, 20_000, |_, sup, p| {
            let cutting = sup.cycle().is_some_and(|c| c.phase() == Phase::Feed) && p.state().position_m > GOAL.surface_position_m + 0.001;
            p.set_disturbance_v(if cutting { thrust_v } else { 0.0 }).unwrap();
        });
        // The last 0.5 s of the feed, the cut well established.
        let feed: Vec<f64> = out.iter().filter(|(o, ph)| *ph == Some(Phase::Feed) && o.position_m > GOAL.surface_position_m + 0.002).map(|(o, _)| o.thrust_estimate_v).collect();
        assert!(feed.len() > 500, "{mode}: {} feed samples in the cut", feed.len());
        let tail = &feed[feed.len() - 500..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - thrust_v).abs() < 0.2, "{mode}: thrust estimate {mean:.3} V for {thrust_v} V");
    }
}

/// Drill cycles run under pole placement: MRAC follows its reference model, whose lag exceeds
/// the following-error bound at a cycle's speeds (a cycle under it aborted in its approach, a
/// switch to it mid-feed aborted the hole 26 mm off). A goal under MRAC is refused with the
/// reason; a switch to MRAC while a cycle runs is refused and changes nothing; after the cycle
/// it is allowed.
#[test]
fn drill_cycles_run_under_pole_placement_and_keep_it_while_they_run() {
    let mrac = |sup: &Supervisor| ControllerConfig { controller: feed_controller::supervisor::ControllerKind::Mrac, ..*sup.config() };
    let (mut sup, mut p) = (supervisor(&[("controller", Value::string("mrac"))]), plant());
    settled(&mut sup, &mut p);
    let e = sup.start_cycle(&GOAL).unwrap_err();
    assert_eq!(e, GoalRejection::NotUnderPolePlacement { controller: "mrac" });
    assert!(e.to_string().contains("reference model") && e.to_string().contains("pole_placement"), "{e}");
    assert!(!sup.cycle_running());

    let (mut sup, mut p) = (supervisor(&[]), plant());
    settled(&mut sup, &mut p);
    sup.start_cycle(&GOAL).unwrap();
    let mut refusals = 0;
    let out = run(&mut sup, &mut p, 20_000, |k, sup, _| {
        if k == 1500 {
            let before = *sup.config();
            let e = sup.reconfigure(&mrac(sup)).unwrap_err().to_string();
            assert!(e.contains("stays pole_placement while a drill cycle runs"), "{e}");
            assert_eq!(*sup.config(), before);
            refusals += 1;
        }
    });
    assert_eq!(refusals, 1);
    assert!(out.iter().all(|(o, _)| o.controller == feed_controller::supervisor::ControllerKind::PolePlacement));
    assert!(sup.take_cycle_result().unwrap().success());
    let to_mrac = mrac(&sup);
    sup.reconfigure(&to_mrac).unwrap();
    assert_eq!(sup.active(), feed_controller::supervisor::ControllerKind::Mrac);
}
