//! Invalid values sent to the running nodes' parameter services are refused with a reason
//! (successful=false) and change nothing: get still shows the old value. Domain 13.

use feed_system_tests::peer::{ParamClient, Peer};
use feed_system_tests::{rig, scratch_dir};
use ros2_client::ParameterValue;

const DOMAIN: u16 = 13;

async fn refused(c: &ParamClient, name: &str, value: ParameterValue, old: ParameterValue, needle: &str) {
    let shown = format!("{value:?}");
    let r = c.set(name, value).await;
    assert!(!r.successful, "{name} := {shown} was accepted");
    assert!(!r.reason.trim().is_empty(), "{name} := {shown} refused without a reason");
    assert!(
        r.reason.to_lowercase().contains(&needle.to_lowercase()),
        "{name} := {shown}: the reason '{}' does not say '{needle}'",
        r.reason
    );
    assert_eq!(c.get(name).await, old, "{name} changed although {shown} was refused");
    eprintln!("  {name} := {shown} refused: {}", r.reason);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_parameters_change_nothing() {
    let dir = scratch_dir("invalid_parameters_change_nothing");
    let mut peer = Peer::new(DOMAIN, "param_test");
    let mut controller = rig::controller(DOMAIN, &dir, &[]);
    let mut plant = rig::plant(DOMAIN, &dir, &[("mode", "realtime")]);
    let c = peer.param_client("/feed_controller");
    let p = peer.param_client("/feed_plant_sim");
    c.wait_for_services(&peer.node).await.unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    p.wait_for_services(&peer.node).await.unwrap_or_else(|e| panic!("{e}\n{}", plant.log_tail(30)));

    let pp = ParameterValue::String("pole_placement".into());
    assert_eq!(c.get("controller").await, pp);
    assert_eq!(c.get("rate_hz").await, ParameterValue::Double(1000.0));
    assert_eq!(p.get("friction.coulomb").await, ParameterValue::Double(0.2));

    // An unknown controller: the reason lists the allowed ones.
    refused(&c, "controller", ParameterValue::String("pid".into()), pp.clone(), "pole_placement").await;
    // A negative rate.
    refused(&c, "rate_hz", ParameterValue::Double(-1.0), ParameterValue::Double(1000.0), "rate_hz").await;
    // A string for a double.
    refused(&c, "command_limit_v", ParameterValue::String("fast".into()), ParameterValue::Double(10.0), "type").await;
    // NaN friction on the plant.
    refused(&p, "friction.coulomb", ParameterValue::Double(f64::NAN), ParameterValue::Double(0.2), "finite").await;
    // The plant's rate cannot change while it runs, and -1 is no rate anyway.
    refused(&p, "rate_hz", ParameterValue::Double(-1.0), ParameterValue::Double(1000.0), "rate_hz").await;
    // A string for a double on the plant.
    refused(&p, "gain_scale", ParameterValue::String("1.0".into()), ParameterValue::Double(1.0), "type").await;

    // Valid values are still accepted afterwards (the service is not stuck refusing).
    let ok = c.set("controller", ParameterValue::String("mrac".into())).await;
    assert!(ok.successful, "controller := mrac refused: {}", ok.reason);
    assert_eq!(c.get("controller").await, ParameterValue::String("mrac".into()));
    let ok = p.set("friction.coulomb", ParameterValue::Double(0.25)).await;
    assert!(ok.successful, "friction.coulomb := 0.25 refused: {}", ok.reason);
    assert_eq!(p.get("friction.coulomb").await, ParameterValue::Double(0.25));
    controller.assert_running();
    plant.assert_running();
}
