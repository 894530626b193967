//! The linear plant (Eq. 5 times 1/s) against its analytic continuous step response.

mod common;

use common::{analytic_step_position, analytic_step_velocity, config_with, linear_config};
use feed_params::Value;
use feed_model::FeedModel;
use feed_plant_sim::Plant;

const B0_M: f64 = FeedModel::PAPER_SI.gain;
const PAPER_A1_PER_S: f64 = FeedModel::PAPER_SI.a1;
const PAPER_A0_PER_S2: f64 = FeedModel::PAPER_SI.a0;

#[test]
fn step_response_matches_the_analytic_solution_at_every_sample() {
    let mut config = linear_config();
    config.stroke_min_m = -10.0;
    config.stroke_max_m = 10.0;
    let mut plant = Plant::new(&config).unwrap();
    let volts = 1.5;
    let mut worst_position_m: f64 = 0.0;
    let mut worst_velocity_m_s: f64 = 0.0;
    for k in 1..=2000 {
        let s = plant.step(volts);
        let t = k as f64 * 1e-3;
        assert!((s.time_s - t).abs() < 1e-12);
        let x = volts * analytic_step_position(B0_M, PAPER_A1_PER_S, PAPER_A0_PER_S2, t);
        let v = volts * analytic_step_velocity(B0_M, PAPER_A1_PER_S, PAPER_A0_PER_S2, t);
        worst_position_m = worst_position_m.max((s.position_m - x).abs());
        worst_velocity_m_s = worst_velocity_m_s.max((s.velocity_m_s - v).abs());
        assert_eq!(plant.measured_position_m(), s.position_m, "no quantisation, no noise");
    }
    // 2 s at ≈ 0.3 m/s is 0.6 m of travel (hence the widened stroke).
    assert!(plant.state().position_m > 0.5);
    assert!(worst_position_m < 1e-12, "position error {worst_position_m} m");
    assert!(worst_velocity_m_s < 1e-11, "velocity error {worst_velocity_m_s} m/s");
}

#[test]
fn dc_speed_gain_is_about_199_mm_s_per_volt() {
    let mut plant = Plant::new(&linear_config()).unwrap();
    // e^{−σ t} with σ = a1/2 is below 1e-8 after 0.6 s.
    for _ in 0..600 {
        plant.step(0.2);
    }
    let gain = plant.state().velocity_m_s / 0.2;
    assert!((gain - B0_M / PAPER_A0_PER_S2).abs() < 1e-8, "{gain}");
    assert!((gain - 0.199).abs() < 0.001);
}

#[test]
fn gain_scale_multiplies_the_response() {
    let base = linear_config();
    let mut scaled = base.clone();
    scaled.gain_scale = 1.7;
    let mut a = Plant::new(&base).unwrap();
    let mut b = Plant::new(&scaled).unwrap();
    for _ in 0..150 {
        let (sa, sb) = (a.step(0.3), b.step(0.3));
        assert!((sb.position_m - 1.7 * sa.position_m).abs() <= 1e-12 + 1e-9 * sa.position_m.abs());
    }
}

#[test]
fn damping_scale_multiplies_a1() {
    let mut config = linear_config();
    config.damping_scale = 2.0;
    let mut plant = Plant::new(&config).unwrap();
    for k in 1..=200 {
        let t = k as f64 * 1e-3;
        let x = analytic_step_position(B0_M, 2.0 * PAPER_A1_PER_S, PAPER_A0_PER_S2, t);
        assert!((plant.step(1.0).position_m - x).abs() < 1e-12);
    }
}

#[test]
fn sub_stepping_changes_nothing_in_the_linear_part() {
    // Viscous friction is linear and folded into the model; with a tiny Coulomb term the sub-stepped
    // path runs, and must agree with the exact full-period path up to that term's effect.
    let exact = config_with(&[
        ("friction.coulomb", Value::Double(0.0)),
        ("friction.stribeck", Value::Double(0.0)),
        ("quantization", Value::Double(0.0)),
    ]);
    let mut substepped = exact.clone();
    substepped.friction_coulomb_v = 1e-12;
    substepped.substeps = 37;
    let mut a = Plant::new(&exact).unwrap();
    let mut b = Plant::new(&substepped).unwrap();
    for k in 0..500 {
        let u = (k as f64 * 0.02).sin();
        let (sa, sb) = (a.step(u), b.step(u));
        assert!((sa.position_m - sb.position_m).abs() < 1e-12, "step {k}");
    }
}

#[test]
fn viscous_friction_lowers_the_steady_speed() {
    let mut config = linear_config();
    config.friction_viscous_v_per_m_s = 2.0;
    let mut plant = Plant::new(&config).unwrap();
    for _ in 0..600 {
        plant.step(0.2);
    }
    // v = K (u − c v)  ⇒  v = K u / (1 + K c), with K = b0/a0.
    let k = B0_M / PAPER_A0_PER_S2;
    let expected = k * 0.2 / (1.0 + k * 2.0);
    let s = plant.state();
    assert!((s.velocity_m_s - expected).abs() < 1e-9, "{} vs {expected}", s.velocity_m_s);
    assert!((s.friction_v - 2.0 * s.velocity_m_s).abs() < 1e-12);
}
