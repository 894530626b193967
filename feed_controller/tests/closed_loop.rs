//! The supervisor closed around the plant simulator (feed_plant_sim, no DDS): the paper's
//! experiment and the errata's numbers, switching, faults.

use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::reference::{ReferenceProfile, Waveform};
use feed_controller::supervisor::{ControllerKind, ControllerOutput, Fault, MracStructure, Supervisor};
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig};

fn controller_params(changes: &[(&str, Value)]) -> ParamSet {
    let mut set = ParamSet::defaults(&PARAMS);
    for (name, value) in changes {
        set.set(name, value).unwrap();
    }
    set
}

fn config(changes: &[(&str, Value)]) -> ControllerConfig {
    ControllerConfig::from_params(&controller_params(changes)).unwrap()
}

fn plant(friction: bool) -> Plant {
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    if !friction {
        set.set("friction.coulomb", &Value::Double(0.0)).unwrap();
        set.set("friction.stribeck", &Value::Double(0.0)).unwrap();
    }
    Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap()
}

/// Runs `steps` cycles at 1 kHz; `each(k, &mut sup)` may act before cycle k.
fn run(
    sup: &mut Supervisor,
    plant: &mut Plant,
    steps: usize,
    mut each: impl FnMut(usize, &mut Supervisor),
) -> Vec<ControllerOutput> {
    let dt = sup.config().period_s;
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        each(k, sup);
        let o = sup.update(k as f64 * dt, dt, plant.measured_position_m());
        plant.step(o.command_v);
        out.push(o);
    }
    out
}

fn peak_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn pole_placement_with_observer_tracks_the_paper_sine_with_the_errata_error() {
    // Friction off, 1 kHz, 20 s, r = 50 mm·sin(4πt): peak r − y over the last 2 s = 4.83 mm.
    let mut sup = Supervisor::new(&config(&[])).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    let out = run(&mut sup, &mut p, 20_000, |_, _| {});
    let peak_mm = 1e3 * peak_abs(out[18_000..].iter().map(|o| o.tracking_error_m));
    println!("PP + observer, no friction: peak tracking error over the last 2 s = {peak_mm:.4} mm");
    // With N = k1 the loop is T(s) = φ(0)/φ(s), φ the designed characteristic polynomial (the
    // observer's error has died out), so the error amplitude is A·|1 − φ(0)/φ(jω)| ≈ A·ω/Kv,
    // Kv = φ(0)/φ'(0) = 130.2 1/s (errata: 4.83 mm). Sampling at 1 kHz and the 1 µm quantum move
    // it by less than one quantum.
    let poles = config(&[]).pole_placement.poles;
    let c = feed_controller::design::characteristic_polynomial::<3>("poles", &poles).unwrap();
    let s = nalgebra::Complex::new(0.0, 4.0 * std::f64::consts::PI);
    let phi = s * s * s + s * s * c[2] + s * c[1] + c[0];
    let expected_mm = 50.0 * (1.0 - c[0] / phi).norm();
    assert!((expected_mm - 4.83).abs() < 5e-3, "{expected_mm}");
    assert!((c[0] / c[1] - 130.2).abs() < 0.05, "Kv = {}", c[0] / c[1]);
    assert!((peak_mm - expected_mm).abs() <= 1e-3, "peak tracking error {peak_mm} mm, expected {expected_mm} mm");
    assert!(out.iter().all(|o| o.model_error_m.is_nan() && o.fault == Fault::None));
    assert!(peak_abs(out.iter().map(|o| o.command_v)) < 10.0, "the paper's sine does not saturate");
}

#[test]
fn feedforward_removes_most_of_the_sine_error() {
    let mut sup = Supervisor::new(&config(&[("pole_placement.feedforward", Value::Bool(true))])).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    let out = run(&mut sup, &mut p, 6_000, |_, _| {});
    let peak_mm = 1e3 * peak_abs(out[4_000..].iter().map(|o| o.tracking_error_m));
    println!("PP + observer + feed-forward, no friction: peak tracking error = {peak_mm:.4} mm");
    assert!(peak_mm < 0.05, "{peak_mm} mm");
}

