//! Bad input to the running node is refused with a reason and changes nothing: invalid
//! parameters through the parameter service, NaN references and setpoints.

mod node_support;

use node_support::*;
use ros2_client::ParameterValue;

/// One lockstep cycle at 1 kHz; returns its cycle number (= step index).
async fn cycle(peer: &Peer, plant: &mut feed_plant_sim::Plant, k: &mut u64) -> u64 {
    let at = *k;
    *k += 1;
    let y = plant.measured_position_m();
    plant.step(peer.exchange(stamp(at, 1_000_000), y).await.voltage);
    at
}

fn rejected(r: &ros2_client::parameters::raw::SetParametersResult, needle: &str) {
    assert!(!r.successful, "expected a refusal containing '{needle}'");
    assert!(r.reason.contains(needle), "reason '{}' lacks '{needle}'", r.reason);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_parameters_are_rejected_with_a_reason_and_change_nothing() {
    const DOMAIN: u16 = 72;
    let controller = ControllerProcess::start(DOMAIN, &["-p", "rate_hz:=500.0"]);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    let period_ns = 2_000_000;
    for k in 0..5 {
        let y = plant.measured_position_m();
        plant.step(peer.exchange(stamp(k, period_ns), y).await.voltage);
    }

    rejected(&peer.set_param("controller", ParameterValue::String("pid".into())).await, "pole_placement, mrac");
    rejected(&peer.set_param("rate_hz", ParameterValue::Double(-1.0)).await, "out of range");
    rejected(&peer.set_param("rate_hz", ParameterValue::String("fast".into())).await, "wrong type");
    rejected(&peer.set_param("mrac.structure", ParameterValue::String("rd4".into())).await, "paper, relative_degree_3");
    // A value the table allows but the design refuses (cross check in from_params).
    rejected(&peer.set_param("mrac.paper.a", ParameterValue::Double(700.0)).await, "mrac");
    // An initial profile outside the stroke.
    let r = peer.set_param("reference.waveform", ParameterValue::String("step".into())).await;
    assert!(r.successful, "{}", r.reason);
    rejected(&peer.set_param("reference.amplitude", ParameterValue::Double(0.5)).await, "outside the stroke");
    assert_eq!(peer.get_param("reference.amplitude").await, ParameterValue::Double(0.0));

    assert_eq!(peer.get_param("controller").await, ParameterValue::String("pole_placement".into()));
    assert_eq!(peer.get_param("rate_hz").await, ParameterValue::Double(500.0));
    assert_eq!(peer.get_param("mrac.structure").await, ParameterValue::String("relative_degree_3".into()));
    // The loop runs on as before.
    peer.drain();
    let y = plant.measured_position_m();
    peer.exchange(stamp(5, period_ns), y).await;
    let s = peer.state_where("cycle 5", |s| s.cycle == 5).await;
    assert_eq!((s.controller.as_str(), s.mrac_structure.as_str()), ("pole_placement", "relative_degree_3"));
    let log = controller.log_text();
    assert!(log.contains("refused"), "refusals are logged:\n{log}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nan_references_are_refused_counted_and_the_last_valid_one_kept() {
    const DOMAIN: u16 = 73;
    let controller = ControllerProcess::start(DOMAIN, &[]);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    let mut k = 0u64;
    // A valid hold profile, re-sent until the controller follows it (the topic is then matched).
    let hold = feed_msgs::msg::ReferenceProfile { waveform: "hold".into(), offset: 0.002, ..Default::default() };
    loop {
        peer.reference.publish(hold.clone()).unwrap();
        let at = cycle(&peer, &mut plant, &mut k).await;
        let s = peer.state_where("this cycle", |s| s.cycle == at).await;
        if s.reference == 0.002 {
            assert_eq!(s.rejected_references, 0);
            break;
        }
        assert!(at < 2000, "the hold profile never arrived");
    }
    // The same for the setpoint topic.
    loop {
        peer.setpoint.publish(feed_msgs::std_msgs::Float64 { data: 0.003 }).unwrap();
        let at = cycle(&peer, &mut plant, &mut k).await;
        if peer.state_where("this cycle", |s| s.cycle == at).await.reference == 0.003 {
            break;
        }
        assert!(at < 4000, "the setpoint never arrived");
    }

    let nan = feed_msgs::msg::ReferenceProfile { waveform: "sine".into(), amplitude: f64::NAN, frequency: 2.0, ..Default::default() };
    peer.reference.publish(nan).unwrap();
    let unknown = feed_msgs::msg::ReferenceProfile { waveform: "square".into(), amplitude: 0.01, ..Default::default() };
    peer.reference.publish(unknown).unwrap();
    peer.setpoint.publish(feed_msgs::std_msgs::Float64 { data: f64::NAN }).unwrap();
    peer.setpoint.publish(feed_msgs::std_msgs::Float64 { data: 1.0 }).unwrap();
    let s = loop {
        let at = cycle(&peer, &mut plant, &mut k).await;
        let s = peer.state_where("this cycle", |s| s.cycle == at).await;
        if s.rejected_references >= 4 {
            break s;
        }
        assert!(at < 8000, "refusals not counted: {s:?}");
    };
    assert_eq!(s.rejected_references, 4);
    assert_eq!(s.reference, 0.003, "the last valid reference is kept");
    let log = controller.log_text();
    for needle in ["feed/reference_profile refused", "feed/setpoint refused", "finite", "unknown waveform 'square'", "outside the stroke"] {
        assert!(log.contains(needle), "log lacks '{needle}':\n{log}");
    }
}
