//! Benchmark a): the lockstep closed loop over DDS. feed_plant_sim in lockstep mode publishes a
//! sample, the controller answers with a DriveCommand carrying its stamp, the plant steps: steps per
//! second and the sample→command round trip (median, p99, max, from the plant's stats_file), with
//! feed_controller and, in the same run, with an rclpy echo (tests/rclpy/echo_controller.py, a P
//! law) in its place. Each peer runs in two setups:
//! - default: no pinning, ROS_AUTOMATIC_DISCOVERY_RANGE unset (SUBNET);
//! - one CPU: both processes on CPU 0 (`cpu_affinity:=0`; `taskset -c 0` for Python) and
//!   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the setup the README recommends for a loop on one
//!   machine. On a VM a hand-over to an idle core costs ~35 µs (the hypervisor wakes it); on one
//!   core it is a context switch.
//!
//! Prints both and their ratio; the targets (median ≤ 100 µs, p99 ≤ 300 µs, ≥ 5000 steps/s) are
//! judged on the one-CPU setup, the default is printed beside it.
//!
//! `cargo bench -p feed_system_tests --bench dds_lockstep [-- PLANT_SECONDS]` (default 10 s = 10,000
//! steps per peer and setup). Domains 215-218.

use feed_system_tests::process::NodeProcess;
use feed_system_tests::stats::PlantStats;
use feed_system_tests::{rig, scratch_dir, workspace_root};
use std::time::{Duration, Instant};

/// How the two processes of a run are placed.
struct Setup {
    name: &'static str,
    /// Extra environment of both processes.
    env: &'static [(&'static str, &'static str)],
    /// The CPU both run on, if pinned.
    cpu: Option<&'static str>,
}

const SETUPS: [Setup; 2] = [
    Setup { name: "default", env: &[], cpu: None },
    Setup { name: "one CPU", env: &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")], cpu: Some("0") },
];

type Run = (PlantStats, f64);

fn run_plant(domain: u16, dir: &std::path::Path, label: &str, seconds: f64, setup: &Setup) -> Result<Run, String> {
    let stats = dir.join(format!("{label}_stats.json"));
    let (d, s) = (seconds.to_string(), stats.display().to_string());
    let mut overrides = vec![("mode", "lockstep"), ("duration_s", d.as_str()), ("stats_file", s.as_str())];
    overrides.extend(setup.cpu.map(|c| ("cpu_affinity", c)));
    let started = Instant::now();
    let exe = feed_system_tests::bins::require("feed_plant_sim");
    let mut plant = NodeProcess::start_with_env(&exe, &format!("{label}_plant"), domain, &rig::ros_args(&overrides), dir, setup.env);
    let status = plant.wait_exit(Duration::from_secs_f64(120.0 + seconds * 10.0))?;
    let wall = started.elapsed().as_secs_f64();
    if !status.success() {
        return Err(format!("feed_plant_sim exited with {status}\n{}", plant.log_tail(30)));
    }
    Ok((PlantStats::read(&stats)?, wall))
}

fn run_rust(domain: u16, dir: &std::path::Path, seconds: f64, setup: &Setup) -> Run {
    let label = format!("rust_{}", setup.name.replace(' ', "_"));
    let mut overrides = rig::PAPER_SINE_PARAMS.to_vec();
    overrides.extend(setup.cpu.map(|c| ("cpu_affinity", c)));
    let exe = feed_system_tests::bins::require("feed_controller");
    let mut controller = NodeProcess::start_with_env(&exe, &label, domain, &rig::ros_args(&overrides), dir, setup.env);
    let r = run_plant(domain, dir, &label, seconds, setup);
    controller.assert_running();
    r.unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)))
}

/// The rclpy echo through the project's own Python environment (tests/setup_python.sh).
fn run_rclpy(domain: u16, dir: &std::path::Path, seconds: f64, setup: &Setup) -> Option<Run> {
    let root = workspace_root();
    let env_sh = root.join("build/env.sh");
    let python = root.join(".venv/bin/python");
    let echo = root.join("tests/rclpy/echo_controller.py");
    if !(env_sh.is_file() && python.is_file()) {
        println!("dds_lockstep: no Python environment ({} / {}): run `bash tests/setup_python.sh` for the rclpy rows", env_sh.display(), python.display());
        return None;
    }
    let label = format!("rclpy_{}", setup.name.replace(' ', "_"));
    let pin = setup.cpu.map_or(String::new(), |c| format!("taskset -c {c} "));
    let script = format!("source '{}' && exec {pin}'{}' '{}'", env_sh.display(), python.display(), echo.display());
    let mut echo = NodeProcess::start_with_env(std::path::Path::new("/bin/bash"), &label, domain, &["-c".into(), script], dir, setup.env);
    let r = run_plant(domain, dir, &label, seconds, setup);
    echo.assert_running();
    Some(r.unwrap_or_else(|e| panic!("{e}\n{}", echo.log_tail(30))))
}