#[test]
fn unit_step_meets_the_overshoot_spec() {
    // A unit step in the paper's units (1 mm): overshoot ≤ 5 %, inside the 5 % band by 0.02 s.
    let mut sup = Supervisor::new(&config(&[])).unwrap();
    let step = ReferenceProfile {
        waveform: Waveform::Step,
        amplitude_m: 0.001,
        frequency_hz: 0.0,
        offset_m: 0.0,
        phase_rad: 0.0,
        duration_s: 0.0,
    };
    sup.set_profile(&step).unwrap();
    let mut p = plant(false);
    let out = run(&mut sup, &mut p, 300, |_, _| {});
    let peak = out.iter().map(|o| o.position_m).fold(f64::MIN, f64::max);
    let overshoot = (peak - 0.001) / 0.001;
    let settle = out.iter().rposition(|o| (o.position_m - 0.001).abs() > 0.05 * 0.001).map_or(0, |k| k + 1);
    println!("unit step: overshoot {:.2} %, 5 % settling {} ms", 100.0 * overshoot, settle);
    assert!(overshoot <= 0.05 && overshoot > 0.03, "overshoot {overshoot}");
    assert!(settle <= 20, "settling {settle} ms");
    assert!((out.last().unwrap().position_m - 0.001).abs() <= 2e-6, "zero steady-state error (to 1 µm quantisation)");
}

#[test]
fn switching_pole_placement_to_mrac_and_back_is_bumpless() {
    let pp = config(&[]);
    let mut to_mrac = pp;
    to_mrac.controller = ControllerKind::Mrac;
    for structure in [MracStructure::RelativeDegree3, MracStructure::Paper] {
        let mut mrac = to_mrac;
        mrac.mrac_structure = structure;
        let mut sup = Supervisor::new(&pp).unwrap();
        sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
        let mut p = plant(true);
        let (to, back) = (3_000, 6_000);
        let out = run(&mut sup, &mut p, 8_000, |k, s| {
            if k == to {
                s.reconfigure(&mrac).unwrap();
            } else if k == back {
                s.reconfigure(&pp).unwrap();
            }
        });
        assert_eq!(out[to - 1].controller, ControllerKind::PolePlacement);
        assert_eq!(out[to].controller, ControllerKind::Mrac);
        assert_eq!(out[back].controller, ControllerKind::PolePlacement);
        let du = |k: usize| (out[k].command_v - out[k - 1].command_v).abs();
        // At the switch the command takes the outgoing law's step: no larger than its steps before.
        for k in [to, back] {
            let normal = (k - 500..k).map(du).fold(0.0, f64::max);
            println!("{structure:?}: |Δu| at switch {k} = {:.4} V (the outgoing law's per-step change ≤ {normal:.4} V)", du(k));
            assert!(du(k) <= normal, "{structure:?}: jump {} V at {k}, normal {normal} V", du(k));
        }
        // The offset decays: 10 time constants later it is gone, and the loop still tracks.
        // At the switch the offset carries the laws' command difference (MRAC starts from θ = 0).
        assert!(out[to].bumpless_offset_v.abs() > 1e-3, "offset {}", out[to].bumpless_offset_v);
        assert!(out[back + 600].bumpless_offset_v.abs() < 1e-3);
        let late = peak_abs(out[7_000..].iter().map(|o| o.tracking_error_m));
        assert!(late < 0.008, "{structure:?}: tracking after switching back {late} m");
        // Under MRAC the model error is reported, the reference model runs.
        assert!(out[to + 10].model_error_m.is_finite() && out[to + 10].reference_model_m.is_finite());
        assert_eq!(out[to].theta_len, structure.theta_len());
    }
}

