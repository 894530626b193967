//! ns per plant step, linear and with friction (harness = false, std::time only).
//! Run: cargo bench -p feed_plant_sim --no-default-features

use std::hint::black_box;
use std::time::Instant;

use feed_plant_sim::{Plant, PlantConfig};

fn ns_per_step(config: &PlantConfig, steps: u32) -> f64 {
    let mut plant = Plant::new(config).unwrap();
    // A 2 Hz, 2 V sine: moves through breakaway and reversals, like the paper's experiment.
    let command = |k: u32| 2.0 * (k as f64 * 1e-3 * 4.0 * std::f64::consts::PI).sin();
    for k in 0..1000 {
        black_box(plant.step(command(k)));
    }
    let start = Instant::now();
    for k in 0..steps {
        black_box(plant.step(black_box(command(k))));
        black_box(plant.measured_position_m());
    }
    start.elapsed().as_secs_f64() * 1e9 / steps as f64
}

fn main() {
    let steps = 2_000_000;
    let linear = PlantConfig { friction_coulomb_v: 0.0, friction_stribeck_v: 0.0, ..PlantConfig::default() };
    let friction = PlantConfig::default();
    let noisy = PlantConfig { noise_stddev_m: 1e-6, ..PlantConfig::default() };
    for (name, config) in [("linear (no friction)", &linear), ("friction, 10 substeps", &friction), ("friction + noise", &noisy)] {
        let best = (0..5).map(|_| ns_per_step(config, steps)).fold(f64::INFINITY, f64::min);
        println!("plant step, {name:<22}: {best:7.1} ns/step  (20 s at 1 kHz: {:.3} ms)", best * 20_000.0 / 1e6);
    }
}
