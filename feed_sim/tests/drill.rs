//! The drill cycle offline against the plant's workpiece and thrust (exact, deterministic):
//! issue 12's depth-accuracy figures with precision.yaml + drill.yaml, the summary's `cycle`
//! object, and the breakthrough of a through hole. `-- --nocapture` prints every figure.

use feed_controller::drill::Phase;
use feed_sim::{params_file, SimArgs, SimSetup};

const BLIND: &str = "{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}";


/// paper.yaml's Coulomb 0.2 V + Stribeck 0.1 V times `level`, the 1.5 V thrust at 2 mm/s, and
/// a workpiece `thickness_m` thick at 20 mm.
fn setup(level: f64, thickness_m: f64, goal: &str) -> SimSetup {
    setup_with(level, thickness_m, goal, &[])
}

/// [`setup`] with more `--set`s after its own.
fn setup_with(level: f64, thickness_m: f64, goal: &str, more: &[&str]) -> SimSetup {
    let mut sets = vec![
        format!("feed_plant_sim.friction.coulomb={}", 0.2 * level),
        format!("feed_plant_sim.friction.stribeck={}", 0.1 * level),
        "feed_plant_sim.workpiece.surface_m=0.02".into(),
        format!("feed_plant_sim.workpiece.thickness_m={thickness_m}"),
        "feed_plant_sim.drilling.thrust_v=1.5".into(),
        "feed_plant_sim.drilling.nominal_feed_m_s=0.002".into(),
    ];
    sets.extend(more.iter().map(|s| s.to_string()));
    let args = SimArgs {
        params_files: vec![params_file("precision.yaml"), params_file("drill.yaml")],
        sets,
        cycle_yaml: Some(goal.into()),
        ..SimArgs::default()
    };
    SimSetup::from_args(&args).unwrap()
}

#[test]
fn blind_hole_holds_depth_against_the_thrust_at_every_friction_level() {
    for level in [0.5, 1.0, 2.0] {
        let mut peak_thrust = 0.0f64;
        let run = feed_sim::run(&setup(level, 0.05, BLIND), |r| peak_thrust = peak_thrust.max(r.plant_after.thrust_v)).unwrap();
        let c = run.summary.cycle.expect("a cycle summary");
        println!(
            "blind hole, friction ×{level}: depth error {:+.4} mm, overshoot {:.4} mm, ripple {:.2} mm/s, cycle {:.3} s (peak thrust {peak_thrust:.3} V)",
            c.depth_error * 1e3,
            c.max_overshoot * 1e3,
            c.feed_rate_ripple * 1e3,
            c.cycle_time
        );
        assert!(c.success, "{}", c.message);
        assert!(c.depth_error.abs() <= 0.05e-3, "×{level}: {c:?}");
        assert!(c.max_overshoot <= 0.05e-3, "×{level}: {c:?}");
        assert!((c.depth_reached - c.depth_error - 0.01).abs() < 1e-12);
        // Stick-slip at ×2 friction varies the feed, and the chip's thrust with it (ripple is specified at ×1 only).
        assert!(peak_thrust > 1.4 && peak_thrust < 3.0, "the thrust acted: {peak_thrust} V");
        if level == 1.0 {
            assert!(c.feed_rate_ripple <= 0.5e-3, "{c:?}");
        }
    }
}

/// The chip's stiffness (n·F/c = 12 V/mm) is more than the paper's position gain: with the
/// extended-state observer alone the feed chatters (regenerative, ≈ 95 Hz without friction);
/// the thrust compensation, which knows the chip as the plant does, is what holds the feed.
#[test]
fn without_the_thrust_compensation_the_feed_chatters_against_the_chip() {
    let run = |compensation: bool, friction: f64| {
        let setup = setup_with(friction, 0.05, BLIND, &[&format!("feed_controller.drill.thrust_compensation={compensation}")]);
        feed_sim::run(&setup, |_| {}).unwrap().summary.cycle.expect("a cycle summary")
    };
    for friction in [0.0, 1.0] {
        let (with, without) = (run(true, friction), run(false, friction));
        println!(
            "friction ×{friction}: feed-rate ripple {:.2} mm/s with the thrust compensation, {:.2} mm/s without; overshoot {:.4} / {:.4} mm",
            with.feed_rate_ripple * 1e3,
            without.feed_rate_ripple * 1e3,
            with.max_overshoot * 1e3,
            without.max_overshoot * 1e3
        );
        assert!(with.feed_rate_ripple <= 0.5e-3 && without.feed_rate_ripple > 1.0e-3, "{with:?} / {without:?}");
    }
}

