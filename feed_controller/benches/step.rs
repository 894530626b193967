//! Cost of one control step (update + applied), plain std::time, no harness:
//! `cargo bench -p feed_controller --no-default-features --bench step`.
//! Targets: pole placement ≤ 100 ns, MRAC ≤ 500 ns, least-squares MRAC ≤ 1 µs. Prints figures,
//! asserts nothing.
//!
//! Two input sets: a fixed synthetic one (cycled, so the loop times the law alone), and a replay of
//! the law's own closed loop on the plant simulator (the paper's sine from rest, so adaptation,
//! saturation and convergence take the branches a real run takes).

use std::hint::black_box;
use std::time::Instant;

use feed_controller::law::mrac::{MracPaper, MracRd3};
use feed_controller::law::pole_placement::PolePlacement;
use feed_controller::law::thrust_compensation::{ThrustCompensationConfig, ThrustCompensator};
use feed_controller::law::{ControlLaw, ReferenceMm};
use feed_controller::params::ControllerConfig;
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::{ControllerKind, Supervisor};
use feed_params::{ParamSet, Value};
use feed_model::{LengthUnit, Millimetre};
use feed_plant_sim::{Plant, PlantConfig};

const STEPS: usize = 2_000_000;

/// Precomputed inputs (one 2 Hz period at 1 kHz, cycled) so the loop times the law alone.
fn inputs(dt: f64) -> Vec<(f64, ReferenceMm)> {
    (0..500)
        .map(|k| {
            let t = k as f64 * dt;
            let r = ReferenceMm { position: 50.0 * (12.566 * t).sin(), velocity: 0.0, acceleration: 0.0, ..Default::default() };
            (50.0 * (12.566 * t - 0.1).sin(), r)
        })
        .collect()
}

/// ns per `update` + `applied`, best of 3 runs of `STEPS`.
fn time_law(name: &str, law: &mut dyn ControlLaw, dt: f64) {
    let data = inputs(dt);
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        for k in 0..STEPS {
            let (y, r) = &data[k % data.len()];
            let out = law.update(black_box(*y), r);
            let u = out.command_v.clamp(-10.0, 10.0);
            law.applied(black_box(u), u != out.command_v);
        }
        best = best.min(start.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    println!("{name:<40} {best:>7.1} ns/step");
}

/// The defaults with `changes` applied, designed at `rate_hz`.
fn config(changes: &[(&str, Value)], rate_hz: f64) -> ControllerConfig {
    let mut set = ParamSet::defaults(&feed_controller::params::PARAMS);
    set.set("rate_hz", &Value::Double(rate_hz)).expect("rate");
    for (name, value) in changes {
        set.set(name, value).expect("bench parameter");
    }
    ControllerConfig::from_params(&set).expect("bench configuration designs")
}

/// The (y, r) a law sees in its own closed loop with the plant simulator (friction off), 20 s of the
/// paper's 50 mm, 2 Hz sine at 1 kHz.
fn closed_loop_inputs(law: &mut dyn ControlLaw, limit_v: f64) -> Vec<(f64, ReferenceMm)> {
    let mut cfg = PlantConfig::default();
    (cfg.friction_coulomb_v, cfg.friction_stribeck_v) = (0.0, 0.0);
    let mut plant = Plant::new(&cfg).expect("default plant");
    let w = 4.0 * std::f64::consts::PI;
    (0..20_000)
        .map(|k| {
            let t = k as f64 * plant.period_s();
            let r = ReferenceMm { position: 50.0 * (w * t).sin(), velocity: 50.0 * w * (w * t).cos(), acceleration: -50.0 * w * w * (w * t).sin(), ..Default::default() };
            let y = Millimetre::from_metres(plant.measured_position_m());
            let out = law.update(y, &r);
            let u = out.command_v.clamp(-limit_v, limit_v);
            law.applied(u, u != out.command_v);
            plant.step(u);
            (y, r)
        })
        .collect()
}

/// ns per `update` + `applied` replaying `closed_loop_inputs` into fresh copies of the law, best of 3.
fn time_replay<L: ControlLaw + Clone>(name: &str, law: &L, limit_v: f64) {
    let data = closed_loop_inputs(&mut law.clone(), limit_v);
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let mut fresh = law.clone();
        let start = Instant::now();
        for (y, r) in &data {
            let out = fresh.update(black_box(*y), r);
            let u = out.command_v.clamp(-limit_v, limit_v);
            fresh.applied(black_box(u), u != out.command_v);
        }
        best = best.min(start.elapsed().as_nanos() as f64 / data.len() as f64);
    }
    println!("{name:<40} {best:>7.1} ns/step");
}

