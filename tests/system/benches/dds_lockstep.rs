//! Benchmark a): the lockstep closed loop over DDS. feed_plant_sim in lockstep mode publishes a
//! sample, the controller answers with a DriveCommand carrying its stamp, the plant steps: steps per
//! second and the sample→command round trip (median, p99, max, from the plant's stats_file), first
//! with feed_controller, then in the same run with an rclpy echo (tests/rclpy/echo_controller.py, a
//! P law) in its place. Prints both and their ratio against the targets (median ≤ 100 µs, p99 ≤
//! 300 µs, ≥ 5000 steps/s).
//!
//! `cargo bench -p feed_system_tests --bench dds_lockstep [-- PLANT_SECONDS]` (default 10 s = 10,000
//! steps per peer). Domains 215 (feed_controller) and 216 (rclpy echo).

use feed_system_tests::process::NodeProcess;
use feed_system_tests::stats::PlantStats;
use feed_system_tests::{rig, scratch_dir, workspace_root};
use std::time::{Duration, Instant};

fn run_plant(domain: u16, dir: &std::path::Path, label: &str, seconds: f64) -> Result<(PlantStats, f64), String> {
    let stats = dir.join(format!("{label}_stats.json"));
    let (d, s) = (seconds.to_string(), stats.display().to_string());
    let started = Instant::now();
    let mut plant = rig::plant(domain, dir, &[("mode", "lockstep"), ("duration_s", &d), ("stats_file", &s)]);
    let status = plant.wait_exit(Duration::from_secs_f64(120.0 + seconds * 10.0))?;
    let wall = started.elapsed().as_secs_f64();
    if !status.success() {
        return Err(format!("feed_plant_sim exited with {status}\n{}", plant.log_tail(30)));
    }
    Ok((PlantStats::read(&stats)?, wall))
}

fn us(s: f64) -> f64 {
    s * 1e6
}

fn main() {
    let seconds: f64 = std::env::args().skip(1).find(|a| !a.starts_with("--")).map_or(10.0, |a| a.parse().expect("PLANT_SECONDS"));
    let dir = scratch_dir("bench_dds_lockstep");
    println!("dds_lockstep: lockstep closed loop over DDS, {seconds} s of plant time at 1 kHz per peer ({:.0} steps)", seconds * 1000.0);

    // 1. feed_controller (pole placement, paper sine).
    let rust = {
        let mut controller = rig::controller(215, &dir, rig::PAPER_SINE_PARAMS);
        let r = run_plant(215, &dir, "rust", seconds);
        controller.assert_running();
        r.unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)))
    };

    // 2. The rclpy echo, through the project's own Python environment (tests/setup_python.sh).
    let root = workspace_root();
    let env_sh = root.join("build/env.sh");
    let python = root.join(".venv/bin/python");
    let echo = root.join("tests/rclpy/echo_controller.py");
    let py = if env_sh.is_file() && python.is_file() {
        let script = format!("source '{}' && exec '{}' '{}'", env_sh.display(), python.display(), echo.display());
        let mut echo = NodeProcess::start(std::path::Path::new("/bin/bash"), "echo_controller", 216, &["-c".into(), script], &dir);
        let r = run_plant(216, &dir, "rclpy", seconds);
        echo.assert_running();
        Some(r.unwrap_or_else(|e| panic!("{e}\n{}", echo.log_tail(30))))
    } else {
        println!("dds_lockstep: no Python environment ({} / {}): run `bash tests/setup_python.sh` for the rclpy row", env_sh.display(), python.display());
        None
    };

    let row = |name: &str, (s, wall): &(PlantStats, f64)| {
        let l = s.latency_s.expect("the plant measured no latency");
        println!(
            "| {name:<16} | {:>8.0} | {:>10.1} | {:>9.1} | {:>9.1} | {:>7} | {:>7} | {:>6.2} |",
            s.steps_per_s,
            us(l.p50),
            us(l.p99),
            us(l.max),
            s.cycles,
            s.resends,
            wall
        );
    };
    println!("\n| peer             | steps/s  | median µs  | p99 µs    | max µs    | cycles  | resends | wall s |");
    println!("|------------------|----------|------------|-----------|-----------|---------|---------|--------|");
    row("feed_controller", &rust);
    if let Some(p) = &py {
        row("rclpy echo", p);
    }
    let l = rust.0.latency_s.unwrap();
    let verdict = |ok: bool| if ok { "meets" } else { "MISSES" };
    println!(
        "\ntargets (feed_controller): median {:.1} µs ≤ 100 µs {}; p99 {:.1} µs ≤ 300 µs {}; {:.0} steps/s ≥ 5000 {}",
        us(l.p50),
        verdict(l.p50 <= 100e-6),
        us(l.p99),
        verdict(l.p99 <= 300e-6),
        rust.0.steps_per_s,
        verdict(rust.0.steps_per_s >= 5000.0)
    );
    let mut summary = format!(
        "BENCH dds_lockstep rust_steps_per_s={:.0} rust_median_us={:.1} rust_p99_us={:.1} rust_max_us={:.1}",
        rust.0.steps_per_s,
        us(l.p50),
        us(l.p99),
        us(l.max)
    );
    if let Some((p, _)) = &py {
        let pl = p.latency_s.unwrap();
        println!(
            "rclpy echo / feed_controller: median ×{:.2}, p99 ×{:.2}, steps/s ×{:.2}",
            pl.p50 / l.p50,
            pl.p99 / l.p99,
            p.steps_per_s / rust.0.steps_per_s
        );
        summary += &format!(
            " py_steps_per_s={:.0} py_median_us={:.1} py_p99_us={:.1} py_max_us={:.1} ratio_median={:.2} ratio_p99={:.2}",
            p.steps_per_s,
            us(pl.p50),
            us(pl.p99),
            us(pl.max),
            pl.p50 / l.p50,
            pl.p99 / l.p99
        );
    }
    println!("{summary}");
}