/// Switched off in the middle of the feed, the thrust compensation's last value goes over to the
/// observer, so the command has no step (dropped at once, it lunged the axis 0.25 mm into the
/// material: the bumpless offset and the observer both supplied the thrust). What remains is the
/// feed losing the compensation of the chip's stiffness: 0.062 mm while the chatter settles,
/// against 0.009 mm in a feed that never had it (0.040 mm with the friction adaptation off).
#[test]
fn switching_the_thrust_compensation_off_mid_feed_does_not_lunge() {
    let worst_from_3_s = |sets: Vec<String>, at: Vec<String>| {
        let args = SimArgs {
            params_files: vec![params_file("precision.yaml"), params_file("drill.yaml")],
            sets: [vec!["feed_plant_sim.workpiece.thickness_m=0.05".to_string()], sets].concat(),
            at,
            cycle_yaml: Some(BLIND.into()),
            ..SimArgs::default()
        };
        let mut worst_m = 0.0f64;
        let run = feed_sim::run(&SimSetup::from_args(&args).unwrap(), |s| {
            if (3.0..3.5).contains(&s.output.time_s) {
                worst_m = worst_m.max(s.output.tracking_error_m.abs());
            }
        })
        .unwrap();
        (worst_m, run.summary.cycle.expect("a cycle summary"))
    };
    let (switched_m, c) = worst_from_3_s(vec![], vec!["3:feed_controller.drill.thrust_compensation=false".into()]);
    let (never_m, _) = worst_from_3_s(vec!["feed_controller.drill.thrust_compensation=false".into()], vec![]);
    println!(
        "thrust compensation off at 3 s: |r − y| ≤ {:.4} mm over the next 0.5 s; never on: {:.4} mm",
        switched_m * 1e3,
        never_m * 1e3
    );
    assert!(c.success && c.max_overshoot <= 0.05e-3, "{c:?}");
    assert!(switched_m <= 0.08e-3, "{switched_m} m against {never_m} m");
}

/// Where the axis comes to rest at the bottom is chaotic (stick-slip under the encoder's 1 µm
/// steps): the same goal arriving at another instant, its times rounding differently, ends
/// elsewhere. So every friction level is judged over 150 arrival instants, ×2 included (its feed
/// stick-slips, ripple ≈ 3.5 mm/s, unspecified).
#[test]
fn the_blind_hole_holds_depth_wherever_the_goal_arrives() {
    for level in [0.5, 1.0, 2.0] {
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..150 {
            let after_s = f64::from(i) * 0.0373;
            let mut setup = setup(level, 0.05, BLIND);
            setup.cycle_after_s = after_s;
            let c = feed_sim::run(&setup, |_| {}).unwrap().summary.cycle.expect("a cycle summary");
            assert!(c.success, "×{level}, goal after {after_s} s: {}", c.message);
            assert!(c.max_overshoot <= 0.05e-3 && c.depth_error.abs() <= 0.05e-3, "×{level}, goal after {after_s} s: {c:?}");
            worst = (worst.0.max(c.max_overshoot), worst.1.max(c.depth_error.abs()), worst.2.max(c.feed_rate_ripple));
        }
        println!(
            "blind hole, friction ×{level}, 150 arrival instants: overshoot ≤ {:.4} mm, |depth error| ≤ {:.4} mm, ripple ≤ {:.2} mm/s",
            worst.0 * 1e3,
            worst.1 * 1e3,
            worst.2 * 1e3
        );
    }
}

#[test]
fn through_hole_breakthrough_lunges_less_than_a_tenth_of_a_millimetre() {
    // 10 mm plate, the tip 2 mm past its far side (more than the 1.5 mm point).
    let goal = "{surface_position: 0.02, depth: 0.012, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}";
    let (far, point) = (0.03, 0.0015);
    let mut lunge = 0.0f64;
    let mut thrust_before = 0.0f64;
    let run = feed_sim::run(&setup(1.0, 0.01, goal), |r| {
        let x = r.plant_after.position_m;
        if r.cycle_phase == Some(Phase::Feed) && x > far - point {
            lunge = lunge.max(r.output.position_m - r.output.reference_m);
        }
        if x < far {
            thrust_before = thrust_before.max(r.plant_after.thrust_v);
        }
    })
    .unwrap();
    let c = run.summary.cycle.unwrap();
    println!("through hole: lunge at breakthrough {:.4} mm beyond the reference, overshoot {:.4} mm, thrust before {thrust_before:.3} V", lunge * 1e3, c.max_overshoot * 1e3);
    assert!(c.success, "{}", c.message);
    assert!(thrust_before > 1.4, "it cut before breaking through: {thrust_before} V");
    assert!(lunge <= 0.1e-3 && c.max_overshoot <= 0.1e-3, "lunge {lunge} m, {c:?}");
}

#[test]
fn the_summary_json_has_the_cycle_object_with_the_results_fields() {
    let run = feed_sim::run(&setup(1.0, 0.05, BLIND), |_| {}).unwrap();
    let json = serde_json::to_value(&run.summary).unwrap();
    let cycle = &json["cycle"];
    for field in ["success", "message", "depth_reached", "depth_error", "max_overshoot", "feed_rate_ripple", "cycle_time"] {
        assert!(!cycle[field].is_null(), "cycle.{field} missing: {cycle}");
    }
    // The run ends with the cycle: back at the retract position.
    assert!((run.summary.end.position_m - 0.0).abs() <= 5e-5, "{:?}", run.summary.end);
    assert!((run.summary.duration_s - cycle["cycle_time"].as_f64().unwrap()).abs() < 0.01);
    let again = feed_sim::run(&setup(1.0, 0.05, BLIND), |_| {}).unwrap();
    assert_eq!(serde_json::to_value(&again.summary.cycle).unwrap(), json["cycle"], "deterministic");
}

