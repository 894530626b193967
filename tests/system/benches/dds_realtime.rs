//! Benchmark b): real time at 1 kHz over DDS, feed_plant_sim + feed_controller (pole placement,
//! paper sine): missed cycles and period (wake-up) jitter p50/p99/max, and the sample→command
//! latency, from the plant's stats_file. Targets: 0 missed, jitter p99 ≤ 100 µs.
//!
//! `cargo bench -p feed_system_tests --bench dds_realtime [-- SECONDS [SPIN_S]]` (default 60 s,
//! spin_s 0 = the plant sleeps to each deadline). Domain 217.

use feed_system_tests::stats::PlantStats;
use feed_system_tests::{rig, scratch_dir};
use std::time::Duration;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let seconds: f64 = args.first().map_or(60.0, |a| a.parse().expect("SECONDS"));
    let spin: f64 = args.get(1).map_or(0.0, |a| a.parse().expect("SPIN_S"));
    let dir = scratch_dir("bench_dds_realtime");
    println!("dds_realtime: feed_plant_sim realtime 1 kHz + feed_controller over DDS for {seconds} s (spin_s {spin})");
    let stats_path = dir.join("stats.json");
    let (d, s, sp) = (seconds.to_string(), stats_path.display().to_string(), spin.to_string());
    let mut controller = rig::controller(217, &dir, rig::PAPER_SINE_PARAMS);
    let mut plant = rig::plant(
        217,
        &dir,
        &[("mode", "realtime"), ("rate_hz", "1000.0"), ("duration_s", &d), ("stats_file", &s), ("spin_s", &sp)],
    );
    let status = plant
        .wait_exit(Duration::from_secs_f64(seconds + 120.0))
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();
    let st = PlantStats::read(&stats_path).unwrap();
    let j = st.jitter_s.expect("realtime stats carry jitter");
    let l = st.latency_s.expect("the plant measured no latency");
    let us = |x: f64| x * 1e6;
    println!("\n| cycles | missed | jitter p50 µs | jitter p99 µs | jitter max µs | latency p50 µs | latency p99 µs | latency max µs |");
    println!("|--------|--------|---------------|---------------|---------------|----------------|----------------|----------------|");
    println!(
        "| {:>6} | {:>6} | {:>13.1} | {:>13.1} | {:>13.1} | {:>14.1} | {:>14.1} | {:>14.1} |",
        st.cycles,
        st.missed_cycles,
        us(j.p50),
        us(j.p99),
        us(j.max),
        us(l.p50),
        us(l.p99),
        us(l.max)
    );
    let verdict = |ok: bool| if ok { "meets" } else { "MISSES" };
    println!(
        "\ntargets: missed {} = 0 {}; jitter p99 {:.1} µs ≤ 100 µs {}",
        st.missed_cycles,
        verdict(st.missed_cycles == 0),
        us(j.p99),
        verdict(j.p99 <= 100e-6)
    );
    println!(
        "BENCH dds_realtime seconds={seconds} spin_s={spin} cycles={} missed={} jitter_p50_us={:.1} jitter_p99_us={:.1} jitter_max_us={:.1} latency_p50_us={:.1} latency_p99_us={:.1}",
        st.cycles,
        st.missed_cycles,
        us(j.p50),
        us(j.p99),
        us(j.max),
        us(l.p50),
        us(l.p99)
    );
}
