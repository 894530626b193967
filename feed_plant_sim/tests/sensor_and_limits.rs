//! The position sensor (quantisation, seeded noise), saturation, NaN commands and the end stops.

mod common;

use common::{config_with, linear_config};
use feed_params::Value;
use feed_plant_sim::{quantize, Plant};

#[test]
fn quantisation_rounds_to_the_encoder_step() {
    let mut plant = Plant::new(&config_with(&[("quantization", Value::Double(1e-6))])).unwrap();
    let mut distinct_errors = 0;
    for k in 0..300 {
        let s = plant.step(if k < 150 { 0.5 } else { -0.5 });
        let measured = plant.measured_position_m();
        let counts = measured / 1e-6;
        assert!((counts - counts.round()).abs() < 1e-6, "{measured} is not on the 1 µm grid");
        assert!((measured - s.position_m).abs() <= 0.5e-6 + 1e-15);
        if measured != s.position_m {
            distinct_errors += 1;
        }
    }
    assert!(distinct_errors > 100, "quantisation actually acted");
    assert_eq!(quantize(2.4e-6, 1e-6), 2e-6);
    assert_eq!(quantize(-2.6e-6, 1e-6), -3e-6);
    assert_eq!(quantize(1.23456789e-3, 0.0), 1.23456789e-3, "0 = off");
}

fn noisy_readings(seed: i64, steps: usize) -> Vec<u64> {
    let config = config_with(&[
        ("noise_stddev_m", Value::Double(1e-5)),
        ("noise_seed", Value::Integer(seed)),
        ("quantization", Value::Double(0.0)),
    ]);
    let mut plant = Plant::new(&config).unwrap();
    (0..steps)
        .map(|k| {
            plant.step((k as f64 * 0.01).sin());
            plant.measured_position_m().to_bits()
        })
        .collect()
}

#[test]
fn noise_is_deterministic_for_a_seed_and_differs_between_seeds() {
    assert_eq!(noisy_readings(42, 500), noisy_readings(42, 500));
    assert_ne!(noisy_readings(42, 500), noisy_readings(43, 500));
}

#[test]
fn noise_has_the_configured_standard_deviation_and_reset_replays_it() {
    let config = config_with(&[("noise_stddev_m", Value::Double(2e-5)), ("quantization", Value::Double(0.0))]);
    let mut plant = Plant::new(&config).unwrap();
    let mut first = Vec::new();
    for _ in 0..20000 {
        let s = plant.step(0.0); // stuck at 0 (friction on): the reading is pure noise
        first.push(plant.measured_position_m() - s.position_m);
    }
    let n = first.len() as f64;
    let mean = first.iter().sum::<f64>() / n;
    let std = (first.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 1e-6, "{mean}");
    assert!((std / 2e-5 - 1.0).abs() < 0.02, "{std}");
    plant.reset();
    for e in first.iter().take(100) {
        let s = plant.step(0.0);
        assert_eq!((plant.measured_position_m() - s.position_m).to_bits(), e.to_bits());
    }
}

#[test]
fn commands_saturate_at_command_limit_v() {
    let mut plant = Plant::new(&linear_config()).unwrap();
    assert_eq!(plant.step(100.0).applied_voltage_v, 10.0);
    assert_eq!(plant.step(-3.0).applied_voltage_v, -3.0);
    assert_eq!(plant.step(f64::NEG_INFINITY).applied_voltage_v, -10.0);
    let mut config = linear_config();
    config.model.command_limit_v = 2.5;
    let mut a = Plant::new(&config).unwrap();
    let mut b = Plant::new(&config).unwrap();
    for _ in 0..50 {
        a.step(2.5);
        b.step(7.0);
    }
    assert_eq!(a.state(), b.state(), "anything beyond the limit acts as the limit");
}

#[test]
fn a_nan_command_is_taken_as_zero_volts_and_counted() {
    let mut with_nan = Plant::new(&linear_config()).unwrap();
    let mut with_zero = Plant::new(&linear_config()).unwrap();
    for k in 0..100 {
        let u = if k % 10 == 3 { f64::NAN } else { 1.0 };
        let s = with_nan.step(u);
        let z = with_zero.step(if u.is_nan() { 0.0 } else { u });
        assert_eq!(s, z);
        assert!(s.position_m.is_finite());
    }
    assert_eq!(with_nan.nan_commands(), 10);
    with_nan.reset();
    assert_eq!(with_nan.nan_commands(), 0);
}

#[test]
fn the_end_stops_clamp_position_and_zero_motion_into_them() {
    for (volts, stop) in [(5.0, 0.1), (-5.0, -0.1)] {
        let mut plant = Plant::new(&linear_config()).unwrap();
        let mut reached = None;
        for k in 0..1000 {
            let s = plant.step(volts);
            assert!(s.position_m >= -0.1 && s.position_m <= 0.1);
            if s.at_end_stop {
                reached.get_or_insert(k);
                assert_eq!(s.position_m, stop);
                assert_eq!(s.velocity_m_s, 0.0, "inelastic stop");
                assert_eq!(s.acceleration_m_s2, 0.0);
            }
        }
        let first = reached.expect("a 5 V push for 1 s must reach the stop");
        assert!(first < 200);
        // Pulling away leaves the stop at once.
        let s = plant.step(-volts);
        assert!(!s.at_end_stop);
        assert!(s.position_m.abs() < 0.1);
    }
}

#[test]
fn end_stops_also_hold_with_friction_sub_stepping() {
    let mut plant = Plant::new(&config_with(&[("stroke.max_m", Value::Double(0.01))])).unwrap();
    for _ in 0..500 {
        let s = plant.step(3.0);
        assert!(s.position_m <= 0.01);
    }
    let s = plant.state();
    assert!(s.at_end_stop);
    assert_eq!((s.position_m, s.velocity_m_s), (0.01, 0.0));
}
