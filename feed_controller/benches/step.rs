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

/// Runs a law on a synthetic measurement (a lagged sine) and returns ns per step (best of 3).
fn time_law(name: &str, law: &mut dyn ControlLaw, dt: f64) {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        for k in 0..STEPS {
            let t = k as f64 * dt;
            let r = ReferenceMm { position: 50.0 * (12.566 * t).sin(), velocity: 0.0, acceleration: 0.0 };
            let y = 50.0 * (12.566 * t - 0.1).sin();
            let out = law.update(black_box(y), &r);
            let u = out.command_v.clamp(-10.0, 10.0);
            law.applied(black_box(u), u != out.command_v);
        }
        best = best.min(start.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    // The sine itself is part of the loop above; measure it alone and subtract.
    let start = Instant::now();
    let mut acc = 0.0;
    for k in 0..STEPS {
        let t = k as f64 * dt;
        acc += black_box(50.0 * (12.566 * t).sin() + 50.0 * (12.566 * t - 0.1).sin());
    }
    black_box(acc);
    let overhead = start.elapsed().as_nanos() as f64 / STEPS as f64;
    println!("{name:<34} {:>7.1} ns/step (loop incl. 2 sines {best:.1} ns, sines {overhead:.1} ns)", (best - overhead).max(0.0));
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
        let start = Instant::now();
        let mut y = 0.0;
        for k in 0..STEPS {
            let out = sup.update(k as f64 * dt, dt, black_box(y));
            // A crude plant stand-in so the loop is not constant: follow the command a little.
            y += 1e-7 * out.command_v;
        }
        println!(
            "supervisor cycle ({:<14})       {:>7.1} ns/step",
            controller.name(),
            start.elapsed().as_nanos() as f64 / STEPS as f64
        );
    }
}
