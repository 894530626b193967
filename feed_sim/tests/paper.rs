//! The paper's experiment through feed_sim (INTERFACE.md, issue "What it must show"): r = 50 sin(4πt) mm,
//! 1 kHz, 20 s, peaks over the last 2 s. The expected values are the re-derived ones of the errata
//! note, not the paper's printed 2.8 mm / 0.1 mm (see README).

use feed_sim::{run, SimArgs, SimSetup};

const NO_FRICTION: [&str; 2] = ["feed_plant_sim.friction.coulomb=0", "feed_plant_sim.friction.stribeck=0"];

fn setup(sets: &[&str], duration_s: f64) -> SimSetup {
    let args = SimArgs {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        reference_yaml: Some("{waveform: sine, amplitude: 0.05, frequency: 2.0}".into()),
        duration_s: Some(duration_s),
        ..SimArgs::default()
    };
    SimSetup::from_args(&args).expect("valid setup")
}

fn summary(sets: &[&str], duration_s: f64) -> feed_sim::Summary {
    run(&setup(sets, duration_s), |_| {}).expect("run").summary
}

#[test]
fn pole_placement_with_observer_tracks_the_sine_to_4_83_mm() {
    let s = summary(&NO_FRICTION, 20.0);
    assert_eq!(s.controller, "pole_placement");
    assert_eq!(s.steps, 20_000);
    // The designed loop T(s) = φ(0)/φ(s) tracks A sin ωt with the error amplitude A·|1 − φ(0)/φ(jω)|
    // (errata: 4.83 mm); sampling and the 1 µm quantum move it by less than one quantum.
    let poles = feed_controller::params::ControllerConfig::paper_defaults().pole_placement.poles;
    let c = feed_controller::design::characteristic_polynomial::<3>("poles", &poles).unwrap();
    let jw = feed_controller::design::Complex::new(0.0, 4.0 * std::f64::consts::PI);
    let expected_m = 0.05 * (1.0 - c[0] / (jw * jw * jw + jw * jw * c[2] + jw * c[1] + c[0])).norm();
    assert!((expected_m - 4.83e-3).abs() < 5e-6, "{expected_m}");
    let peak_m = s.metrics.tracking_error_m.peak_last_2s;
    assert!((peak_m - expected_m).abs() <= 1e-6, "PP tracking error peak {peak_m} m, expected {expected_m} m");
    assert!(s.metrics.model_error_m.is_none(), "pole placement has no reference model");
}

#[test]
fn mrac_follows_its_reference_model_to_a_hundredth_of_a_millimetre() {
    // r − y of anything that follows its reference model W at 2 Hz is 50·|1 − W(j4π)|: M(s) for the
    // paper scheme (errata: 3.459 mm), M(s)·1000/(s+1000) for relative degree 3 (errata: 4.087 mm).
    let defaults = feed_controller::params::ControllerConfig::paper_defaults();
    let w = 4.0 * std::f64::consts::PI;
    let expected = [
        ("paper", 0.05 * (1.0 - defaults.mrac_paper.reference_model_response(w)).norm(), 3.459e-3),
        ("relative_degree_3", 0.05 * (1.0 - defaults.mrac_rd3.reference_model_response(w)).norm(), 4.087e-3),
    ];
    for (structure, expected_m, errata_m) in expected {
        assert!((expected_m - errata_m).abs() < 5e-7, "{structure}: 50·|1 − W(j4π)| = {expected_m} m");
        let c = format!("feed_controller.mrac.structure={structure}");
        let s = summary(&[NO_FRICTION[0], NO_FRICTION[1], "feed_controller.controller=mrac", &c], 20.0);
        let model = s.metrics.model_error_m.expect("MRAC reports a model error");
        assert!(model.peak_last_2s <= 1e-5, "{structure}: model error peak {} m", model.peak_last_2s);
        // |r − y| and |r − ym| differ by at most |y − ym|; one 1 µm quantum covers the quantised y,
        // the sampled peak and the model's discretisation.
        let tracking_m = s.metrics.tracking_error_m.peak_last_2s;
        let band_m = model.peak_last_2s + 1e-6;
        assert!((tracking_m - expected_m).abs() <= band_m, "{structure}: tracking {tracking_m} m, expected {expected_m} ± {band_m} m");
    }
}