fn us(s: f64) -> f64 {
    s * 1e6
}

fn main() {
    let seconds: f64 = std::env::args().skip(1).find(|a| !a.starts_with("--")).map_or(10.0, |a| a.parse().expect("PLANT_SECONDS"));
    let dir = scratch_dir("bench_dds_lockstep");
    println!("dds_lockstep: lockstep closed loop over DDS, {seconds} s of plant time at 1 kHz per peer and setup ({:.0} steps)", seconds * 1000.0);

    let mut domain = 215;
    let mut results: Vec<(&Setup, Run, Option<Run>)> = Vec::new();
    for setup in &SETUPS {
        let rust = run_rust(domain, &dir, seconds, setup);
        let py = run_rclpy(domain + 1, &dir, seconds, setup);
        domain += 2;
        results.push((setup, rust, py));
    }

    println!("\n| setup    | peer             | steps/s  | median µs  | p99 µs    | max µs    | cycles  | resends | wall s |");
    println!("|----------|------------------|----------|------------|-----------|-----------|---------|---------|--------|");
    let row = |setup: &str, name: &str, (s, wall): &Run| {
        let l = s.latency_s.expect("the plant measured no latency");
        println!(
            "| {setup:<8} | {name:<16} | {:>8.0} | {:>10.1} | {:>9.1} | {:>9.1} | {:>7} | {:>7} | {:>6.2} |",
            s.steps_per_s,
            us(l.p50),
            us(l.p99),
            us(l.max),
            s.cycles,
            s.resends,
            wall
        );
    };
    for (setup, rust, py) in &results {
        row(setup.name, "feed_controller", rust);
        if let Some(p) = py {
            row(setup.name, "rclpy echo", p);
        }
    }
    let verdict = |ok: bool| if ok { "meets" } else { "MISSES" };
    let mut summary = String::from("BENCH dds_lockstep");
    for (setup, (rust, _), py) in &results {
        let l = rust.latency_s.unwrap();
        // The one-CPU setup carries the plain keys the summary table reads; the default is prefixed.
        let key = if setup.cpu.is_some() { String::new() } else { "default_".to_string() };
        println!(
            "\n{} (feed_controller): median {:.1} µs ≤ 100 µs {}; p99 {:.1} µs ≤ 300 µs {}; {:.0} steps/s ≥ 5000 {}",
            setup.name,
            us(l.p50),
            verdict(l.p50 <= 100e-6),
            us(l.p99),
            verdict(l.p99 <= 300e-6),
            rust.steps_per_s,
            verdict(rust.steps_per_s >= 5000.0)
        );
        summary += &format!(
            " {key}rust_steps_per_s={:.0} {key}rust_median_us={:.1} {key}rust_p99_us={:.1} {key}rust_max_us={:.1}",
            rust.steps_per_s,
            us(l.p50),
            us(l.p99),
            us(l.max)
        );
        if let Some((p, _)) = py {
            let pl = p.latency_s.unwrap();
            println!(
                "{}: rclpy echo / feed_controller: median ×{:.2}, p99 ×{:.2}, steps/s ×{:.2}",
                setup.name,
                pl.p50 / l.p50,
                pl.p99 / l.p99,
                p.steps_per_s / rust.steps_per_s
            );
            summary += &format!(
                " {key}py_steps_per_s={:.0} {key}py_median_us={:.1} {key}py_p99_us={:.1} {key}py_max_us={:.1} {key}ratio_median={:.2} {key}ratio_p99={:.2}",
                p.steps_per_s,
                us(pl.p50),
                us(pl.p99),
                us(pl.max),
                pl.p50 / l.p50,
                pl.p99 / l.p99
            );
        }
    }
    println!("{summary}");
}
