//! Starts the `shell_demo` example as a separate process and talks to it from a second
//! ros2-client node: the six rcl_interfaces parameter services, rejection reasons, remapping and
//! namespaces, and the parameter change reaching the node loop. Each test has its own domain.

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Client, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, ServiceMapping,
    ServiceTypeName,
};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Float64 {
    data: f64,
}

fn demo_exe() -> PathBuf {
    // target/<profile>/deps/<this test> → target/<profile>/examples/shell_demo
    let exe = std::env::current_exe().unwrap();
    let path = exe.parent().unwrap().parent().unwrap().join("examples").join("shell_demo");
    assert!(path.exists(), "{} missing: cargo test builds the examples first", path.display());
    path
}

/// The node process, killed when dropped.
struct Demo(Child);
impl Drop for Demo {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The demo node, its log (stderr) to `stderr`.
fn start_demo(domain: u16, args: &[&str], stderr: impl Into<Stdio>) -> Demo {
    let child = Command::new(demo_exe())
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap();
    Demo(child)
}

struct ParamClient {
    node: Node,
    list: Client<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    get: Client<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    set: Client<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomically: Client<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    describe: Client<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

const CALL: Duration = Duration::from_secs(10);

async fn within<T>(what: &str, f: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(CALL, f).await.unwrap_or_else(|_| panic!("{what}: no answer within {CALL:?}"))
}

impl ParamClient {
    fn new(domain: u16, target: &str) -> ParamClient {
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx.new_node(NodeName::new("/", "param_client").unwrap(), NodeOptions::new()).unwrap();
        tokio::spawn(node.spinner().unwrap().spin());
        let qos = feed_ros::qos::reliable();
        macro_rules! client {
            ($svc:literal, $ty:literal) => {
                node.create_client(
                    ServiceMapping::Enhanced,
                    &Name::new(target, $svc).unwrap(),
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .unwrap()
            };
        }
        let list = client!("list_parameters", "ListParameters");
        let get = client!("get_parameters", "GetParameters");
        let set = client!("set_parameters", "SetParameters");
        let set_atomically = client!("set_parameters_atomically", "SetParametersAtomically");
        let describe = client!("describe_parameters", "DescribeParameters");
        ParamClient { node, list, get, set, set_atomically, describe }
    }

    async fn wait_for_services(&self) {
        let t = Duration::from_secs(30);
        let all = async {
            self.list.wait_for_service(&self.node).await;
            self.get.wait_for_service(&self.node).await;
            self.set.wait_for_service(&self.node).await;
            self.set_atomically.wait_for_service(&self.node).await;
            self.describe.wait_for_service(&self.node).await;
        };
        tokio::time::timeout(t, all).await.expect("parameter services did not appear");
    }

    async fn list(&self) -> Vec<String> {
        let r = within("list", self.list.async_call_service(rcl::ListParametersRequest { prefixes: vec![], depth: 0 })).await;
        r.unwrap().result.names
    }
    async fn get(&self, name: &str) -> ParameterValue {
        let r = within("get", self.get.async_call_service(rcl::GetParametersRequest { names: vec![name.into()] })).await;
        r.unwrap().values[0].clone().into()
    }
    async fn set(&self, name: &str, value: ParameterValue) -> raw::SetParametersResult {
        let req = rcl::SetParametersRequest { parameter: vec![raw::Parameter { name: name.into(), value: value.into() }] };
        within("set", self.set.async_call_service(req)).await.unwrap().results.remove(0)
    }
    async fn describe(&self, name: &str) -> raw::ParameterDescriptor {
        let r = within("describe", self.describe.async_call_service(rcl::DescribeParametersRequest { names: vec![name.into()] })).await;
        r.unwrap().values.remove(0)
    }
}

/// The WARN and ERROR lines of a node's log.
fn loud_lines(log: &str) -> impl Iterator<Item = &str> {
    log.lines().filter(|l| l.starts_with("[WARN]") || l.starts_with("[ERROR]"))
}

fn rejected(r: &raw::SetParametersResult, needle: &str) {
    assert!(!r.successful, "expected a refusal containing '{needle}'");
    assert!(r.reason.contains(needle), "reason '{}' lacks '{needle}'", r.reason);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parameters_remaps_and_namespace_over_dds() {
    const DOMAIN: u16 = 41;
    let dir = std::env::temp_dir().join(format!("feed_ros_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("params.yaml");
    std::fs::write(&file, "/arm1/demo1:\n  ros__parameters:\n    filter: {taps: 7}\n    gain: 1.5\n").unwrap();
    let log = dir.join("demo1.log");
    let demo = start_demo(
        DOMAIN,
        &[
            "--ros-args", "-r", "__ns:=/arm1", "-r", "__node:=demo1", "-r", "feed/out:=remapped/out",
            "--params-file", file.to_str().unwrap(), "-p", "gain:=2.0",
        ],
        std::fs::File::create(&log).unwrap(),
    );
    let c = ParamClient::new(DOMAIN, "/arm1/demo1");
    c.wait_for_services().await;

    // list / get: the params file, then -p, as rcl applies them
    let names = c.list().await;
    for n in ["gain", "limit", "rate_hz", "mode", "filter.taps", "use_sim_time"] {
        assert!(names.iter().any(|x| x == n), "{n} not listed: {names:?}");
    }
    assert_eq!(c.get("gain").await, ParameterValue::Double(2.0));
    assert_eq!(c.get("filter.taps").await, ParameterValue::Integer(7));
    assert_eq!(c.get("nope").await, ParameterValue::NotSet);

    // describe: the table's description, type, read-only flag and ranges
    let d = c.describe("gain").await;
    assert_eq!(d.description, "output = gain * input");
    assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
    assert!(!d.read_only);
    assert_eq!((d.floating_point_range[0].from_value, d.floating_point_range[0].to_value), (0.0, 10.0));
    let d = c.describe("rate_hz").await;
    assert!(d.read_only);
    assert_eq!(d.description, "loop rate [Hz]");
    let d = c.describe("filter.taps").await;
    assert_eq!((d.integer_range[0].from_value, d.integer_range[0].to_value), (1, 64));
    assert_eq!(c.describe("mode").await.additional_constraints, "one of echo, hold");

    // set: accepted, and each refusal with its reason, changing nothing
    assert!(c.set("gain", ParameterValue::Double(3.0)).await.successful);
    assert_eq!(c.get("gain").await, ParameterValue::Double(3.0));
    rejected(&c.set("gain", ParameterValue::String("fast".into())).await, "wrong type");
    rejected(&c.set("gain", ParameterValue::Double(11.0)).await, "out of range");
    rejected(&c.set("gain", ParameterValue::Double(6.0)).await, "must not exceed limit");
    rejected(&c.set("rate_hz", ParameterValue::Double(50.0)).await, "cannot be changed while the node runs");
    rejected(&c.set("mode", ParameterValue::String("loud".into())).await, "one of echo, hold");
    rejected(&c.set("nope", ParameterValue::Double(1.0)).await, "no parameter named 'nope'");
    assert_eq!(c.get("gain").await, ParameterValue::Double(3.0));
    assert_eq!(c.get("rate_hz").await, ParameterValue::Double(100.0));
    // atomically: both or neither
    let both = |g: f64, l: f64| rcl::SetParametersRequest {
        parameter: vec![
            raw::Parameter { name: "limit".into(), value: ParameterValue::Double(l).into() },
            raw::Parameter { name: "gain".into(), value: ParameterValue::Double(g).into() },
        ],
    };
    let r = within("atomic", c.set_atomically.async_call_service(both(7.0, 6.0))).await.unwrap();
    rejected(&r.result, "must not exceed limit");
    assert_eq!(c.get("limit").await, ParameterValue::Double(5.0));
    let r = within("atomic", c.set_atomically.async_call_service(both(4.0, 8.0))).await.unwrap();
    assert!(r.result.successful, "{}", r.result.reason);
    assert_eq!(c.get("limit").await, ParameterValue::Double(8.0));

    // topics: feed/in in the namespace, feed/out remapped; the new gain reached the loop
    let mut node = c.node;
    let qos = feed_ros::qos::reliable();
    let ty = || MessageTypeName::new("std_msgs", "Float64");
    let in_topic = node.create_topic(&Name::parse("/arm1/feed/in").unwrap(), ty(), &qos).unwrap();
    let out_topic = node.create_topic(&Name::parse("/arm1/remapped/out").unwrap(), ty(), &qos).unwrap();
    let publisher = node.create_publisher::<Float64>(&in_topic, Some(qos.clone())).unwrap();
    let sub = node.create_subscription::<Float64>(&out_topic, Some(qos.clone())).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    let got = loop {
        assert!(Instant::now() < deadline, "no echo on /arm1/remapped/out");
        // re-publish until the node has matched us (a sample sent before matching is lost)
        publisher.publish(Float64 { data: 1.5 }).unwrap();
        if let Ok(Ok((m, _))) = tokio::time::timeout(Duration::from_millis(200), sub.async_take()).await {
            break m.data;
        }
    };
    assert_eq!(got, 6.0, "gain 4 (set atomically) times 1.5");
    // The libraries said nothing of all this: a ros2-client client's requests carry no related
    // sample identity (ros2-client warned per request), and a peer that comes and goes is normal.
    drop(demo);
    let text = std::fs::read_to_string(&log).unwrap();
    let library: Vec<&str> = loud_lines(&text).filter(|l| l.contains("[rustdds") || l.contains("[ros2_client")).collect();
    assert!(library.is_empty(), "library warnings:\n{}", library.join("\n"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_start_up_input_exits_2_with_a_reason() {
    for (env, args, needle) in [
        ("43", vec!["--ros-args", "-p", "gain:=abc"], "wrong type for gain"),
        ("43", vec!["--ros-args", "-p", "nope:=1"], "no parameter named 'nope'"),
        ("43", vec!["--ros-args", "-p", "gain:=9", "-p", "limit:=1"], "invalid configuration: gain (9) must not exceed limit (1)"),
        ("43", vec!["--ros-args", "-p", "rate_hz:=0"], "out of range"),
        ("43", vec!["--ros-args", "--params-file", "/nonexistent/p.yaml"], "cannot read /nonexistent/p.yaml"),
        ("43", vec!["--ros-args", "-r", "__ns:=/a//b"], "namespace"),
        ("43", vec!["--ros-args", "--log-level", "loud"], "not a level"),
        ("43", vec!["--ros-args", "--bogus"], "unknown argument"),
        ("150", vec![], "ROS_DOMAIN_ID='150' is not valid"),
    ] {
        let out = Command::new(demo_exe()).args(&args).env("ROS_DOMAIN_ID", env).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: '{stderr}' lacks '{needle}'");
    }
}

/// SIGTERM: exit 0, and not a warning or an error on the way, from start to exit (without
/// ROS_DISTRO, as on a machine with no ROS installation). RustDDS logged an ERROR per endpoint
/// dropped after its participant's event loop had stopped, and ros2-client warned at every start
/// that ROS_DISTRO was not set.
#[test]
fn sigterm_ends_the_node_cleanly() {
    use std::io::{BufRead, BufReader, Read};
    let mut child = Command::new(demo_exe())
        .env("ROS_DOMAIN_ID", "44")
        .env_remove("ROS_DISTRO")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.starts_with("ready /shell_demo in=/feed/in out=/feed/out"), "{line}");
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "node did not exit on SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert_eq!(status.code(), Some(0), "{stderr}");
    let loud: Vec<&str> = loud_lines(&stderr).collect();
    assert!(loud.is_empty(), "a clean start and stop logged:\n{}", loud.join("\n"));
}

static GATED: feed_params::ParamTable = feed_params::ParamTable {
    node: "gated",
    params: &[feed_params::ParamSpec {
        name: "gain",
        default: feed_params::Value::Double(1.0),
        range: feed_params::Range::Double { min: 0.0, max: 10.0 },
        unit: "",
        description: "a gain",
        runtime: true,
    }],
};

/// The parameter service validates a request and delivers its set under the commit gate: while
/// the node holds the gate, a set waits (not validated, not delivered, not answered), and the
/// node's own change between its check and its delivery cannot slip in.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_set_is_validated_and_delivered_under_the_commit_gate() {
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::{Arc, OnceLock};
    const DOMAIN: u16 = 45;
    // The only shell of this binary started in its own process.
    std::env::set_var("ROS_DOMAIN_ID", DOMAIN.to_string());
    let gate: Arc<OnceLock<feed_ros::CommitGate>> = Arc::default();
    let (held, free) = (Arc::new(AtomicU32::new(0)), Arc::new(AtomicU32::new(0)));
    let (g, h, f) = (Arc::clone(&gate), Arc::clone(&held), Arc::clone(&free));
    let validate = move |_: &feed_params::ParamSet| {
        if let Some(gate) = g.get() {
            let counter = if gate.try_lock().is_err() { &h } else { &f };
            counter.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    };
    let argv = ["prog", "--ros-args", "-r", "__node:=gated"].map(String::from);
    let shell = feed_ros::NodeShell::start(&GATED, argv, validate).unwrap();
    gate.set(shell.param_commit_gate()).unwrap();
    let c = ParamClient::new(DOMAIN, "/gated");
    c.wait_for_services().await;

    let node_side = shell.param_commit_gate();
    let guard = node_side.lock().unwrap();
    let set = c.set("gain", ParameterValue::Double(2.0));
    tokio::pin!(set);
    assert!(tokio::time::timeout(Duration::from_millis(500), &mut set).await.is_err(), "a set answered while the node held the gate");
    assert_eq!(shell.params().f64("gain"), 1.0, "a set delivered while the node held the gate");
    assert_eq!(held.load(Ordering::Relaxed) + free.load(Ordering::Relaxed), 0, "a set validated while the node held the gate");
    drop(guard);
    let r = set.await;
    assert!(r.successful, "{}", r.reason);
    assert_eq!(shell.params().f64("gain"), 2.0);
    assert_eq!((held.load(Ordering::Relaxed), free.load(Ordering::Relaxed)), (1, 0), "validated once, under the gate");
}
