//! The parameter table and the configuration builder: configure succeeds on the defaults, every
//! row is documented, cross checks reject bad sets with reasons and change nothing.

use feed_controller::params::{ConfigError, ControllerConfig, ControllerKind, MracStructure, PARAMS};
use feed_params::{ParamSet, Range, Value};

fn arr(v: &[f64]) -> Value {
    Value::DoubleArray(v.to_vec().into())
}

#[test]
fn configure_success_with_the_defaults() {
    let cfg = ControllerConfig::from_params(&ParamSet::defaults(&PARAMS)).unwrap();
    assert_eq!(cfg.controller, ControllerKind::PolePlacement);
    assert_eq!(cfg.mrac_structure, MracStructure::RelativeDegree3);
    assert_eq!((cfg.rate_hz, cfg.period_s, cfg.model.command_limit_v), (1000.0, 1e-3, 10.0));
    // The tables' SI model, in the laws' mm: the paper's own numbers, bit for bit.
    assert_eq!(cfg.model, feed_controller::design::PlantModel::PAPER);
    // The design was done: K as the errata computes it, N = k1.
    let k = cfg.pole_placement.k;
    assert!((k[0] - 5.0479).abs() < 5e-5 && (k[2] - 1.3995e-4).abs() < 5e-8);
    assert!((cfg.pole_placement.n_ref - k[0]).abs() < 1e-9);
    assert!((cfg.pole_placement.observer.g[0] + 17_675.08).abs() < 1e-6);
    assert!(!cfg.pole_placement.feedforward);
    // The MRAC rows reach the colleague's configuration structs.
    assert_eq!(cfg.mrac_paper.lambda, 10.0);
    assert_eq!(cfg.mrac_paper.adaptation_gain, 0.3);
    assert_eq!(cfg.mrac_rd3.adaptation_gains, [0.2, 20.0, 20.0, 0.2, 0.2, 0.2]);
    // ρ(0) and θ(0) are the nominal model's matching parameters (mrac.rd3.warm_start_from_model), not
    // the table's mrac.rd3.rho_initial, which applies only when warm start is off.
    assert_eq!(cfg.mrac_rd3.rho_gain, 2.0);
    assert!((cfg.mrac_rd3.rho_initial - 0.06448).abs() < 1e-5, "ρ* = kp/km, got {}", cfg.mrac_rd3.rho_initial);
    assert_eq!((cfg.mrac_rd3.filter_pole, cfg.mrac_rd3.model_pole), (300.0, 1000.0));
    assert_eq!(cfg.mrac_rd3.theta_initial_len, 6, "warm start from θ*");
    assert_eq!((cfg.stroke.min_m, cfg.stroke.max_m), (-0.1, 0.1));
    assert_eq!((cfg.measurement_timeout_s, cfg.bumpless_transfer_time_s), (0.1, 0.05));
    assert_eq!(cfg, ControllerConfig::paper_defaults());
}

#[test]
fn every_row_is_documented_and_its_default_passes_its_own_range() {
    let names = [
        "controller", "rate_hz", "command_limit_v", "model.gain_m_per_v_s3", "model.a1", "model.a0",
        "pole_placement.poles_real", "pole_placement.poles_imag", "observer.poles_real", "observer.poles_imag",
        "pole_placement.feedforward", "stroke.min_m", "stroke.max_m", "measurement_timeout_s",
        "bumpless.transfer_time_s", "mrac.structure", "mrac.adaptation_enabled", "mrac.theta_initial",
        "mrac.reference_model.a1", "mrac.reference_model.a0", "mrac.paper.lambda", "mrac.paper.b_lambda",
        "mrac.paper.a", "mrac.paper.adaptation_gain", "mrac.rd3.filter_pole", "mrac.rd3.model_pole",
        "mrac.rd3.adaptation_gains", "mrac.rd3.rho_gain", "mrac.rd3.rho_initial", "mrac.leakage",
        "mrac.theta_norm_max",
    ];
    for name in names {
        assert!(PARAMS.spec(name).is_some(), "missing {name}");
    }
    assert_eq!(PARAMS.node, "feed_controller");
    for spec in PARAMS.params {
        assert!(spec.description.len() > 20, "{}: describe it for a user", spec.name);
        assert_eq!(spec.check(&spec.default), Ok(spec.default.clone()), "{}", spec.name);
        let needs_unit = matches!(spec.default, Value::Double(_)) && !matches!(spec.range, Range::OneOf(_));
        if needs_unit && !spec.name.contains("gain") && spec.name != "mrac.theta_norm_max" && spec.name != "mrac.rd3.rho_initial" {
            assert!(!spec.unit.is_empty(), "{} has no unit", spec.name);
        }
    }
    let md = PARAMS.markdown();
    assert!(md.contains("`mrac.theta_initial` | double array | `[]`"));
    assert!(md.contains("one of pole_placement, mrac"));
}

