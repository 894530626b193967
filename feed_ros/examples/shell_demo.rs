//! A minimal feed node on the shell, for tests and as a template: it subscribes `feed/in`
//! (std_msgs/Float64) and publishes `gain * data` (mode `echo`) or the last output (mode `hold`) on
//! `feed/out`. `gain` must not exceed `limit` (a cross-parameter rule the shell cannot know).
//! It also echoes sensor_msgs/JointState from `feed/joints_in` to `feed/joints_out` unchanged, so
//! a test can send samples of any size through a ros2-client node and back.
//!
//! `cargo run -p feed_ros --example shell_demo -- --ros-args -p gain:=2.0 -r __ns:=/arm1`

use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};
use feed_ros::{qos, NodeShell};
use futures::StreamExt;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// std_msgs/msg/Float64
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Float64 {
    data: f64,
}

/// builtin_interfaces/msg/Time
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

/// std_msgs/msg/Header
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

/// sensor_msgs/msg/JointState
#[derive(Clone, Debug, Serialize, Deserialize)]
struct JointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

static TABLE: ParamTable = ParamTable {
    node: "shell_demo",
    params: &[
        ParamSpec {
            name: "gain",
            default: Value::Double(1.0),
            range: Range::Double { min: 0.0, max: 10.0 },
            unit: "",
            description: "output = gain * input",
            runtime: true,
        },
        ParamSpec {
            name: "limit",
            default: Value::Double(5.0),
            range: Range::Any,
            unit: "",
            description: "the largest gain allowed",
            runtime: true,
        },
        ParamSpec {
            name: "rate_hz",
            default: Value::Double(100.0),
            range: Range::DoubleAbove { min: 0.0, max: 10000.0 },
            unit: "Hz",
            description: "loop rate",
            runtime: false,
        },
        ParamSpec {
            name: "mode",
            default: Value::String(Cow::Borrowed("echo")),
            range: Range::OneOf(&["echo", "hold"]),
            unit: "",
            description: "echo scales each input; hold repeats the last output",
            runtime: true,
        },
        ParamSpec {
            name: "filter.taps",
            default: Value::Integer(3),
            range: Range::Integer { min: 1, max: 64 },
            unit: "",
            description: "unused; shows a nested integer parameter",
            runtime: true,
        },
    ],
};

/// The node's config builder: the whole set, checked together.
fn validate(p: &ParamSet) -> Result<(), String> {
    if p.f64("gain") > p.f64("limit") {
        return Err(format!("gain ({}) must not exceed limit ({})", p.f64("gain"), p.f64("limit")));
    }
    Ok(())
}

#[tokio::main]
async fn main() {
    let mut shell = NodeShell::start(&TABLE, std::env::args(), validate).unwrap_or_else(|e| e.exit());
    let shutdown = feed_ros::shutdown_signal().expect("signal handlers");
    let log = shell.logger();
    let input = shell
        .subscription::<Float64>("feed/in", "std_msgs", "Float64", &qos::reliable())
        .unwrap_or_else(|e| panic!("{e}"));
    let output = shell
        .publisher::<Float64>("feed/out", "std_msgs", "Float64", &qos::reliable())
        .unwrap_or_else(|e| panic!("{e}"));
    let joints_in = shell
        .subscription::<JointState>("feed/joints_in", "sensor_msgs", "JointState", &qos::reliable())
        .unwrap_or_else(|e| panic!("{e}"));
    let joints_out = shell
        .publisher::<JointState>("feed/joints_out", "sensor_msgs", "JointState", &qos::reliable())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut updates = shell.param_updates();
    let mut params = shell.params();
    println!("ready {} in={} out={}", shell.identity().fully_qualified_name(), shell.resolve("feed/in").unwrap(), shell.resolve("feed/out").unwrap());
    let inputs = input.async_stream();
    let joints = joints_in.async_stream();
    tokio::pin!(shutdown, inputs, joints);
    let mut last = 0.0;
    loop {
        tokio::select! {
            sig = &mut shutdown => {
                log.info(&format!("{sig:?}: shutting down"));
                break;
            }
            Ok(()) = updates.changed() => {
                params = updates.borrow_and_update().clone();
            }
            Some(msg) = inputs.next() => match msg {
                Ok((m, _)) => {
                    if params.str("mode") == "echo" {
                        last = params.f64("gain") * m.data;
                    }
                    if let Err(e) = output.publish(Float64 { data: last }) {
                        log.warn(&format!("publish feed/out: {e}"));
                    }
                }
                Err(e) => log.warn(&format!("feed/in: {e}")),
            },
            Some(msg) = joints.next() => match msg {
                Ok((m, _)) => {
                    if let Err(e) = joints_out.publish(m) {
                        log.warn(&format!("publish feed/joints_out: {e}"));
                    }
                }
                Err(e) => log.warn(&format!("feed/joints_in: {e}")),
            },
        }
    }
    shell.shutdown().await;
}