#[test]
fn a_rejected_goal_fails_the_run_with_the_reason() {
    let Err(e) = feed_sim::run(&setup(1.0, 0.05, "{surface_position: 0.02, depth: 0.0, feed_rate: 0.002}"), |_| {}) else {
        panic!("accepted a zero depth");
    };
    assert!(e.to_string().contains("depth must be > 0"), "{e}");
}

#[test]
fn a_bag_of_the_cycle_gives_feed_report_the_same_per_phase_metrics() {
    // A through hole in two pecks, recorded as feed_sim --bag records it, read as feed_report reads it.
    let goal = "{surface_position: 0.02, depth: 0.012, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0, peck_depth: 0.006}";
    let setup = setup(1.0, 0.01, goal);
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("feed_sim_drill_cycle_bag");
    let _ = std::fs::remove_dir_all(&dir);
    let mut recorder = feed_sim::bag::SimRecorder::create(&dir, &setup).unwrap();
    let sim = feed_sim::run(&setup, |step| recorder.record(step).unwrap()).unwrap();
    recorder.finish().unwrap();
    let from_bag = feed_report::bag::series_from_bag(&dir, None, setup.plant_params.f64("command_limit_v")).unwrap();
    let replayed = feed_report::DrillCycleMetrics::compute(&from_bag.series).expect("the bag has the phases");
    let own = sim.summary.metrics.drill_cycle.clone().expect("feed_sim has them");
    // Equal but for the bag's times, which count from its first stamp (a rounding apart).
    assert_eq!(replayed.phases.len(), own.phases.len());
    for (a, b) in replayed.phases.iter().zip(&own.phases) {
        assert!(a.phase == b.phase && (a.start_s - b.start_s).abs() < 1e-9 && (a.duration_s - b.duration_s).abs() < 1e-9, "{a:?} vs {b:?}");
    }
    for (a, b) in [
        (replayed.depth_error_m, own.depth_error_m),
        (replayed.overshoot_m, own.overshoot_m),
        (replayed.feed_rate_ripple_m_s, own.feed_rate_ripple_m_s),
        (replayed.breakthrough_lead_m, own.breakthrough_lead_m),
    ] {
        assert!((a.unwrap() - b.unwrap()).abs() < 1e-12, "{replayed:?} vs {own:?}");
    }
    print!("{own}");
    let names: Vec<&str> = own.phases.iter().map(|p| p.phase.as_str()).collect();
    assert_eq!(names, ["approach", "feed", "peck_retract", "peck_return", "feed", "dwell", "retract"]);
    let c = sim.summary.cycle.unwrap();
    // The bag's figures agree with the result's: depth error at the end of the dwell (r holds
    // the bottom there, at exactly surface + depth), overshoot beyond it.
    assert!((own.depth_error_m.unwrap() - c.depth_error).abs() < 1e-12, "{own:?} vs {c:?}");
    assert!((own.overshoot_m.unwrap() - c.max_overshoot).abs() < 1e-12);
    assert!(own.approach_time_s > 0.0 && own.retract_time_s > 0.0);
    let feed_s: f64 = own.phases.iter().filter(|p| p.phase == "feed").map(|p| p.duration_s).sum();
    // 19 → 26 mm, then from one clearance above that bottom, 25 → 32 mm, at 2 mm/s.
    assert!((feed_s - 0.014 / 0.002).abs() < 0.05, "{feed_s} s");
    // Through the far side the axis ran ahead of the reference by less than 0.1 mm.
    assert!(own.breakthrough_lead_m.unwrap() <= 0.1e-3, "{own:?}");
}

/// drill.yaml repeats precision.yaml's pole placement so that it is complete on its own (launch
/// files take one params file): every controller parameter both files set has the same value,
/// except the observer's hold band, which drill.yaml widens on purpose.
#[test]
fn drill_yaml_repeats_precision_yaml_s_pole_placement_unchanged() {
    let load = |name: &str| {
        feed_params::load_params_file(&params_file(name), "feed_controller", "/").unwrap().into_iter().collect::<std::collections::BTreeMap<_, _>>()
    };
    let (precision, drill) = (load("precision.yaml"), load("drill.yaml"));
    let mut shared = 0;
    for (name, value) in &drill {
        // The drill cycle's own parameters, and the hold band drill.yaml widens on purpose.
        if name == "observer.hold_deadband_m" || name.starts_with("drill.") {
            continue;
        }
        assert_eq!(Some(value), precision.get(name), "{name}: drill.yaml and precision.yaml disagree");
        shared += 1;
    }
    assert!(shared >= 12, "drill.yaml sets only {shared} of precision.yaml's parameters");
}
