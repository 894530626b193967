//! Shared by the node_*.rs tests: starts the real `feed_controller` binary on its own
//! ROS_DOMAIN_ID and plays the plant from a ros2-client node in the test, in lockstep.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::{Float64, Header};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Client, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    ServiceMapping, ServiceTypeName, Subscription,
};

/// The paper's params file, the base of every feed_sim run.
pub fn paper_yaml() -> String {
    format!("{}/../launch_scripts/params/paper.yaml", env!("CARGO_MANIFEST_DIR"))
}

/// The paper's sine as reference.* parameters.
pub const PAPER_SINE_ARGS: [&str; 6] = [
    "-p", "reference.waveform:=sine", "-p", "reference.amplitude:=0.05", "-p", "reference.frequency:=2.0",
];

/// The controller process; killed when dropped. Its stderr goes to a file for failing tests.
pub struct ControllerProcess {
    pub child: Child,
    pub log: PathBuf,
}

impl ControllerProcess {
    pub fn start(domain: u16, ros_args: &[&str]) -> ControllerProcess {
        let log = std::env::temp_dir().join(format!("feed_controller_node_test_{domain}_{}.log", std::process::id()));
        let file = std::fs::File::create(&log).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_feed_controller"))
            .arg("--ros-args")
            .args(ros_args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::from(file))
            .spawn()
            .unwrap();
        ControllerProcess { child, log }
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits (polling, at most 10 s) until the log contains `text`.
    pub async fn log_contains(&self, text: &str) {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
        while !self.log_text().contains(text) {
            assert!(tokio::time::Instant::now() < deadline, "no {text:?} in the log within 10 s:\n{}", self.log_text());
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    pub fn signal(&self, sig: libc::c_int) {
        let rc = unsafe { libc::kill(self.child.id() as libc::pid_t, sig) };
        assert_eq!(rc, 0, "kill");
    }

    /// Waits for the process to exit, polling (no fixed sleep decides the outcome).
    pub async fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(Instant::now() < deadline, "controller did not exit within {timeout:?}:\n{}", self.log_text());
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}

impl Drop for ControllerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// How long one answer may take before the sample is re-sent (as the lockstep plant does).
pub const RESEND_AFTER: Duration = Duration::from_millis(200);
/// How long the test waits for anything before failing.
pub const PATIENCE: Duration = Duration::from_secs(20);

/// The test's side: plant publisher, command/state subscriptions, reference publishers and a
/// parameter client, on one ros2-client node.
pub struct Peer {
    pub node: Node,
    pub joints: Publisher<JointState>,
    pub reference: Publisher<ReferenceProfile>,
    pub setpoint: Publisher<Float64>,
    pub command: Subscription<DriveCommand>,
    pub state: Subscription<ControllerState>,
    set: Client<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    get: Client<rcl::GetParametersRequest, rcl::GetParametersResponse>,
}

impl Peer {
    pub fn new(domain: u16) -> Peer {
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx.new_node(NodeName::new("/", "feed_test_plant").unwrap(), NodeOptions::new()).unwrap();
        tokio::spawn(node.spinner().unwrap().spin());
        let q = feed_ros::qos::reliable();
        let topic = |name: &str, pkg: &str, ty: &str| {
            node.create_topic(&Name::parse(name).unwrap(), MessageTypeName::new(pkg, ty), &q).unwrap()
        };
        let (tj, tr, ts) = (
            topic("/feed/joint_states", "sensor_msgs", "JointState"),
            topic("/feed/reference_profile", "feed_msgs", "ReferenceProfile"),
            topic("/feed/setpoint", "std_msgs", "Float64"),
        );
        let (tc, tst) = (topic("/feed/command", "feed_msgs", "DriveCommand"), topic("/feed/controller_state", "feed_msgs", "ControllerState"));
        let joints = node.create_publisher(&tj, Some(q.clone())).unwrap();
        let reference = node.create_publisher(&tr, Some(q.clone())).unwrap();
        let setpoint = node.create_publisher(&ts, Some(q.clone())).unwrap();
        // Deep queues: the test reads commands and states at its own pace.
        let deep = feed_ros::qos::reliable_depth(100_000);
        let command = node.create_subscription(&tc, Some(deep.clone())).unwrap();
        let state = node.create_subscription(&tst, Some(deep)).unwrap();
        let target = "/feed_controller";
        let set = node
            .create_client(
                ServiceMapping::Enhanced,
                &Name::new(target, "set_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                q.clone(),
                q.clone(),
            )
            .unwrap();
        let get = node
            .create_client(
                ServiceMapping::Enhanced,
                &Name::new(target, "get_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
                q.clone(),
                q.clone(),
            )
            .unwrap();
        Peer { node, joints, reference, setpoint, command, state, set, get }
    }

    /// Waits until the controller's topics and parameter services are matched.
    pub async fn wait_for_controller(&self) {
        let node = &self.node;
        // ros2-client's waits can miss a match event (its event channel is bounded): each retry
        // re-reads the current match state.
        let deadline = Instant::now() + PATIENCE;
        loop {
            let all = async {
                self.joints.wait_for_subscription(node).await;
                self.reference.wait_for_subscription(node).await;
                self.setpoint.wait_for_subscription(node).await;
                self.command.wait_for_publisher(node).await;
                self.state.wait_for_publisher(node).await;
                self.set.wait_for_service(node).await;
                self.get.wait_for_service(node).await;
            };
            if tokio::time::timeout(Duration::from_millis(250), all).await.is_ok() {
                return;
            }
            assert!(Instant::now() < deadline, "controller did not appear on DDS within {PATIENCE:?}");
        }
    }

    pub fn publish_sample(&self, stamp: Time, position_m: f64) {
        let msg = JointState {
            header: Header { stamp, frame_id: String::new() },
            name: vec!["feed_joint".into()],
            position: vec![position_m],
            velocity: vec![],
            effort: vec![],
        };
        self.joints.publish(msg).unwrap();
    }

    /// Publishes the sample and waits for the command with its stamp, re-sending the same sample
    /// every [`RESEND_AFTER`] (the lockstep plant's behaviour; also covers discovery races).
    pub async fn exchange(&self, stamp: Time, position_m: f64) -> DriveCommand {
        let deadline = Instant::now() + PATIENCE;
        loop {
            self.publish_sample(stamp, position_m);
            let resend = Instant::now() + RESEND_AFTER;
            while Instant::now() < resend {
                match tokio::time::timeout_at(resend.into(), self.command.async_take()).await {
                    Ok(Ok((cmd, _))) if cmd.header.stamp == stamp => return cmd,
                    Ok(Ok(_)) => {}
                    Ok(Err(e)) => panic!("feed/command: {e}"),
                    Err(_) => break,
                }
            }
            assert!(Instant::now() < deadline, "no command for stamp {stamp:?} within {PATIENCE:?}");
        }
    }

    /// The next controller state satisfying `pred`, skipping others.
    pub async fn state_where(&self, what: &str, pred: impl Fn(&ControllerState) -> bool) -> ControllerState {
        let f = async {
            loop {
                let (s, _) = self.state.async_take().await.expect("feed/controller_state");
                if pred(&s) {
                    return s;
                }
            }
        };
        tokio::time::timeout(PATIENCE, f).await.unwrap_or_else(|_| panic!("no controller state with {what}"))
    }

    /// The next command satisfying `pred`.
    pub async fn command_where(&self, what: &str, pred: impl Fn(&DriveCommand) -> bool) -> DriveCommand {
        let f = async {
            loop {
                let (c, _) = self.command.async_take().await.expect("feed/command");
                if pred(&c) {
                    return c;
                }
            }
        };
        tokio::time::timeout(PATIENCE, f).await.unwrap_or_else(|_| panic!("no command with {what}"))
    }

    /// A command received so far satisfying `pred`, without waiting.
    pub fn command_where_now(&self, pred: impl Fn(&DriveCommand) -> bool) -> Option<DriveCommand> {
        std::iter::from_fn(|| self.command.take().ok().flatten()).map(|(c, _)| c).find(|c| pred(c))
    }

    /// Drops every command and state received so far.
    pub fn drain(&self) {
        while let Ok(Some(_)) = self.command.take() {}
        while let Ok(Some(_)) = self.state.take() {}
    }

    pub async fn set_param(&self, name: &str, value: ParameterValue) -> raw::SetParametersResult {
        let req = rcl::SetParametersRequest { parameter: vec![raw::Parameter { name: name.into(), value: value.into() }] };
        let r = tokio::time::timeout(PATIENCE, self.set.async_call_service(req)).await.expect("set_parameters: no answer");
        r.unwrap().results.remove(0)
    }

    pub async fn get_param(&self, name: &str) -> ParameterValue {
        let req = rcl::GetParametersRequest { names: vec![name.into()] };
        let r = tokio::time::timeout(PATIENCE, self.get.async_call_service(req)).await.expect("get_parameters: no answer");
        r.unwrap().values[0].clone().into()
    }
}

/// Stamp of step `k` at `period_ns`, as feed_sim computes it.
pub fn stamp(k: u64, period_ns: i64) -> Time {
    Time::from_nanos(k as i64 * period_ns)
}

/// A linear lockstep plant for the tests that only need a plausible loop.
pub fn paper_plant() -> feed_plant_sim::Plant {
    let mut p = feed_params::ParamSet::defaults(&feed_plant_sim::PARAMS);
    for (name, text) in [("friction.coulomb", 0.0), ("friction.stribeck", 0.0)] {
        p.set(name, &feed_params::Value::Double(text)).unwrap();
    }
    feed_plant_sim::Plant::new(&feed_plant_sim::PlantConfig::from_params(&p).unwrap()).unwrap()
}

/// `n` lockstep cycles from stamp `k0` on (1 ms apart, shifted by `offset_ns`); the peak |command|.
pub async fn drive_from(peer: &Peer, plant: &mut feed_plant_sim::Plant, k0: u64, n: u64, offset_ns: i64) -> f64 {
    let mut peak = 0.0f64;
    for k in k0..k0 + n {
        let u = peer.exchange(Time::from_nanos(k as i64 * 1_000_000 + offset_ns), plant.measured_position_m()).await.voltage;
        plant.step(u);
        peak = peak.max(u.abs());
    }
    peak
}
