//! Every verb against real DDS peers: ros2-client nodes in this process (a subscriber that
//! checks what feedctl published, publishers of ControllerState / JointState / rosout) and
//! feed_ros's shell_demo example node for the parameter services. Each test has its own
//! ROS_DOMAIN_ID (90-97).

mod common;
use common::*;
use feed_msgs::msg::{ControllerState, ReferenceProfile};
use feed_msgs::rcl_interfaces::Log;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use feed_msgs::builtin_interfaces::Time;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(40);
/// feedctl's wait for a matched subscriber and its acknowledgement: these tests run side by side
/// with the parameter tests' nodes on two cores, where discovery has taken longer than the 5 s
/// default (a fresh-clone CI run: the namespaced ramp never went out). The default's own exit
/// code is `nothing_answering_exits_3_within_the_timeout`'s subject.
const PUBLISH_TIMEOUT: &str = "30";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reference_sine_reaches_a_subscriber() {
    const D: u16 = 90;
    let mut peer = Peer::new(D, "/", "controller_peer");
    let sub = peer.subscription::<ReferenceProfile>("/feed/reference_profile", "feed_msgs", "ReferenceProfile");
    let run = feedctl_async(D, &["--timeout", PUBLISH_TIMEOUT, "reference", "sine", "--amplitude", "0.05", "--frequency", "2", "--offset", "-0.01", "--phase", "0.5"]);
    let (run, msg) = tokio::join!(run, next_message(&sub, LIMIT));
    ok(&run);
    assert_eq!(msg.waveform, "sine");
    assert_eq!((msg.amplitude, msg.frequency, msg.offset, msg.phase, msg.duration), (0.05, 2.0, -0.01, 0.5, 0.0));
    assert_eq!(msg.header.stamp, Time::default(), "zero stamp = start on receipt");

    // ramp in a namespace reaches /arm1/feed/reference_profile
    let sub = peer.subscription::<ReferenceProfile>("/arm1/feed/reference_profile", "feed_msgs", "ReferenceProfile");
    let run = feedctl_async(D, &["--timeout", PUBLISH_TIMEOUT, "--namespace", "/arm1", "reference", "ramp", "--amplitude", "0.02", "--duration", "4"]);
    let (run, msg) = tokio::join!(run, next_message(&sub, LIMIT));
    ok(&run);
    assert_eq!((msg.waveform.as_str(), msg.amplitude, msg.duration), ("ramp", 0.02, 4.0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn setpoint_reaches_a_subscriber() {
    const D: u16 = 91;
    let mut peer = Peer::new(D, "/", "controller_peer");
    let sub = peer.subscription::<Float64>("/feed/setpoint", "std_msgs", "Float64");
    let (run, msg) = tokio::join!(feedctl_async(D, &["--timeout", PUBLISH_TIMEOUT, "setpoint", "-0.0125"]), next_message(&sub, LIMIT));
    ok(&run);
    assert_eq!(msg.data, -0.0125);
    assert!(run.stdout.contains("/feed/setpoint"), "{run:?}");
}

#[test]
fn bad_input_is_refused_with_exit_2_before_any_dds() {
    for args in [
        &["reference", "hold", "--amplitude", "1"][..],
        &["reference", "sine", "--amplitude", "0.05"],
        &["reference", "sine", "--amplitude", "0.05", "--frequency", "0"],
        &["reference", "ramp", "--amplitude", "0.05", "--duration", "-1"],
        &["reference", "triangle"],
        &["reference", "step", "--amplitude", "nan"],
        &["setpoint", "abc"],
        &["setpoint", "inf"],
        &["--timeout", "0", "status"],
        &["--namespace", "bad//ns", "setpoint", "0"],
        &["param", "set", "a", "b", "c", "d"],
        &["echo", "state", "--count", "0"],
        &["frobnicate"],
    ] {
        let r = feedctl(97, args);
        assert_eq!(r.code, 2, "{args:?}: {r:?}");
        assert!(!r.stderr.trim().is_empty(), "{args:?}: no message");
        assert!(r.elapsed < Duration::from_secs(3), "{args:?} took {:?}", r.elapsed);
    }
    let r = Command::new(env!("CARGO_BIN_EXE_feedctl")).arg("status").env("ROS_DOMAIN_ID", "150").output().unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("ROS_DOMAIN_ID"));
    let help = feedctl(97, &["--help"]);
    ok(&help);
    assert!(help.stdout.contains("Exit codes") && help.stdout.contains("3  no node"), "{help:?}");
}
use std::process::Command;

#[test]
fn nothing_answering_exits_3_within_the_timeout() {
    // Domain 97 has no nodes in these tests.
    for args in [
        &["--timeout", "1", "reference", "hold"][..],
        &["--timeout", "1", "setpoint", "0"],
        &["--timeout", "1", "param", "list"],
        &["--timeout", "1", "param", "get", "/feed_plant_sim", "mode"],
        &["--timeout", "1", "param", "set", "controller", "mrac"],
        &["--timeout", "1", "echo", "state", "--count", "1"],
        &["--timeout", "1", "status"],
    ] {
        let r = feedctl(97, args);
        assert_eq!(r.code, 3, "{args:?}: {r:?}");
        assert!(r.stderr.contains("timed out after 1.0 s"), "{args:?}: {r:?}");
        assert!(r.elapsed < Duration::from_secs(4), "{args:?} took {:?}", r.elapsed);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn param_verbs_against_the_shell_demo_node() {
    const D: u16 = 92;
    let _demo = start_node(&shell_demo_exe(), D, &[]);
    // The first call waits for discovery; later ones find the node at once.
    let list = feedctl_async(D, &["--timeout", "15", "param", "list", "/shell_demo"]).await;
    ok(&list);
    let names: Vec<&str> = list.stdout.lines().collect();
    assert_eq!(names, ["  filter.taps", "  gain", "  limit", "  mode", "  rate_hz", "  use_sim_time"], "{list:?}");

    let get = feedctl_async(D, &["param", "get", "/shell_demo", "gain"]).await;
    ok(&get);
    assert_eq!(get.stdout, "Double value is: 1.0\n");
    let get = feedctl_async(D, &["param", "get", "shell_demo", "filter.taps"]).await;
    assert_eq!(get.stdout, "Integer value is: 3\n", "{get:?}");

    let set = feedctl_async(D, &["param", "set", "/shell_demo", "gain", "2.5"]).await;
    ok(&set);
    assert_eq!(set.stdout, "Set parameter successful\n");
    let get = feedctl_async(D, &["param", "get", "/shell_demo", "gain"]).await;
    assert_eq!(get.stdout, "Double value is: 2.5\n", "{get:?}");

    // Refusals: out of range, cross-parameter rule, wrong YAML type (1000 is an integer), read-only.
    for (args, reason) in [
        (&["param", "set", "/shell_demo", "gain", "20.0"][..], "gain"),
        (&["param", "set", "/shell_demo", "limit", "1.0"], "must not exceed"),
        (&["param", "set", "/shell_demo", "gain", "fast"], "wrong type"),
        (&["param", "set", "/shell_demo", "gain", "[1, 2]"], "wrong type"),
        (&["param", "set", "/shell_demo", "rate_hz", "50.0"], "rate_hz"),
        (&["param", "set", "/shell_demo", "mode", "sideways"], "mode"),
        (&["param", "set", "/shell_demo", "nope", "1"], "nope"),
    ] {
        let r = feedctl_async(D, args).await;
        assert_eq!(r.code, 1, "{args:?}: {r:?}");
        assert!(r.stderr.starts_with("Setting parameter failed: "), "{args:?}: {r:?}");
        assert!(r.stderr.contains(reason), "{args:?}: reason should mention {reason}: {r:?}");
    }
    let get = feedctl_async(D, &["param", "get", "/shell_demo", "gain"]).await;
    assert_eq!(get.stdout, "Double value is: 2.5\n", "refusals changed nothing: {get:?}");

    let set = feedctl_async(D, &["param", "set", "/shell_demo", "mode", "hold"]).await;
    ok(&set);
    let get = feedctl_async(D, &["param", "get", "/shell_demo", "mode"]).await;
    assert_eq!(get.stdout, "String value is: hold\n");

    let d = feedctl_async(D, &["param", "describe", "/shell_demo", "rate_hz"]).await;
    ok(&d);
    assert!(d.stdout.starts_with("Parameter name: rate_hz\n  Type: double\n  Description: loop rate [Hz]\n"), "{d:?}");
    assert!(d.stdout.contains("    Read only: true\n"), "{d:?}");
    // (0, 10000] is open at 0: no range a tool would read as allowing 0, the exact rule instead.
    assert!(!d.stdout.contains("Min value"), "{d:?}");
    assert!(d.stdout.contains("    Additional constraints: (0.0, 10000.0]: strictly greater than 0.0 and at most 10000.0\n"), "{d:?}");
    let d = feedctl_async(D, &["param", "describe", "/shell_demo", "filter.taps"]).await;
    assert!(d.stdout.contains("  Type: integer\n") && d.stdout.contains("    Read only: false\n") && d.stdout.contains("    Min value: 1\n    Max value: 64\n"), "{d:?}");

    for args in [&["param", "get", "/shell_demo", "nope"][..], &["param", "describe", "/shell_demo", "nope"]] {
        let r = feedctl_async(D, args).await;
        assert_eq!(r.code, 1, "{args:?}: {r:?}");
        assert!(r.stderr.contains("Parameter not set"), "{r:?}");
    }
    // The default node is /feed_controller: not running here.
    let r = feedctl_async(D, &["--timeout", "1", "param", "get", "gain"]).await;
    assert_eq!(r.code, 3, "{r:?}");
    assert!(r.stderr.contains("/feed_controller"), "{r:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn param_in_a_namespace() {
    const D: u16 = 93;
    let _demo = start_node(&shell_demo_exe(), D, &["--ros-args", "-r", "__ns:=/arm1"]);
    let set = feedctl_async(D, &["--timeout", "15", "--namespace", "/arm1", "param", "set", "shell_demo", "gain", "4.0"]).await;
    ok(&set);
    let get = feedctl_async(D, &["param", "get", "/arm1/shell_demo", "gain"]).await;
    assert_eq!(get.stdout, "Double value is: 4.0\n", "{get:?}");
    let r = feedctl_async(D, &["--timeout", "1", "param", "get", "/shell_demo", "gain"]).await;
    assert_eq!(r.code, 3, "not in the root namespace: {r:?}");
}

fn state(cycle: u64, controller: &str) -> ControllerState {
    let mut s = ControllerState {
        controller: controller.into(),
        mrac_structure: "relative_degree_3".into(),
        cycle,
        loop_latency: 1.0e-4,
        compute_time: 1.0e-5,
        model_error: f64::NAN,
        theta: vec![0.5, -1.0],
        ..Default::default()
    };
    s.header.stamp = Time::from_nanos(1_000_000_000 + cycle as i64 * 1_000_000); // 1 kHz in stamp time
    s
}

/// Publishes ControllerState every `period` with a 1 ms stamp step per cycle until aborted.
fn spawn_state_publisher(peer: &mut Peer, topic: &str, period: Duration) -> tokio::task::JoinHandle<()> {
    let pubr = peer.publisher::<ControllerState>(topic, "feed_msgs", "ControllerState", &feed_ros::qos::reliable());
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        for cycle in 0.. {
            tick.tick().await;
            let _ = pubr.publish(state(cycle, "mrac"));
        }
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn echo_state_yaml_and_json() {
    const D: u16 = 94;
    let mut peer = Peer::new(D, "/", "feed_controller");
    let task = spawn_state_publisher(&mut peer, "/feed/controller_state", Duration::from_millis(5));
    let r = feedctl_async(D, &["echo", "state", "--count", "3"]).await;
    ok(&r);
    let docs: Vec<&str> = r.stdout.split("---\n").filter(|d| !d.trim().is_empty()).collect();
    assert_eq!(docs.len(), 3, "{r:?}");
    assert_eq!(r.stdout.matches("---\n").count(), 3);
    for d in &docs {
        let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(d).unwrap();
        assert_eq!(v["controller"].as_str(), Some("mrac"), "{d}");
        assert!(v["model_error"].as_f64().unwrap().is_nan(), "{d}");
        assert_eq!(v["theta"][1].as_f64(), Some(-1.0));
        assert!(v["header"]["stamp"]["sec"].as_i64().is_some(), "{d}");
    }
    assert!(docs[0].starts_with("header:\n  stamp:\n    sec: "), "ros2 topic echo layout: {}", docs[0]);

    let r = feedctl_async(D, &["echo", "state", "--count", "5", "--json"]).await;
    ok(&r);
    let lines: Vec<serde_json::Value> = r.stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5, "{r:?}");
    let cycles: Vec<u64> = lines.iter().map(|l| l["cycle"].as_u64().unwrap()).collect();
    assert!(cycles.windows(2).all(|w| w[1] > w[0]), "{cycles:?}");
    assert!(lines[0]["model_error"].is_null(), "NaN prints as null");

    // `echo ... | head -n 1`: the closed pipe ends feedctl quietly.
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_feedctl"))
        .args(["echo", "state", "--json"])
        .env("ROS_DOMAIN_ID", D.to_string())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (status, _out, err) = tokio::task::spawn_blocking(move || {
        let mut child = child;
        let stdout = child.stdout.take().unwrap();
        let mut first = String::new();
        std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut first).unwrap();
        assert!(first.contains("\"cycle\""), "{first}");
        // reader dropped: pipe closed
        wait_with_limit(child, WALL, "feedctl echo with a closed pipe")
    })
    .await
    .unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    task.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn echo_joint_states() {
    const D: u16 = 95;
    let mut peer = Peer::new(D, "/", "feed_plant_sim");
    let pubr = peer.publisher::<JointState>("/feed/joint_states", "sensor_msgs", "JointState", &feed_ros::qos::reliable());
    let task = tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(5));
        for k in 0.. {
            tick.tick().await;
            let mut m = JointState { name: vec!["feed_joint".into()], position: vec![k as f64 * 1e-6], ..Default::default() };
            m.header.stamp = Time::from_nanos(k * 1_000_000);
            let _ = pubr.publish(m);
        }
    });
    let r = feedctl_async(D, &["echo", "joint_states", "--count", "2"]).await;
    ok(&r);
    assert_eq!(r.stdout.matches("---\n").count(), 2, "{r:?}");
    assert!(r.stdout.contains("name:\n- feed_joint\nposition:\n- "), "{r:?}");
    assert!(r.stdout.contains("velocity: []\n"), "{r:?}");
    task.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn status_reports_nodes_rate_latency_controller_and_warnings() {
    const D: u16 = 96;
    let mut peer = Peer::with_parameter_services(D, "/", "feed_controller");
    let task = spawn_state_publisher(&mut peer, "/feed/controller_state", Duration::from_millis(2));
    let rosout = peer.publisher::<Log>("/rosout", "rcl_interfaces", "Log", &feed_ros::qos::reliable_depth(100));
    let logs = tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(100));
        loop {
            tick.tick().await;
            let _ = rosout.publish(Log { level: Log::WARN, name: "feed_controller".into(), msg: "measurement late".into(), ..Default::default() });
            let _ = rosout.publish(Log { level: Log::INFO, name: "feed_controller".into(), msg: "all fine".into(), ..Default::default() });
        }
    });
    let r = feedctl_async(D, &["--timeout", "15", "status", "--window", "1"]).await;
    ok(&r);
    let o = &r.stdout;
    assert!(o.contains("nodes:\n") && o.contains("  /feed_controller\n"), "{o}\nstderr: {}", r.stderr);
    assert!(!o.contains("_feedctl"), "hidden nodes are not listed: {o}");
    assert!(o.contains("  /feed/controller_state: 1\n"), "{o}");
    assert!(o.contains("controller: mrac (mrac.structure relative_degree_3)"), "{o}");
    // Stamps advance 1 ms per cycle whatever the publishing period: the loop rate is 1000 Hz.
    assert!(o.contains("loop rate: 1000.0 Hz"), "{o}");
    assert!(o.contains("latency: mean 100.0 us, max 100.0 us"), "{o}");
    assert!(o.contains("missed cycles: 0;"), "{o}");
    assert!(o.contains("[WARN]") && o.contains("measurement late"), "{o}");
    assert!(!o.contains("all fine"), "INFO is below WARN: {o}");
    assert_eq!(o.matches("measurement late").count(), 1, "repeats are counted, not listed: {o}");
    task.abort();
    logs.abort();
}
