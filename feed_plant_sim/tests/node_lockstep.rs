//! mode=lockstep over DDS: the real binary against a proportional controller in the test.
//! Stamps are k·period_ns, /clock advances one period per answered sample, commands with other
//! stamps and NaN commands are ignored, a sample left unanswered is re-published, and the
//! trajectory is the one the same loop gives directly on `feed_plant_sim::Plant`.
#![cfg(feature = "node")]

mod node_common;

use feed_msgs::builtin_interfaces::Time;
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig, PARAMS};
use futures::StreamExt;
use node_common::{read_stats, scratch, Peer, PlantProcess};
use std::collections::HashMap;
use std::time::Duration;

const DOMAIN: u16 = 60;
const PERIOD_NS: i64 = 1_000_000;
const STEPS: i64 = 300;
const REFERENCE_M: f64 = 0.004;
const KP_V_PER_M: f64 = 400.0;
/// The sample the controller leaves unanswered once (forces a resend).
const SILENT_AT: i64 = 7;
/// The sample before whose answer the controller sends a wrong-stamp and a NaN command.
const DECOYS_AT: i64 = 3;

fn law(y: f64) -> f64 {
    KP_V_PER_M * (REFERENCE_M - y)
}

/// The same loop without DDS: y = measured; u = law(y); plant.step(u).
fn direct_trajectory(overrides: &[(&str, Value)]) -> Vec<f64> {
    let mut p = ParamSet::defaults(&PARAMS);
    for (name, v) in overrides {
        p.set(name, v).unwrap();
    }
    let mut plant = Plant::new(&PlantConfig::from_params(&p).unwrap()).unwrap();
    let mut ys = Vec::new();
    for _ in 0..STEPS {
        let y = plant.measured_position_m();
        ys.push(y);
        plant.step(law(y));
    }
    ys.push(plant.measured_position_m());
    ys
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_matches_the_direct_loop_bit_for_bit() {
    let dir = scratch("lockstep");
    let stats_file = dir.join("stats.json");
    let peer = Peer::new(DOMAIN);
    let stats_param = format!("stats_file:={}", stats_file.display());
    let mut plant = PlantProcess::start(
        DOMAIN,
        &dir,
        &["mode:=lockstep", "rate_hz:=1000.0", "duration_s:=0.3", "lockstep_resend_s:=0.2", "noise_stddev_m:=2e-6", &stats_param],
    );

    let mut positions: HashMap<i64, f64> = HashMap::new();
    let mut answers: HashMap<i64, f64> = HashMap::new();
    let mut deliveries: HashMap<i64, u32> = HashMap::new();
    let mut clocks: Vec<i64> = Vec::new();
    let samples = peer.joint_states.async_stream();
    let clock_stream = peer.clock.async_stream();
    futures::pin_mut!(samples, clock_stream);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    while !positions.contains_key(&STEPS) {
        tokio::select! {
            _ = tokio::time::sleep_until(deadline) => panic!(
                "no final sample within 60 s ({} samples); stderr:\n{}", positions.len(), plant.stderr_text()),
            Some(c) = clock_stream.next() => clocks.push(c.unwrap().0.clock.to_nanos()),
            Some(s) = samples.next() => {
                let (js, _) = s.unwrap();
                let t = js.header.stamp.to_nanos();
                assert_eq!(t % PERIOD_NS, 0, "stamp {t} is not a multiple of the period");
                assert_eq!(js.name, vec!["feed_joint"]);
                assert_eq!(js.position.len(), 1);
                assert!(js.velocity.is_empty() && js.effort.is_empty());
                let k = t / PERIOD_NS;
                let y = js.position[0];
                *deliveries.entry(k).or_default() += 1;
                if let Some(prev) = positions.insert(k, y) {
                    assert_eq!(prev.to_bits(), y.to_bits(), "sample {k} re-published with another value");
                }
                // Every sample is answered (duplicates with the same command) except the first
                // delivery of SILENT_AT.
                if k == SILENT_AT && deliveries[&k] == 1 {
                    continue;
                }
                if k == DECOYS_AT && !answers.contains_key(&k) {
                    peer.send(Time::from_nanos(t + 1), 9.0); // wrong stamp: must be ignored
                    peer.send(Time::from_nanos(t), f64::NAN); // refused
                }
                let u = *answers.entry(k).or_insert_with(|| law(y));
                peer.send(js.header.stamp, u);
            }
        }
    }
    let status = plant.wait_exit(Duration::from_secs(20)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());
    // Drain the /clock messages still queued.
    while let Ok(Some(c)) = tokio::time::timeout(Duration::from_millis(200), clock_stream.next()).await {
        clocks.push(c.unwrap().0.clock.to_nanos());
    }

    // The trajectory, bit-identical (noise seeded, quantised) to the direct loop.
    let direct = direct_trajectory(&[("noise_stddev_m", Value::Double(2e-6))]);
    assert_eq!(positions.len() as i64, STEPS + 1);
    for (k, want) in direct.iter().enumerate() {
        let got = positions[&(k as i64)];
        assert!((got - want).abs() <= 1e-12, "sample {k}: DDS {got} vs direct {want}");
        assert_eq!(got.to_bits(), want.to_bits(), "sample {k} differs in its bits");
    }
    assert!(direct[STEPS as usize] > 0.5 * REFERENCE_M, "the loop should move the axis: {}", direct[STEPS as usize]);

    // /clock: 0, then one period per answered sample, never backwards, ending at STEPS periods.
    assert!(!clocks.is_empty());
    assert!(clocks.windows(2).all(|w| w[1] > w[0]), "/clock not strictly increasing: {clocks:?}");
    assert!(clocks.iter().all(|c| c % PERIOD_NS == 0));
    assert_eq!(*clocks.last().unwrap(), STEPS * PERIOD_NS);
    assert!(clocks.len() as i64 >= STEPS / 2, "only {} /clock messages", clocks.len());

    assert!(deliveries[&SILENT_AT] >= 2, "the unanswered sample was not re-published");
    let stats = read_stats(&stats_file);
    assert_eq!(stats["mode"], "lockstep");
    assert_eq!(stats["cycles"], STEPS);
    assert_eq!(stats["commands_received"], STEPS, "{stats}");
    assert!(stats["missed_cycles"].as_u64().unwrap() >= 1, "{stats}");
    assert!(stats["resends"].as_u64().unwrap() >= 1, "{stats}");
    assert!(stats["refused_commands"].as_u64().unwrap() >= 1, "{stats}");
    assert!(stats["jitter_s"].is_null());
    assert!(stats["latency_s"]["p50"].as_f64().unwrap() > 0.0);
    assert!((stats["plant_time_s"].as_f64().unwrap() - 0.3).abs() < 1e-9);
    assert!(plant.stderr_text().contains("refused command"), "{}", plant.stderr_text());
    assert!(plant.stdout_text().contains("\"mode\":\"lockstep\""));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_waits_for_peers_and_stops_on_sigint() {
    const DOMAIN_ALONE: u16 = 65;
    let dir = scratch("lockstep_alone");
    let stats_file = dir.join("stats.json");
    let stats_param = format!("stats_file:={}", stats_file.display());
    let mut plant = PlantProcess::start(DOMAIN_ALONE, &dir, &["mode:=lockstep", &stats_param]);
    plant.wait_log("lockstep: waiting for a subscriber", Duration::from_secs(30)).await;
    plant.signal(libc::SIGINT);
    let status = plant.wait_exit(Duration::from_secs(10)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());
    let stats = read_stats(&stats_file);
    assert_eq!(stats["cycles"], 0, "no step without a controller: {stats}");
}
