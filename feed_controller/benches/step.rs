//! Cost of one control step (update + applied), plain std::time, no harness:
//! `cargo bench -p feed_controller --no-default-features --bench step`.
//! Targets: pole placement ≤ 100 ns, MRAC ≤ 500 ns. Prints figures, asserts nothing.

use std::hint::black_box;
use std::time::Instant;

use feed_controller::law::mrac::{MracPaper, MracRd3};
use feed_controller::law::pole_placement::PolePlacement;
use feed_controller::law::{ControlLaw, ReferenceMm};
use feed_controller::params::ControllerConfig;
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::{ControllerKind, Supervisor};

const STEPS: usize = 2_000_000;

/// Precomputed inputs (one 2 Hz period at 1 kHz, cycled) so the loop times the law alone.
fn inputs(dt: f64) -> Vec<(f64, ReferenceMm)> {
    (0..500)
        .map(|k| {
            let t = k as f64 * dt;
            let r = ReferenceMm { position: 50.0 * (12.566 * t).sin(), velocity: 0.0, acceleration: 0.0 };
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

fn main() {
    let cfg = ControllerConfig::paper_defaults();
    let dt = cfg.period_s;
    time_law("pole placement + observer", &mut PolePlacement::new(&cfg.pole_placement), dt);
    time_law("MRAC paper scheme", &mut MracPaper::new(&cfg.mrac_paper, dt), dt);
    time_law("MRAC relative degree 3", &mut MracRd3::new(&cfg.mrac_rd3, dt), dt);

    // The whole supervisor cycle (reference generator, three laws, saturation, output struct).
    for controller in [ControllerKind::PolePlacement, ControllerKind::Mrac] {
        let mut c = cfg;
        c.controller = controller;
        let mut sup = Supervisor::new(&c).expect("defaults design");
        sup.set_profile(&ReferenceProfile::PAPER_SINE).expect("valid profile");
        let mut y = 0.0;
        let start = Instant::now();
        for k in 0..STEPS {
            let out = sup.update(k as f64 * dt, dt, black_box(y));
            // A crude plant stand-in so the loop is not constant: follow the command a little.
            y += 1e-7 * out.command_v;
        }
        println!(
            "supervisor cycle ({:<14}, 3 laws fed)  {:>7.1} ns/step",
            controller.name(),
            start.elapsed().as_nanos() as f64 / STEPS as f64
        );
    }
}
