//! Helpers shared by the integration tests.
#![allow(dead_code)]

use feed_params::{ParamSet, Value};
use feed_plant_sim::{PlantConfig, PARAMS};

/// A configuration from the table's defaults with some parameters overridden, as a params file would.
pub fn config_with(overrides: &[(&str, Value)]) -> PlantConfig {
    let mut params = ParamSet::defaults(&PARAMS);
    for (name, value) in overrides {
        params.set(name, value).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    PlantConfig::from_params(&params).unwrap()
}

/// The linear plant: no friction, exact sensor.
pub fn linear_config() -> PlantConfig {
    config_with(&[
        ("friction.coulomb", Value::Double(0.0)),
        ("friction.stribeck", Value::Double(0.0)),
        ("quantization", Value::Double(0.0)),
    ])
}

/// Continuous-time position step response of b0/(s(s² + a1 s + a0)) to a unit step, from rest:
/// x(t) = b0 [t/a0 − a1/a0² + e^{−σt}(C cos ωd t + (D − Cσ)/ωd sin ωd t)],
/// C = a1/a0², D = a1²/a0² − 1/a0, σ = a1/2, ωd = √(a0 − σ²) (partial fractions of 1/(s²Q(s))).
pub fn analytic_step_position(b0: f64, a1: f64, a0: f64, t: f64) -> f64 {
    let sigma = a1 / 2.0;
    let omega_d = (a0 - sigma * sigma).sqrt();
    let c = a1 / (a0 * a0);
    let d = a1 * a1 / (a0 * a0) - 1.0 / a0;
    b0 * (t / a0 - a1 / (a0 * a0)
        + (-sigma * t).exp() * (c * (omega_d * t).cos() + (d - c * sigma) / omega_d * (omega_d * t).sin()))
}

/// Its velocity: b0/a0 · [1 − e^{−σt}(cos ωd t + σ/ωd sin ωd t)].
pub fn analytic_step_velocity(b0: f64, a1: f64, a0: f64, t: f64) -> f64 {
    let sigma = a1 / 2.0;
    let omega_d = (a0 - sigma * sigma).sqrt();
    b0 / a0 * (1.0 - (-sigma * t).exp() * ((omega_d * t).cos() + sigma / omega_d * (omega_d * t).sin()))
}
