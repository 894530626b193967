//! Cost of one drill cycle in feed_sim (controller + plant with the workpiece, the cycle's
//! phases, no I/O): `cargo bench -p feed_sim --bench drill_cycle`. The blind hole of the tests
//! (10 mm at 2 mm/s, 0.2 s dwell: about 5.9 s simulated) with precision.yaml + drill.yaml; prints
//! wall time per cycle, per step and the real-time factor, best of 5. Asserts nothing.

use std::time::Instant;

use feed_sim::{params_file, SimArgs, SimSetup};

fn main() {
    let args = SimArgs {
        params_files: vec![params_file("precision.yaml"), params_file("drill.yaml")],
        sets: vec!["feed_plant_sim.workpiece.thickness_m=0.05".into()],
        cycle_yaml: Some("{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}".into()),
        ..SimArgs::default()
    };
    let setup = SimSetup::from_args(&args).expect("the bench setup");
    let mut best = f64::INFINITY;
    let mut steps = 0;
    let mut simulated = 0.0;
    for _ in 0..5 {
        let start = Instant::now();
        let run = feed_sim::run(&setup, |_| {}).expect("the cycle runs");
        best = best.min(start.elapsed().as_secs_f64());
        steps = run.summary.steps;
        simulated = run.summary.duration_s;
        assert!(run.summary.cycle.is_some_and(|c| c.success));
    }
    println!(
        "drill cycle (blind hole, {simulated:.3} s simulated, {steps} steps): {:.1} ms wall, {:.0} ns/step, {:.0}× real time",
        best * 1e3,
        best * 1e9 / steps as f64,
        simulated / best
    );
}