#[test]
fn mrac_adapts_only_while_active() {
    // From θ(0) = 0 (the paper's start) so "adapted" is plain to see; the default warm start from
    // the nominal model's θ* is covered by `rd3_warm_start_begins_at_the_matching_parameters`.
    let pp = config(&[("mrac.rd3.warm_start_from_model", Value::Bool(false))]);
    let mut sup = Supervisor::new(&pp).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    let out = run(&mut sup, &mut p, 1_000, |_, _| {});
    assert!(out.last().unwrap().theta().iter().all(|t| *t == 0.0), "inactive MRAC must hold θ");
    let mut mrac = pp;
    mrac.controller = ControllerKind::Mrac;
    sup.reconfigure(&mrac).unwrap();
    let out = run(&mut sup, &mut p, 3_000, |_, _| {});
    assert!(out.last().unwrap().theta().iter().any(|t| *t != 0.0), "active MRAC adapts");
    sup.reset_adaptation();
    assert!(sup.mrac_rd3().theta().iter().all(|t| *t == 0.0));
}

#[test]
fn rd3_warm_start_begins_at_the_matching_parameters() {
    let cfg = config(&[]);
    let model = cfg.model;
    let matching = feed_controller::law::mrac::rd3_matching_parameters(model.gain, model.position_denominator(), &cfg.mrac_rd3)
        .unwrap();
    assert_eq!(&cfg.mrac_rd3.theta_initial[..6], &matching.theta[..]);
    assert_eq!(cfg.mrac_rd3.rho_initial, matching.rho);
    // θ* of the paper's model (errata: [15.509, −5.109, −16.557, −70.732, 106.624, 55.222]).
    assert!((matching.theta[0] - 15.509).abs() < 1e-3 && (matching.theta[4] - 106.624).abs() < 1e-3);
    // A switch from pole placement to a warm-started MRAC tracks at once: no adaptive transient.
    let mut sup = Supervisor::new(&cfg).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    run(&mut sup, &mut p, 2_000, |_, _| {});
    let mut mrac = cfg;
    mrac.controller = ControllerKind::Mrac;
    sup.reconfigure(&mrac).unwrap();
    let out = run(&mut sup, &mut p, 3_000, |_, _| {});
    let worst = peak_abs(out.iter().map(|o| o.tracking_error_m));
    assert!(worst < 0.008, "tracking error after a warm-started switch {worst} m");
}

#[test]
fn invalid_measurement_commands_zero_and_integrates_nothing() {
    let mut sup = Supervisor::new(&config(&[])).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    let dt = 1e-3;
    let out = run(&mut sup, &mut p, 500, |_, _| {});
    let w_before = sup.pole_placement().estimate();
    for (k, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY].into_iter().enumerate() {
        let o = sup.update((500 + k) as f64 * dt, dt, bad);
        assert_eq!(o.command_v, 0.0);
        assert_eq!(o.fault, Fault::InvalidMeasurement);
        assert_eq!(sup.pole_placement().estimate(), w_before, "nothing integrated");
        p.step(0.0);
    }
    // A stale measurement times out (0.1 s default).
    let o = sup.update_measured(0.6, dt, p.measured_position_m(), 0.45);
    assert_eq!((o.command_v, o.fault), (0.0, Fault::MeasurementTimeout));
    // Recovery: the command ramps in from 0 V, no jump.
    let t0 = 0.601;
    let o = sup.update(t0, dt, p.measured_position_m());
    assert_eq!(o.fault, Fault::None);
    assert!(o.command_v.abs() < 1e-9, "resumes from 0 V, got {}", o.command_v);
    let _ = out;
}

#[test]
fn rejected_profile_changes_nothing_and_setpoint_is_reached_at_the_limits() {
    let mut sup = Supervisor::new(&config(&[])).unwrap();
    let mut p = plant(false);
    sup.set_setpoint(0.02).unwrap();
    let bad = ReferenceProfile { amplitude_m: 0.5, ..ReferenceProfile::PAPER_SINE };
    assert!(sup.set_profile(&bad).is_err());
    let fast = ReferenceProfile { frequency_hz: 10.0, ..ReferenceProfile::PAPER_SINE };
    assert!(sup.set_profile(&fast).unwrap_err().to_string().contains("limits.max_velocity_m_s"));
    let out = run(&mut sup, &mut p, 500, |_, _| {});
    // A jump of 20 mm is a jerk-limited move, not a step: never beyond the setpoint, never faster
    // than the limit, at rest there well within 0.5 s.
    let limits = sup.config().limits;
    assert!(out.iter().all(|o| o.reference_m <= 0.02 && o.reference_velocity_m_s.abs() <= limits.max_velocity_m_s));
    assert!(out[1].reference_m < 1e-6, "no jump: {}", out[1].reference_m);
    assert!(out[300..].iter().all(|o| o.reference_m == 0.02));
    assert!((out.last().unwrap().position_m - 0.02).abs() < 2e-6);
}

