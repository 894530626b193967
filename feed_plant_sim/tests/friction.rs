//! Eq. 3's friction with the Karnopp stick model: held below breakaway without chatter, moving above.

mod common;

use common::config_with;
use feed_params::Value;
use feed_plant_sim::{Plant, PlantConfig};

fn friction_config() -> PlantConfig {
    // The paper-plausible set (defaults): Coulomb 0.2 V + Stribeck 0.1 V, breakaway 0.3 V.
    config_with(&[("quantization", Value::Double(0.0))])
}

#[test]
fn a_constant_command_below_breakaway_keeps_the_axis_stuck_without_chatter() {
    for volts in [0.0, 0.1, 0.29, -0.29] {
        let mut plant = Plant::new(&friction_config()).unwrap();
        for _ in 0..3000 {
            let s = plant.step(volts);
            assert!(s.stuck, "{volts} V");
            assert_eq!(s.position_m, 0.0, "{volts} V: not a single bit of creep");
            assert_eq!(s.velocity_m_s, 0.0);
            assert_eq!(s.acceleration_m_s2, 0.0);
            assert!((s.friction_v - volts).abs() < 1e-15, "static friction balances the drive");
        }
    }
}

#[test]
fn above_breakaway_the_axis_moves_at_the_speed_friction_leaves() {
    let mut plant = Plant::new(&friction_config()).unwrap();
    let first = plant.step(0.5);
    assert!(!first.stuck && first.velocity_m_s > 0.0);
    for _ in 0..400 {
        plant.step(0.5);
    }
    let s = plant.state();
    // Steady sliding at v ≫ v_s: only Coulomb remains, v = K (u − Fc) with K = b0/a0 ≈ 0.199 m/s/V.
    let k = feed_model::FeedModel::PAPER_SI.dc_speed_gain();
    assert!((s.velocity_m_s - k * (0.5 - 0.2)).abs() < 2e-5, "{}", s.velocity_m_s);
    assert!((s.friction_v - 0.2).abs() < 1e-3);
}

#[test]
fn just_below_and_just_above_breakaway() {
    let mut below = Plant::new(&friction_config()).unwrap();
    let mut above = Plant::new(&friction_config()).unwrap();
    for _ in 0..500 {
        below.step(0.2999);
        above.step(0.3001);
    }
    assert_eq!(below.state().position_m, 0.0);
    assert!(above.state().position_m > 0.0);
}

#[test]
fn after_the_command_drops_the_axis_stops_and_stays_stopped() {
    let mut plant = Plant::new(&friction_config()).unwrap();
    for _ in 0..200 {
        plant.step(1.0);
    }
    let moving = plant.state();
    assert!(moving.velocity_m_s > 0.1);
    // Drop to a command below breakaway: the axis decelerates, reverses at most once, sticks.
    for _ in 0..200 {
        plant.step(0.1);
    }
    let stopped = plant.state();
    assert!(stopped.stuck);
    for _ in 0..2000 {
        let s = plant.step(0.1);
        assert!(s.stuck);
        assert_eq!(s.position_m, stopped.position_m);
        assert_eq!(s.velocity_m_s, 0.0);
    }
}

#[test]
fn slow_sine_command_sticks_once_per_reversal_and_breaks_away_at_breakaway() {
    // u = 0.6 sin(π t) V: |u| exceeds the 0.3 V breakaway from 1/6 s after each zero crossing.
    let mut plant = Plant::new(&friction_config()).unwrap();
    let mut stick_starts = Vec::new();
    let mut slip_starts = Vec::new();
    let mut was_stuck = false;
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let s = plant.step(0.6 * (std::f64::consts::PI * t).sin());
        if s.stuck {
            assert_eq!((s.velocity_m_s, s.acceleration_m_s2), (0.0, 0.0), "held exactly at t = {t}");
        }
        match (was_stuck, s.stuck) {
            (false, true) => stick_starts.push(t),
            (true, false) => slip_starts.push(t),
            _ => {}
        }
        was_stuck = s.stuck;
    }
    // Stuck from the start, then once before each of the 4 reversals (t = 1, 2, 3, 4): no chatter.
    assert_eq!(stick_starts.len(), 5, "stick phases start at {stick_starts:?}");
    assert_eq!(slip_starts.len(), 4, "slip phases start at {slip_starts:?}");
    for (i, t) in slip_starts.iter().enumerate() {
        let breakaway_time = i as f64 + 1.0 / 6.0;
        assert!((t - breakaway_time).abs() <= 1.5e-3, "slip {i} at {t}, breakaway at {breakaway_time}");
    }
    // Each stick phase begins after the command has fallen below breakaway, before it reverses.
    for (i, t) in stick_starts.iter().enumerate().skip(1) {
        assert!(*t > i as f64 - 1.0 / 6.0 && *t < i as f64, "stick {i} at {t}");
    }
}

#[test]
fn a_disturbance_opposing_the_drive_can_hold_the_axis() {
    let mut config = friction_config();
    config.disturbance_v = 0.3;
    let mut plant = Plant::new(&config).unwrap();
    for _ in 0..500 {
        let s = plant.step(0.5); // net 0.2 V < 0.3 V breakaway
        assert!(s.stuck);
        assert!((s.disturbance_v - 0.3).abs() < 1e-15);
    }
    // The external input adds to the parameter: −0.3 V cancels it, and 0.5 V breaks away.
    plant.set_disturbance_v(-0.3).unwrap();
    for _ in 0..100 {
        plant.step(0.5);
    }
    assert!(plant.state().position_m > 0.0);
    assert!(!plant.state().stuck);
}

#[test]
fn a_disturbance_alone_above_breakaway_pushes_the_axis_back() {
    let mut plant = Plant::new(&friction_config()).unwrap();
    plant.set_disturbance_v(1.0).unwrap();
    for _ in 0..100 {
        plant.step(0.0);
    }
    assert!(plant.state().position_m < 0.0, "thrust pushes against positive feed");
}

#[test]
fn a_non_finite_disturbance_is_refused_and_changes_nothing() {
    let mut plant = Plant::new(&friction_config()).unwrap();
    plant.set_disturbance_v(0.05).unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = plant.set_disturbance_v(bad).unwrap_err();
        assert!(err.to_string().contains("finite"), "{err}");
    }
    assert_eq!(plant.external_disturbance_v(), 0.05);
}