#[test]
fn cross_checks_reject_with_a_reason_and_change_nothing() {
    let base = ParamSet::defaults(&PARAMS);
    let cases: Vec<(&str, Value, &str)> = vec![
        ("pole_placement.poles_imag", arr(&[157.35, 157.35, 0.0]), "conjugate"),
        ("pole_placement.poles_real", arr(&[-150.0, 0.0, -750.0]), "stable"),
        ("observer.poles_imag", arr(&[10.0, 0.0]), "conjugate"),
        ("stroke.min_m", Value::Double(0.2), "greater than stroke.min_m"),
        ("mrac.theta_initial", arr(&[1.0, 2.0, 3.0]), "needs 6"),
        ("mrac.paper.a", Value::Double(700.0), "mrac.paper.a"),
        ("rate_hz", Value::Double(10.0), "too slow"),
        ("mrac.rd3.adaptation_gains", arr(&[0.2, 0.0, 20.0, 0.2, 0.2, 0.2]), "each > 0"),
    ];
    for (name, value, needle) in cases {
        let err = ControllerConfig::with_change(&base, name, &value, true).unwrap_err();
        assert!(err.to_string().contains(needle), "{name}={value}: {err}");
    }
    // Per-value errors from feed_params come through too, and the base set is untouched.
    let err = ControllerConfig::with_change(&base, "controller", &Value::string("pid"), true).unwrap_err();
    assert!(matches!(err, ConfigError::Param(ref m) if m.contains("pole_placement")), "{err}");
    assert_eq!(base.str("controller"), "pole_placement");
    assert!(ControllerConfig::from_params(&base).is_ok());
}

#[test]
fn warm_start_theta_goes_to_the_selected_structure_only() {
    let base = ParamSet::defaults(&PARAMS);
    // A θ(0) of the rd3 structure's length: its matching point for the nominal model.
    let defaults = ControllerConfig::paper_defaults();
    let model = defaults.model;
    let theta = feed_controller::law::mrac::rd3_matching_parameters(model.gain, model.position_denominator(), &defaults.mrac_rd3)
        .unwrap()
        .theta;
    let (set, cfg) = ControllerConfig::with_change(&base, "mrac.theta_initial", &arr(&theta), true).unwrap();
    assert_eq!(cfg.mrac_rd3.theta_initial_len, 6);
    assert_eq!(&cfg.mrac_rd3.theta_initial[..6], &theta);
    assert_eq!(cfg.mrac_paper.theta_initial_len, 0);
    // Switching to the paper structure with 6 values is refused (it has 4 parameters).
    let err = ControllerConfig::with_change(&set, "mrac.structure", &Value::string("paper"), true).unwrap_err();
    assert!(err.to_string().contains("needs 4"), "{err}");
}

#[test]
fn a_retuned_pole_set_is_designed_at_the_new_rate() {
    let base = ParamSet::defaults(&PARAMS);
    let (_, cfg) = ControllerConfig::with_change(&base, "rate_hz", &Value::Integer(2000), true).unwrap();
    assert_eq!(cfg.period_s, 5e-4);
    assert_eq!(cfg.pole_placement.dt_s, 5e-4);
    let slow = ControllerConfig::paper_defaults();
    assert_ne!(cfg.pole_placement.phi, slow.pole_placement.phi);
    assert_eq!(cfg.pole_placement.k, slow.pole_placement.k, "K is continuous-time");
}
