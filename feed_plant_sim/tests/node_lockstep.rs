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

/// The same loop without DDS: y = measured; u = law(y); plant.step(u); `change` is applied
/// (as `set_at_runtime` + `reconfigure`) before step `at`.
fn direct_trajectory(overrides: &[(&str, Value)], change: Option<(i64, &str, Value)>) -> Vec<f64> {
    let mut p = ParamSet::defaults(&PARAMS);
    for (name, v) in overrides {
        p.set(name, v).unwrap();
    }
    let mut plant = Plant::new(&PlantConfig::from_params(&p).unwrap()).unwrap();
    let mut ys = Vec::new();
    for k in 0..STEPS {
        if let Some((at, name, v)) = &change {
            if k == *at {
                p.set_at_runtime(name, v).unwrap();
                plant.reconfigure(&PlantConfig::from_params(&p).unwrap()).unwrap();
            }
        }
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
    // Samples that came before their /clock: a sim-time controller answers a sample only once its
    // clock shows the sample's time (the node publishes /clock t_k before sample k).
    let mut early: Vec<(i64, f64)> = Vec::new();
    let samples = peer.joint_states.async_stream();
    let clock_stream = peer.clock.async_stream();
    futures::pin_mut!(samples, clock_stream);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    while !answers.contains_key(&STEPS) {
        tokio::select! {
            _ = tokio::time::sleep_until(deadline) => panic!(
                "final sample not answered within 60 s ({} samples, clocks up to {:?}); stderr:\n{}",
                positions.len(), clocks.last(), plant.stderr_text()),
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
                early.push((k, y));
            }
        }
        let now = clocks.last().copied().unwrap_or(-1);
        for (k, y) in std::mem::take(&mut early) {
            let t = k * PERIOD_NS;
            if t > now {
                early.push((k, y));
                continue;
            }
            if k == DECOYS_AT && !answers.contains_key(&k) {
                peer.send(Time::from_nanos(t + 1), 9.0); // wrong stamp: must be ignored
                peer.send(Time::from_nanos(t), f64::NAN); // refused
            }
            let u = *answers.entry(k).or_insert_with(|| law(y));
            peer.send(Time::from_nanos(t), u);
        }
    }
    let status = plant.wait_exit(Duration::from_secs(20)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());

    // The trajectory, bit-identical (noise seeded, quantised) to the direct loop.
    let direct = direct_trajectory(&[("noise_stddev_m", Value::Double(2e-6))], None);
    assert_eq!(positions.len() as i64, STEPS + 1);
    for (k, want) in direct.iter().enumerate() {
        let got = positions[&(k as i64)];
        assert!((got - want).abs() <= 1e-12, "sample {k}: DDS {got} vs direct {want}");
        assert_eq!(got.to_bits(), want.to_bits(), "sample {k} differs in its bits");
    }
    assert!(direct[STEPS as usize] > 0.5 * REFERENCE_M, "the loop should move the axis: {}", direct[STEPS as usize]);

    // /clock: 0, then one period per answered sample (a resend repeats the current time), never
    // backwards, ending at STEPS periods. (The keep-last-1 writer may drop a value on a loaded
    // machine, so gaps are allowed; the test answers each sample only after its /clock came.)
    assert!(!clocks.is_empty());
    assert!(clocks.windows(2).all(|w| w[1] >= w[0]), "/clock went backwards: {clocks:?}");
    assert!(clocks.windows(2).any(|w| w[1] == w[0]), "the resend should repeat /clock t_k: {clocks:?}");
    assert!(clocks.iter().all(|c| c % PERIOD_NS == 0));
    assert_eq!(*clocks.last().unwrap(), STEPS * PERIOD_NS);
    assert!(clocks.len() as i64 >= STEPS / 2, "only {} /clock messages", clocks.len());

    assert!(deliveries[&SILENT_AT] >= 2, "the unanswered sample was not re-published");
    let stats = read_stats(&stats_file);
    eprintln!("node stats: {stats}");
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

/// A client of the node's rcl_interfaces/SetParameters service.
struct SetClient {
    node: ros2_client::Node,
    client: ros2_client::Client<rcl::SetParametersRequest, rcl::SetParametersResponse>,
}

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;

impl SetClient {
    fn new(domain: u16) -> SetClient {
        use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions, ServiceMapping, ServiceTypeName};
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx.new_node(NodeName::new("/", "param_client").unwrap(), NodeOptions::new()).unwrap();
        tokio::spawn(node.spinner().unwrap().spin());
        let qos = feed_ros::qos::reliable();
        let client = node
            .create_client(
                ServiceMapping::Enhanced,
                &Name::new("/feed_plant_sim", "set_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos.clone(),
                qos,
            )
            .unwrap();
        SetClient { node, client }
    }

    async fn set(&self, name: &str, value: f64) -> raw::SetParametersResult {
        let req = rcl::SetParametersRequest {
            parameter: vec![raw::Parameter { name: name.into(), value: ros2_client::ParameterValue::Double(value).into() }],
        };
        let call = self.client.async_call_service(req);
        let r = tokio::time::timeout(Duration::from_secs(20), call).await.expect("set_parameters: no answer");
        r.unwrap().results.remove(0)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn runtime_changes_apply_between_two_periods_and_refusals_change_nothing() {
    const DOMAIN_PARAMS: u16 = 66;
    /// The controller changes gain_scale while holding the answer to this sample.
    const CHANGE_AT: i64 = 20; // while the axis moves
    let dir = scratch("lockstep_params");
    let peer = Peer::new(DOMAIN_PARAMS);
    let params = SetClient::new(DOMAIN_PARAMS);
    let mut plant = PlantProcess::start(DOMAIN_PARAMS, &dir, &["mode:=lockstep", "duration_s:=0.3"]);
    tokio::time::timeout(Duration::from_secs(30), params.client.wait_for_service(&params.node))
        .await
        .expect("set_parameters service did not appear");

    let mut positions: HashMap<i64, f64> = HashMap::new();
    let mut answers: HashMap<i64, f64> = HashMap::new();
    let samples = peer.joint_states.async_stream();
    futures::pin_mut!(samples);
    while !positions.contains_key(&STEPS) {
        let s = tokio::time::timeout(Duration::from_secs(30), samples.next()).await;
        let Ok(Some(Ok((js, _)))) = s else { panic!("no sample; stderr:\n{}", plant.stderr_text()) };
        let k = js.header.stamp.to_nanos() / PERIOD_NS;
        positions.insert(k, js.position[0]);
        if k == CHANGE_AT && !answers.contains_key(&k) {
            let refused = params.set("friction.coulomb", -1.0).await;
            assert!(!refused.successful);
            assert!(refused.reason.contains("friction.coulomb") && refused.reason.contains("out of range"), "{}", refused.reason);
            let refused = params.set("gain_scale", f64::NAN).await;
            assert!(!refused.successful && refused.reason.contains("finite"), "{}", refused.reason);
            let accepted = params.set("gain_scale", 2.0).await;
            assert!(accepted.successful, "{}", accepted.reason);
        }
        let u = *answers.entry(k).or_insert_with(|| law(js.position[0]));
        peer.send(js.header.stamp, u);
    }
    let status = plant.wait_exit(Duration::from_secs(20)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());

    // The answer to CHANGE_AT was sent after the change was accepted: the node steps CHANGE_AT with
    // the old plant and everything after with the new one.
    let direct = direct_trajectory(&[], Some((CHANGE_AT + 1, "gain_scale", Value::Double(2.0))));
    let unchanged = direct_trajectory(&[], None);
    for (k, want) in direct.iter().enumerate() {
        assert_eq!(positions[&(k as i64)].to_bits(), want.to_bits(), "sample {k}: DDS {} vs direct {want}", positions[&(k as i64)]);
    }
    // The change must matter, and its timing too, for this test to mean anything.
    assert_ne!(direct, unchanged);
    for other in [CHANGE_AT, CHANGE_AT + 2] {
        assert_ne!(direct, direct_trajectory(&[], Some((other, "gain_scale", Value::Double(2.0)))), "{other}");
    }
    assert!(plant.stderr_text().contains("gain_scale: 1.0 -> 2.0"), "{}", plant.stderr_text());
}