#[test]
fn retuning_the_active_law_is_bumpless() {
    let base = config(&[]);
    let faster = config(&[
        ("pole_placement.poles_real", Value::DoubleArray(vec![-200.0, -200.0, -800.0].into())),
        ("pole_placement.poles_imag", Value::DoubleArray(vec![150.0, -150.0, 0.0].into())),
    ]);
    let mut sup = Supervisor::new(&base).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(false);
    let out = run(&mut sup, &mut p, 3_000, |k, s| {
        if k == 2_000 {
            s.reconfigure(&faster).unwrap();
        }
    });
    let du = |k: usize| (out[k].command_v - out[k - 1].command_v).abs();
    let normal = (1_500..2_000).map(du).fold(0.0, f64::max);
    assert!(du(2_000) <= normal, "{} vs {normal}", du(2_000));
    assert_eq!(sup.pole_placement().design().poles.map(|p| p.re), [-200.0, -200.0, -800.0]);
}

#[test]
fn sample_spacing_off_rate_hz_by_more_than_5_percent_is_flagged_and_jitter_is_not() {
    use feed_controller::params::ControllerConfig;
    use feed_controller::supervisor::Supervisor;
    let cfg = ControllerConfig::paper_defaults();
    // (mean spacing, jitter, flagged): ±30 % makes spacings of 1.6 periods, no gap of whole ones
    for (spacing, amount, flagged) in [(1.0e-3, 0.2, false), (1.03e-3, 0.2, false), (1.1e-3, 0.2, true), (0.9e-3, 0.2, true), (1.0e-3, 0.3, false)] {
        let mut sup = Supervisor::new(&cfg).unwrap();
        let mut last = None;
        for k in 0..1000 {
            // jitter every other sample around the mean spacing
            let jitter = if k % 2 == 0 { amount * spacing } else { -amount * spacing };
            let t = k as f64 * spacing + if k > 0 { jitter } else { 0.0 };
            last = Some(sup.update(t, spacing, 0.0));
        }
        let out = last.unwrap();
        assert_eq!(out.sample_period_mismatch, flagged, "spacing {spacing}: mean {}", out.measured_period_s);
        assert!((out.measured_period_s - spacing).abs() < 0.02 * spacing, "{}", out.measured_period_s);
    }
}

#[test]
fn lost_samples_are_no_wrong_rate_and_a_source_at_half_the_rate_is() {
    use feed_controller::params::ControllerConfig;
    use feed_controller::supervisor::Supervisor;
    let cfg = ControllerConfig::paper_defaults();
    let dt = cfg.period_s;
    // 10 % of the samples lost (every 10th, and runs of three): the mean spacing is 1.1 periods,
    // the rate is right. A source at 500 Hz: every sample two periods after the last.
    for (lost, flagged) in [(&(|k: usize| k % 10 == 3 || k % 97 < 3) as &dyn Fn(usize) -> bool, false), (&|k: usize| k % 2 == 1, true)] {
        let mut sup = Supervisor::new(&cfg).unwrap();
        let (mut last, mut last_t) = (None, 0.0);
        for k in 0..2000 {
            if k > 0 && lost(k) {
                continue;
            }
            let t = k as f64 * dt;
            last = Some(sup.update(t, if k > 0 { t - last_t } else { dt }, 0.0));
            last_t = t;
        }
        let out = last.unwrap();
        assert_eq!(out.sample_period_mismatch, flagged, "mean spacing {}", out.measured_period_s);
        assert!(out.measured_period_s > 1.05 * dt, "the reported mean spacing is the real one: {}", out.measured_period_s);
    }
}
