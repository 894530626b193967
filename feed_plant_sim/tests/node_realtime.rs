//! mode=realtime over DDS: the node publishes at rate_hz on its own clock with system-time stamps,
//! a proportional controller in the test closes the loop, the run ends by itself after
//! duration_s with its stats, and SIGTERM stops an unlimited run cleanly.
#![cfg(feature = "node")]

mod node_common;

use futures::StreamExt;
use node_common::{read_stats, scratch, Peer, PlantProcess};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn realtime_publishes_at_rate_hz_and_closes_the_loop() {
    const DOMAIN: u16 = 61;
    const RATE_HZ: f64 = 200.0;
    let dir = scratch("realtime");
    let stats_file = dir.join("stats.json");
    let peer = Peer::new(DOMAIN);
    let stats_param = format!("stats_file:={}", stats_file.display());
    let mut plant = PlantProcess::start(
        DOMAIN,
        &dir,
        // Without friction a proportional loop settles at its setpoint (the plant integrates).
        &["mode:=realtime", "rate_hz:=200.0", "duration_s:=3.0", "command_timeout_s:=0.5", "friction.coulomb:=0.0", "friction.stribeck:=0.0", &stats_param],
    );
    let samples = peer.joint_states.async_stream();
    futures::pin_mut!(samples);
    let mut arrivals: Vec<Instant> = Vec::new();
    let mut stamps: Vec<i64> = Vec::new();
    let mut last_y = 0.0;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    // Until the node has finished (its last samples may still be in flight when it exits).
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(deadline) => panic!("realtime run did not end within 60 s:\n{}", plant.stderr_text()),
            s = tokio::time::timeout(Duration::from_millis(500), samples.next()) => match s {
                Ok(Some(s)) => {
                    let (js, _) = s.unwrap();
                    arrivals.push(Instant::now());
                    stamps.push(js.header.stamp.to_nanos());
                    last_y = js.position[0];
                    // 100 V/m: crossover ~20 rad/s, well below the drive's lightly damped speed-loop
                    // resonance (188 rad/s), so delays of several periods keep it stable. (400 V/m
                    // was unstable even in continuous time: s³ + a1·s² + a0·s + 400·gain fails
                    // Routh's a1·a0 > 400·gain, and only saturation bounded its limit cycle; CI
                    // once ended it at -10.6 mm.) Saturated as every controller on the interface
                    // must (the plant refuses |u| > 10 V).
                    peer.send(js.header.stamp, (100.0 * (0.004 - last_y)).clamp(-10.0, 10.0));
                }
                _ if !arrivals.is_empty() => break, // silence after samples: the run is over
                _ => {}
            },
        }
    }
    let status = plant.wait_exit(Duration::from_secs(20)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());

    // Rate over the middle of the run (discovery and exit trim the ends).
    let n = arrivals.len();
    assert!(n > 400, "only {n} samples of ~600");
    let (a, b) = (n / 10, n - n / 10);
    let rate = (b - a) as f64 / (arrivals[b] - arrivals[a]).as_secs_f64();
    assert!((rate / RATE_HZ - 1.0).abs() < 0.1, "received at {rate:.1} Hz, want {RATE_HZ}");
    let stamp_rate = (b - a) as f64 / ((stamps[b] - stamps[a]) as f64 * 1e-9);
    assert!((stamp_rate / RATE_HZ - 1.0).abs() < 0.05, "stamps advance at {stamp_rate:.1} Hz");
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "stamps not increasing");
    let now_ns = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos() as i64;
    assert!((now_ns - stamps[n - 1]).abs() < 30_000_000_000, "stamps are not system time");
    assert!((last_y - 0.004).abs() < 2e-4, "the loop should have settled at 4 mm: {last_y}");

    let stats = read_stats(&stats_file);
    assert_eq!(stats["mode"], "realtime");
    eprintln!("node stats: {stats}");
    assert_eq!(stats["cycles"], 600, "{stats}");
    let commands = stats["commands_received"].as_u64().unwrap();
    assert!(commands > 400, "{stats}");
    // A debug build on a loaded 2-core machine misses some 5 ms deadlines (p99 latency of several
    // ms was seen); a broken detector counts (nearly) every cycle.
    assert!(stats["missed_cycles"].as_u64().unwrap() < 300, "half the cycles missed: {stats}");
    assert!(stats["jitter_s"]["p50"].as_f64().unwrap() < 2e-3, "{stats}");
    assert!(stats["jitter_s"]["max"].as_f64().unwrap() >= stats["jitter_s"]["p99"].as_f64().unwrap());
    assert!(stats["latency_s"]["p50"].as_f64().unwrap() > 0.0, "{stats}");
    assert!((stats["steps_per_s"].as_f64().unwrap() / RATE_HZ - 1.0).abs() < 0.1, "{stats}");
    assert!(plant.stderr_text().contains("realtime stats: 600 cycles"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_stops_an_unlimited_run_cleanly() {
    const DOMAIN: u16 = 62;
    let dir = scratch("sigterm");
    let stats_file = dir.join("stats.json");
    let peer = Peer::new(DOMAIN);
    let stats_param = format!("stats_file:={}", stats_file.display());
    let mut plant = PlantProcess::start(DOMAIN, &dir, &["rate_hz:=500.0", &stats_param]);
    let samples = peer.joint_states.async_stream();
    futures::pin_mut!(samples);
    for _ in 0..20 {
        let s = tokio::time::timeout(Duration::from_secs(30), samples.next()).await;
        assert!(matches!(s, Ok(Some(Ok(_)))), "no samples:\n{}", plant.stderr_text());
    }
    plant.signal(libc::SIGTERM);
    let status = plant.wait_exit(Duration::from_secs(10)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());
    let stats = read_stats(&stats_file);
    assert!(stats["cycles"].as_u64().unwrap() >= 19, "{stats}");
    assert_eq!(stats["commands_received"], 0);
    assert!(plant.stderr_text().contains("Terminate: stopping"));
    assert!(plant.stdout_text().contains("\"mode\":\"realtime\""));
}
