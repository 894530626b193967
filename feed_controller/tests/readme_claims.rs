//! Figures the README states about the design, computed here from the design itself: the settling
//! time of M(s), what a zero-order hold on y would cost the observer, and what a command acting one
//! period late costs the loop (what the real-time plant's wait for its answer saves).

use feed_controller::design::c2d_zoh;
use feed_controller::law::pole_placement::{PolePlacement, PolePlacementDesign};
use feed_controller::law::{ControlLaw, ReferenceMm};
use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::Supervisor;
use feed_params::ParamSet;
use feed_plant_sim::{Plant, PlantConfig};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// `value` printed with `decimals` decimals reads `printed`.
fn prints_as(value: f64, printed: f64, decimals: i32) -> bool {
    (value - printed).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12
}

/// The plant with its defaults (Coulomb 0.2 V + Stribeck 0.1 V), or without friction.
fn plant(friction: bool) -> Plant {
    let mut config = PlantConfig::default();
    if !friction {
        (config.friction_coulomb_v, config.friction_stribeck_v) = (0.0, 0.0);
    }
    Plant::new(&config).unwrap()
}

fn peak_last_2s_mm(errors_m: &[f64]) -> f64 {
    1e3 * errors_m[errors_m.len() - 2000..].iter().fold(0.0f64, |m, e| m.max(e.abs()))
}

#[test]
fn reference_model_settles_in_14_5_ms_missing_its_10_ms_spec() {
    // M(s) = a0/(s² + a1·s + a0) with the parameter table's defaults, its unit-step response on a
    // 1 µs grid (exact: a zero-order hold of a step is the step), 2 % band.
    let defaults = ParamSet::defaults(&PARAMS);
    let (a1, a0) = (defaults.f64("mrac.reference_model.a1"), defaults.f64("mrac.reference_model.a0"));
    let dt = 1e-6;
    let (phi, gamma) = c2d_zoh::<2, 1, 3>(&Matrix2::new(0.0, 1.0, -a0, -a1), &Vector2::new(0.0, a0), dt).unwrap();
    let mut x = Vector2::zeros();
    let mut last_outside_s = 0.0;
    for k in 1..=50_000 {
        x = phi * x + gamma;
        if (x[0] - 1.0).abs() > 0.02 {
            last_outside_s = k as f64 * dt;
        }
    }
    // Its closed form agrees: ζ = a1/(2·√a0) = 0.909, the envelope bound ln(50/√(1−ζ²))/(ζ·ωn).
    let (wn, zeta) = (a0.sqrt(), a1 / (2.0 * a0.sqrt()));
    let envelope_s = (50.0 / (1.0 - zeta * zeta).sqrt()).ln() / (zeta * wn);
    println!("M(s): 2 % settling {:.3} ms (envelope bound {:.3} ms)", last_outside_s * 1e3, envelope_s * 1e3);
    assert!(last_outside_s <= envelope_s);
    assert!(prints_as(last_outside_s * 1e3, 14.5, 1), "settles in {} ms", last_outside_s * 1e3);
    assert!(last_outside_s > 0.010, "the paper's own spec is 10 ms");
}

/// Pole placement alone (no supervisor, so the observer's hold can be swapped) on the paper's sine,
/// friction off, 20 s at 1 kHz; the peak tracking error over the last 2 s [mm].
fn pole_placement_peak_mm(design: &PolePlacementDesign) -> f64 {
    let mut law = PolePlacement::new(design);
    let mut p = plant(false);
    let (amplitude_mm, w) = (50.0, 4.0 * PI);
    let mut errors = Vec::with_capacity(20_000);
    for k in 0..20_000 {
        let t = k as f64 * design.dt_s;
        let y_mm = p.measured_position_m() * 1e3;
        let r = ReferenceMm {
            position: amplitude_mm * (w * t).sin(),
            velocity: amplitude_mm * w * (w * t).cos(),
            acceleration: -amplitude_mm * w * w * (w * t).sin(),
            ..Default::default()
        };
        let u = law.update(y_mm, &r).command_v;
        let applied = u.clamp(-10.0, 10.0);
        law.applied(applied, applied != u);
        p.step(applied);
        errors.push((r.position - y_mm) * 1e-3);
    }
    peak_last_2s_mm(&errors)
}

#[test]
fn a_zero_order_hold_on_y_would_cost_the_observer_six_tenths_of_a_millimetre() {
    let foh = ControllerConfig::paper_defaults().pole_placement;
    // The same observer with y held over the period: Γ_y = Γ0 + Γ1 on y[k], nothing on y[k+1].
    let (_, held) = c2d_zoh::<2, 1, 3>(&foh.observer.f, &foh.observer.h_y, foh.dt_s).unwrap();
    let zoh = PolePlacementDesign { gamma_y0: held, gamma_y1: Vector2::zeros(), ..foh };
    let (with_foh, with_zoh) = (pole_placement_peak_mm(&foh), pole_placement_peak_mm(&zoh));
    println!("pole placement, no friction: first-order hold on y {with_foh:.4} mm, zero-order hold {with_zoh:.4} mm");
    assert!(prints_as(with_foh, 4.83, 2), "first-order hold: {with_foh} mm");
    assert!(prints_as(with_zoh, 5.43, 2), "zero-order hold: {with_zoh} mm");
}

/// The supervisor on the default plant (friction on), paper sine, 20 s; the command computed from
/// sample k is applied from sample k + `delay` on. Peak tracking error over the last 2 s [mm].
fn supervisor_peak_mm(delay: usize) -> f64 {
    let config = ControllerConfig::paper_defaults();
    let mut sup = Supervisor::new(&config).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut p = plant(true);
    let dt = config.period_s;
    let mut queue = std::collections::VecDeque::from(vec![0.0; delay]);
    let mut errors = Vec::with_capacity(20_000);
    for k in 0..20_000 {
        let out = sup.update(k as f64 * dt, dt, p.measured_position_m());
        queue.push_back(out.command_v);
        p.step(queue.pop_front().unwrap());
        errors.push(out.tracking_error_m);
    }
    peak_last_2s_mm(&errors)
}

#[test]
fn a_command_one_period_late_costs_half_a_percent_of_tracking_error() {
    let (on_time, late) = (supervisor_peak_mm(0), supervisor_peak_mm(1));
    let increase = late / on_time - 1.0;
    println!("pole placement, friction on: {on_time:.4} mm on time, {late:.4} mm one period late (+{:.1} %)", increase * 100.0);
    assert!(prints_as(on_time, 5.43, 2), "{on_time} mm");
    // Small: at 2 Hz one period is 0.0126 rad of extra phase, and the loop's own lag dominates.
    assert!(prints_as(increase * 100.0, 0.5, 1), "one period late: +{:.2} %", increase * 100.0);
}
