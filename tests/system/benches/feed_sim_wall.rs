//! Benchmark c): feed_sim, the offline closed loop, 20 s of the paper sine at 1 kHz with friction
//! (the default plant): the wall time of the executable (`feed_sim --duration 20 --summary`, process
//! start to exit) and of the library run (`feed_sim::run`), best and median of several runs, for
//! pole placement and MRAC.
//!
//! `cargo bench -p feed_system_tests --bench feed_sim_wall [-- RUNS]` (default 5).

use feed_system_tests::{bins, percentile, rig, scratch_dir};
use std::process::Command;
use std::time::Instant;

fn main() {
    let runs: usize = std::env::args().skip(1).find(|a| !a.starts_with("--")).map_or(5, |a| a.parse().expect("RUNS"));
    let dir = scratch_dir("bench_feed_sim_wall");
    let exe = bins::require("feed_sim");
    println!("feed_sim_wall: 20 s paper sine at 1 kHz with friction (0.2 V + 0.1 V), {runs} runs each");
    println!("\n| controller     | executable best ms | executable median ms | summary wall_time_s ms | library best ms | library median ms | steps/s (library) |");
    println!("|----------------|--------------------|----------------------|------------------------|-----------------|-------------------|-------------------|");
    let mut summary = String::from("BENCH feed_sim_wall");
    for controller in ["pole_placement", "mrac"] {
        let set = format!("feed_controller.controller={controller}");
        let json = dir.join(format!("{controller}.json"));
        let mut exe_ms = Vec::new();
        let mut inner_ms = Vec::new();
        for _ in 0..runs {
            let t = Instant::now();
            let out = Command::new(&exe)
                .args(["--duration", "20", "--set", &set, "--reference", rig::PAPER_SINE_YAML, "--summary"])
                .arg(&json)
                .output()
                .expect("run feed_sim");
            exe_ms.push(t.elapsed().as_secs_f64() * 1e3);
            assert!(out.status.success(), "feed_sim failed: {}", String::from_utf8_lossy(&out.stderr));
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
            assert_eq!(v["steps"], 20000, "{v}");
            inner_ms.push(v["wall_time_s"].as_f64().expect("wall_time_s") * 1e3);
        }
        let setup = rig::feed_sim_setup(&[&set], rig::PAPER_SINE_YAML, 20.0);
        let mut lib_ms = Vec::new();
        for _ in 0..runs {
            let t = Instant::now();
            let run = feed_sim::run(&setup, |_| {}).expect("feed_sim::run");
            lib_ms.push(t.elapsed().as_secs_f64() * 1e3);
            assert_eq!(run.summary.steps, 20000);
        }
        let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "| {controller:<14} | {:>18.1} | {:>20.1} | {:>22.1} | {:>15.1} | {:>17.1} | {:>17.0} |",
            best(&exe_ms),
            percentile(&exe_ms, 50.0),
            percentile(&inner_ms, 50.0),
            best(&lib_ms),
            percentile(&lib_ms, 50.0),
            20000.0 / (best(&lib_ms) * 1e-3)
        );
        summary += &format!(
            " {controller}_exe_ms={:.1} {controller}_summary_ms={:.1} {controller}_lib_ms={:.1}",
            percentile(&exe_ms, 50.0),
            percentile(&inner_ms, 50.0),
            percentile(&lib_ms, 50.0)
        );
    }
    println!("{summary}");
}