#[test]
fn every_controller_stays_bounded_for_60_s_with_friction() {
    for sets in [
        vec!["feed_controller.controller=pole_placement"],
        vec!["feed_controller.controller=mrac", "feed_controller.mrac.structure=paper"],
        vec!["feed_controller.controller=mrac", "feed_controller.mrac.structure=relative_degree_3"],
    ] {
        let s = summary(&sets, 60.0);
        let tracking = s.metrics.tracking_error_m.peak_last_2s;
        assert!(tracking.is_finite() && tracking < 0.01, "{sets:?}: tracking error peak {tracking} m");
        assert!(s.metrics.command_v.saturated_time_s < 1.0, "{sets:?}: saturated {} s", s.metrics.command_v.saturated_time_s);
    }
}

#[test]
fn a_unit_step_meets_the_overshoot_spec() {
    // A 1 mm step (the paper's "unit step" in its mm units), no friction: overshoot ≤ 5 %.
    let args = SimArgs {
        sets: NO_FRICTION.iter().map(|s| s.to_string()).collect(),
        reference_yaml: Some("{waveform: step, amplitude: 0.001}".into()),
        duration_s: Some(0.5),
        ..SimArgs::default()
    };
    let sim = run(&SimSetup::from_args(&args).unwrap(), |_| {}).unwrap();
    let peak = sim.series.position_m().iter().cloned().fold(f64::MIN, f64::max);
    let last = *sim.series.position_m().last().unwrap();
    let overshoot = (peak - 0.001) / 0.001;
    assert!((last - 0.001).abs() <= 2e-6, "settles at the step: {last}");
    assert!(overshoot <= 0.05, "overshoot {:.2} %", overshoot * 100.0);
    assert!(overshoot > 0.01, "the dominant pair does overshoot a little: {:.2} %", overshoot * 100.0);
}

#[test]
fn same_inputs_give_the_same_trajectory_to_the_last_bit() {
    let sets = ["feed_controller.controller=mrac", "feed_plant_sim.noise_stddev_m=1e-6"];
    let a = run(&setup(&sets, 2.0), |_| {}).unwrap();
    let b = run(&setup(&sets, 2.0), |_| {}).unwrap();
    assert_eq!(a.series.position_m(), b.series.position_m());
    assert_eq!(a.series.command_v(), b.series.command_v());
    let (ja, jb) = (serde_json::to_value(&a.summary.metrics).unwrap(), serde_json::to_value(&b.summary.metrics).unwrap());
    assert_eq!(ja, jb);
}

#[test]
fn a_scheduled_switch_to_mrac_is_bumpless() {
    let args = SimArgs { at: vec!["5:feed_controller.controller=mrac".into()], duration_s: Some(8.0), ..SimArgs::default() };
    let sim = run(&SimSetup::from_args(&args).unwrap(), |_| {}).unwrap();
    let u = sim.series.command_v();
    let t = sim.series.time_s();
    let k = t.iter().position(|&t| t >= 5.0).unwrap();
    let jump = (u[k] - u[k - 1]).abs();
    let typical = (u[k - 1] - u[k - 2]).abs();
    assert!(jump < 0.5, "command jump at the switch {jump} V");
    assert!(jump <= 3.0 * typical + 1e-3, "jump {jump} V against a normal step of {typical} V");
    assert_eq!(sim.summary.controller, "mrac");
    assert_eq!(sim.series.segments().len(), 2);
}

#[test]
fn the_readme_convergence_times_from_theta_zero_are_reproduced() {
    // Regression values, not independent figures: the README's results table (the last time the
    // model error is ≥ 0.1 mm, friction off, θ(0) = 0). The property behind them, convergence with
    // an envelope that shrinks every period, is checked in the laws' own tests.
    for (structure, readme_s) in [("paper", 1.60), ("relative_degree_3", 2.73)] {
        let c = format!("feed_controller.mrac.structure={structure}");
        let sets = [NO_FRICTION[0], NO_FRICTION[1], "feed_controller.controller=mrac", &c, "feed_controller.mrac.rd3.warm_start_from_model=false"];
        let model = summary(&sets, 20.0).metrics.model_error_m.expect("MRAC reports a model error");
        assert!((model.last_above_1e_4_s - readme_s).abs() <= 0.005, "{structure}: {} s, README {readme_s} s", model.last_above_1e_4_s);
    }
}