fn main() {
    let cfg = ControllerConfig::paper_defaults();
    let dt = cfg.period_s;
    time_law("pole placement + observer", &mut PolePlacement::new(&cfg.pole_placement), dt);
    time_law("MRAC paper scheme", &mut MracPaper::new(&cfg.mrac_paper, dt), dt);
    time_law("MRAC relative degree 3", &mut MracRd3::new(&cfg.mrac_rd3, dt), dt);
    let limit_v = cfg.model.command_limit_v;
    time_replay("MRAC paper scheme, closed-loop replay", &MracPaper::new(&cfg.mrac_paper, dt), limit_v);
    time_replay("MRAC rd3, closed-loop replay", &MracRd3::new(&cfg.mrac_rd3, dt), limit_v);

    // Beyond the paper, at 1 and 4 kHz (the step's cost hardly depends on the rate; per second
    // of control it is ns/step × rate).
    let eso = [
        ("observer.kind", Value::string("extended_state")),
        ("pole_placement.feedforward", Value::Bool(true)),
        ("delay_compensation_s", Value::Double(1e-4)),
    ];
    let ls = [("mrac.adaptation_law", Value::string("least_squares"))];
    let ls_friction = [("mrac.adaptation_law", Value::string("least_squares")), ("mrac.friction_regressor", Value::Bool(true))];
    for rate in [1000.0, 4000.0] {
        let c = config(&eso, rate);
        time_law(&format!("PP + ESO + feed-forward + delay, {rate} Hz"), &mut PolePlacement::new(&c.pole_placement), c.period_s);
        let c = config(&ls, rate);
        time_law(&format!("MRAC rd3 least squares, {rate} Hz"), &mut MracRd3::new(&c.mrac_rd3, c.period_s), c.period_s);
        let c = config(&ls_friction, rate);
        time_law(&format!("MRAC rd3 LS + friction regressor, {rate} Hz"), &mut MracRd3::new(&c.mrac_rd3, c.period_s), c.period_s);
    }
    let precision = [
        ("observer.kind", Value::string("extended_state")),
        ("pole_placement.feedforward", Value::Bool(true)),
        ("friction_compensation.mode", Value::string("adaptive")),
        ("friction_compensation.reversal_kick", Value::Double(10.0)),
        ("mrac.adaptation_law", Value::string("least_squares")),
        ("mrac.friction_regressor", Value::Bool(true)),
    ];
    for controller in [ControllerKind::PolePlacement, ControllerKind::Mrac] {
        let mut c = config(&precision, 1000.0);
        c.controller = controller;
        time_supervisor(&format!("supervisor cycle, precision.yaml ({:<14})", controller.name()), &c, dt);
    }

    // What a drill cycle adds while it cuts (drill.thrust_compensation).
    for rate in [1000.0, 4000.0] {
        time_thrust_compensation(rate);
    }

    // The whole supervisor cycle (reference generator, three laws, saturation, output struct).
    for controller in [ControllerKind::PolePlacement, ControllerKind::Mrac] {
        let mut c = cfg;
        c.controller = controller;
        time_supervisor(&format!("supervisor cycle ({:<14}, 3 laws fed)", controller.name()), &c, dt);
    }
}

/// ns per step of the thrust compensation while feeding at 2 mm/s into a hole: its command,
/// its adaptation, and cutting the sample into the controller's copy of the bottom.
fn time_thrust_compensation(rate_hz: f64) {
    let dt = 1.0 / rate_hz;
    let mut c = ThrustCompensator::new(&ThrustCompensationConfig { enabled: true, ..ThrustCompensationConfig::default() });
    c.start_hole(0.0, 0.002);
    let (mut x, mut sum) = (1e-3, 0.0);
    let start = Instant::now();
    for _ in 0..STEPS {
        let u = c.update(black_box(x), Some(0.01), dt, dt).command_v;
        x += 0.002 * dt;
        sum += u;
    }
    black_box(sum);
    let name = format!("thrust compensation while cutting, {rate_hz} Hz");
    println!("{name:<40} {:>7.1} ns/step", start.elapsed().as_nanos() as f64 / STEPS as f64);
}

/// ns per `Supervisor::update` on the paper's sine over STEPS cycles.
fn time_supervisor(name: &str, config: &ControllerConfig, dt: f64) {
    let mut sup = Supervisor::new(config).expect("bench configuration designs");
    sup.set_profile(&ReferenceProfile::PAPER_SINE).expect("valid profile");
    let mut y = 0.0;
    let start = Instant::now();
    for k in 0..STEPS {
        let out = sup.update(k as f64 * dt, dt, black_box(y));
        // A crude plant stand-in so the loop is not constant: follow the command a little.
        y += 1e-7 * out.command_v;
    }
    println!("{name} {:>7.1} ns/step", start.elapsed().as_nanos() as f64 / STEPS as f64);
}
