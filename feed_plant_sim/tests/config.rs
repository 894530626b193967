//! The parameter table and the configuration built from it: defaults, rejections with reasons,
//! reconfiguration and reset.

mod common;

use common::config_with;
use feed_params::{ParamSet, ParamType, Value};
use feed_plant_sim::{ConfigError, Plant, PlantConfig, PlantMode, PARAMS};

#[test]
fn the_table_has_the_interface_names_and_defaults() {
    assert_eq!(PARAMS.node, "feed_plant_sim");
    let p = ParamSet::defaults(&PARAMS);
    assert_eq!(p.str("mode"), "realtime");
    assert_eq!(p.f64("rate_hz"), 1000.0);
    assert_eq!(p.f64("friction.coulomb"), 0.2);
    assert_eq!(p.f64("friction.stribeck"), 0.1);
    assert_eq!(p.f64("gain_scale"), 1.0);
    assert_eq!(p.f64("quantization"), 1e-6);
    for name in [
        "model.gain_m_per_v_s3", "model.a1", "model.a0", "damping_scale", "friction.stribeck_velocity_m_s",
        "friction.viscous_v_per_m_s", "command_limit_v", "noise_stddev_m", "stroke.min_m", "stroke.max_m",
        "initial_position_m", "disturbance_v", "command_timeout_s",
    ] {
        assert_eq!(PARAMS.spec(name).unwrap().param_type(), ParamType::Double, "{name}");
    }
    for name in ["noise_seed", "substeps"] {
        assert_eq!(PARAMS.spec(name).unwrap().param_type(), ParamType::Integer, "{name}");
    }
    for spec in PARAMS.params {
        assert!(!spec.description.is_empty(), "{}", spec.name);
        assert!(spec.check(&spec.default).is_ok(), "{}'s default fails its own range", spec.name);
    }
}

#[test]
fn defaults_make_the_paper_plant() {
    let c = PlantConfig::from_params(&ParamSet::defaults(&PARAMS)).unwrap();
    assert_eq!(c, PlantConfig::default());
    assert_eq!(c.mode, PlantMode::Realtime);
    assert_eq!(c.period_s(), 1e-3);
    assert!((c.effective_b0_m_per_s3_v() - 7021.58965).abs() < 1e-9);
    assert_eq!((c.substeps, c.noise_seed), (10, 1));
    assert_eq!(c.command_timeout_s, 0.05);
}

#[test]
fn out_of_range_values_are_refused_by_the_table_with_reasons() {
    let mut p = ParamSet::defaults(&PARAMS);
    for (name, value, needle) in [
        ("mode", Value::string("fast"), "one of realtime, lockstep"),
        ("rate_hz", Value::Double(0.0), "out of range"),
        ("friction.coulomb", Value::Double(-0.1), "out of range"),
        ("gain_scale", Value::Double(f64::NAN), "finite"),
        ("quantization", Value::string("1um"), "wrong type"),
        ("substeps", Value::Integer(0), "out of range"),
        ("noise_seed", Value::Integer(-1), "out of range"),
        ("model.a1", Value::Double(0.0), "out of range"),
    ] {
        let err = p.set(name, &value).unwrap_err().to_string();
        assert!(err.contains(needle), "{name} = {value}: {err}");
    }
    assert!(PlantConfig::from_params(&p).is_ok(), "the refused values changed nothing");
}

#[test]
fn inconsistent_sets_are_refused_by_from_params_with_reasons() {
    type Overrides = &'static [(&'static str, Value)];
    let cases: [(Overrides, &str, &str); 3] = [
        (&[("stroke.min_m", Value::Double(0.2))], "stroke.min_m", "must be below stroke.max_m"),
        (&[("initial_position_m", Value::Double(0.1))], "initial_position_m", "strictly inside the stroke"),
        (
            &[("stroke.min_m", Value::Double(0.01)), ("stroke.max_m", Value::Double(0.05))],
            "initial_position_m",
            "strictly inside",
        ),
    ];
    for (overrides, name, needle) in cases {
        let mut p = ParamSet::defaults(&PARAMS);
        for (n, v) in overrides {
            p.set(n, v).unwrap();
        }
        let err = PlantConfig::from_params(&p).unwrap_err();
        assert_eq!(err.name(), name);
        assert!(err.to_string().contains(needle), "{err}");
    }
}

#[test]
fn hand_built_invalid_configs_are_refused_by_new_and_reconfigure() {
    let mut bad = PlantConfig::default();
    bad.model.command_limit_v = -1.0;
    let err = Plant::new(&bad).unwrap_err();
    assert!(matches!(&err, ConfigError::Invalid { name: "command_limit_v", .. }), "{err}");
    assert!(err.to_string().contains("command_limit_v"));

    let mut plant = Plant::new(&PlantConfig::default()).unwrap();
    for _ in 0..50 {
        plant.step(1.0);
    }
    let before = plant.state();
    let nan = PlantConfig { friction_coulomb_v: f64::NAN, ..PlantConfig::default() };
    assert!(plant.reconfigure(&nan).unwrap_err().to_string().contains("finite"));
    assert_eq!(plant.config(), &PlantConfig::default(), "nothing changed");
    assert_eq!(plant.state(), before);
}

#[test]
fn reconfigure_keeps_the_physical_state_and_applies_the_new_model() {
    let base = config_with(&[("quantization", Value::Double(0.0))]);
    let mut plant = Plant::new(&base).unwrap();
    for _ in 0..100 {
        plant.step(1.0);
    }
    let before = plant.state();
    let mut faster = base.clone();
    faster.gain_scale = 2.0;
    plant.reconfigure(&faster).unwrap();
    assert_eq!(plant.state(), before, "reconfiguring moves nothing");
    let mut reference = Plant::new(&base).unwrap();
    for _ in 0..100 {
        reference.step(1.0);
    }
    let (a, b) = (plant.step(1.0), reference.step(1.0));
    assert!(a.velocity_m_s > b.velocity_m_s, "the doubled gain acts from the next step");
    assert!((a.time_s - 0.101).abs() < 1e-12);
}

#[test]
fn reset_returns_to_the_initial_position_at_rest() {
    let config = config_with(&[("initial_position_m", Value::Double(0.02))]);
    let mut plant = Plant::new(&config).unwrap();
    assert_eq!(plant.state().position_m, 0.02);
    assert!(plant.state().stuck, "at rest under no drive, friction holds it");
    plant.set_disturbance_v(0.1).unwrap();
    for _ in 0..100 {
        plant.step(2.0);
    }
    plant.reset();
    let s = plant.state();
    assert_eq!((s.time_s, s.position_m, s.velocity_m_s, s.acceleration_m_s2), (0.0, 0.02, 0.0, 0.0));
    assert_eq!(plant.external_disturbance_v(), 0.0);
    assert!((plant.measured_position_m() - 0.02).abs() <= 0.5e-6);
}

#[test]
fn period_follows_rate_hz() {
    let plant = Plant::new(&config_with(&[("rate_hz", Value::Integer(2000))])).unwrap();
    assert_eq!(plant.period_s(), 5e-4);
}
