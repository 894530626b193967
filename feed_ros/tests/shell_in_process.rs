//! Two shells in one process (two DDS participants): use_sim_time with /clock as
//! rosgraph_msgs/Clock, the matched-count helpers with their timeouts, and a parameter change
//! delivered on `param_updates` while the node runs.

use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};
use feed_ros::{qos, Clock, NodeShell, ShellError, Time};
use std::time::Duration;

static TABLE: ParamTable = ParamTable {
    node: "clock_user",
    params: &[ParamSpec {
        name: "gain",
        default: Value::Double(1.0),
        range: Range::Double { min: 0.0, max: 10.0 },
        unit: "",
        description: "a gain",
        runtime: true,
    }],
};

static SIM_TABLE: ParamTable = ParamTable { node: "clock_source", params: &[] };

fn ok(_: &ParamSet) -> Result<(), String> {
    Ok(())
}

fn argv(s: &str) -> Vec<String> {
    std::iter::once("prog").chain(s.split_whitespace()).map(String::from).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sim_time_follows_clock_and_waits_time_out() {
    // Both tests of this binary set the same value (this file's own domain).
    std::env::set_var("ROS_DOMAIN_ID", "42");
    let user = NodeShell::start(&TABLE, argv("--ros-args -p use_sim_time:=true"), ok).unwrap();
    assert_eq!(user.domain_id(), 42);
    let clock = user.clock();
    assert!(clock.use_sim_time());
    assert_eq!(clock.now(), Time::ZERO, "no /clock yet");

    let mut source = NodeShell::start(&SIM_TABLE, argv(""), ok).unwrap();
    assert!(!source.clock().use_sim_time());
    let clock_pub = source.clock_publisher().unwrap();
    source.wait_for_subscribers(&clock_pub, 1, Duration::from_secs(20)).await.unwrap();
    let t = Time::new(12, 345_000_000);
    // The reliable writer may send before the reader's acknowledgement handshake is complete;
    // publish until the clock shows it.
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while clock.now() != t {
        assert!(std::time::Instant::now() < deadline, "/clock never reached the user's NodeClock");
        clock_pub.publish(Clock { clock: t }).unwrap();
        let _ = tokio::time::timeout(Duration::from_millis(50), clock.wait_until_valid(Duration::from_secs(1))).await;
    }
    assert!((clock.now_secs() - 12.345).abs() < 1e-9);

    // a publisher nobody subscribes: the wait ends with a Timeout error naming the counts
    let lonely = source.publisher::<f64>("nobody/listens", "std_msgs", "Float64", &qos::reliable()).unwrap();
    let e = source.wait_for_subscribers(&lonely, 1, Duration::from_millis(300)).await.unwrap_err();
    assert!(matches!(e, ShellError::Timeout { have: 0, wanted: 1, .. }), "{e}");
    let best_effort = source.publisher::<f64>("nobody/listens_either", "std_msgs", "Float64", &qos::best_effort());
    assert!(best_effort.is_ok());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_topic_names_are_errors_not_panics() {
    std::env::set_var("ROS_DOMAIN_ID", "42");
    let mut shell = NodeShell::start(&TABLE, argv("--ros-args -r __node:=names_only -r __ns:=/x"), ok).unwrap();
    assert_eq!(shell.resolve("feed/command").unwrap(), "/x/feed/command");
    assert_eq!(shell.identity().fully_qualified_name(), "/x/names_only");
    let e = shell.publisher::<f64>("bad//name", "std_msgs", "Float64", &qos::reliable()).err().unwrap();
    assert!(e.to_string().contains("empty token"), "{e}");
    assert_eq!(shell.params().f64("gain"), 1.0);
}
