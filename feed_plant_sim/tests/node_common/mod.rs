//! Shared by the node_* tests: the feed_plant_sim process (killed when dropped, output captured to
//! files) and a small ros2-client peer on the node's topics.

#![allow(dead_code)]

use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_msgs::builtin_interfaces::Time;
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, Subscription};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub use feed_msgs::rosgraph_msgs::Clock;

/// A scratch directory of this test process.
pub fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feed_plant_sim_{test}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The node process. Killed (and reaped) when dropped.
pub struct PlantProcess {
    child: Option<Child>,
    pub stdout: PathBuf,
    pub stderr: PathBuf,
}

impl PlantProcess {
    /// Starts the real binary on `domain` with `--ros-args` and `params` (`name:=value` each).
    pub fn start(domain: u16, dir: &std::path::Path, params: &[&str]) -> PlantProcess {
        Self::start_with_env(domain, dir, params, &[])
    }

    /// [`PlantProcess::start`] with extra environment variables.
    pub fn start_with_env(domain: u16, dir: &std::path::Path, params: &[&str], env: &[(&str, &str)]) -> PlantProcess {
        let stdout = dir.join("stdout.txt");
        let stderr = dir.join("stderr.txt");
        let mut args = vec!["--ros-args".to_string()];
        for p in params {
            args.push("-p".into());
            args.push(p.to_string());
        }
        let child = Command::new(env!("CARGO_BIN_EXE_feed_plant_sim"))
            .args(&args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .envs(env.iter().copied())
            .stdout(Stdio::from(std::fs::File::create(&stdout).unwrap()))
            .stderr(Stdio::from(std::fs::File::create(&stderr).unwrap()))
            .spawn()
            .unwrap();
        PlantProcess { child: Some(child), stdout, stderr }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().unwrap().id() as i32
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill on our own child's pid.
        assert_eq!(unsafe { libc::kill(self.pid(), sig) }, 0);
    }

    /// Waits for the process to exit by itself, polling; panics with its stderr on timeout.
    pub async fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.as_mut().unwrap().try_wait().unwrap() {
                self.child = None;
                return status;
            }
            assert!(Instant::now() < deadline, "feed_plant_sim did not exit within {timeout:?}; stderr:\n{}", self.stderr_text());
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }
    pub fn stdout_text(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    /// Waits until stderr contains `needle`.
    pub async fn wait_log(&self, needle: &str, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while !self.stderr_text().contains(needle) {
            assert!(Instant::now() < deadline, "no '{needle}' in the log within {timeout:?}:\n{}", self.stderr_text());
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}

impl Drop for PlantProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// rclpy's default QoS: reliable, keep-last 10, volatile.
pub fn rclpy_default() -> ros2_client::QosProfile {
    feed_ros::qos::reliable()
}

/// A controller-side peer: subscribes joint_states and /clock, publishes commands.
pub struct Peer {
    pub node: Node,
    pub joint_states: Subscription<JointState>,
    pub clock: Subscription<Clock>,
    pub command: Publisher<DriveCommand>,
}

impl Peer {
    pub fn new(domain: u16) -> Peer {
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(NodeName::new("/", "test_controller").unwrap(), NodeOptions::new().enable_rosout(false))
            .unwrap();
        tokio::spawn(node.spinner().unwrap().spin());
        let qos = rclpy_default();
        let js = node
            .create_topic(&Name::new("/feed", "joint_states").unwrap(), MessageTypeName::new("sensor_msgs", "JointState"), &qos)
            .unwrap();
        let joint_states = node.create_subscription(&js, Some(qos.clone())).unwrap();
        let ck = node
            .create_topic(&Name::new("/", "clock").unwrap(), MessageTypeName::new("rosgraph_msgs", "Clock"), &qos)
            .unwrap();
        // Reliable keep-last 100: every /clock value the node sends in a short run reaches the test.
        let clock_qos = feed_ros::qos::reliable_depth(100);
        let clock = node.create_subscription(&ck, Some(clock_qos)).unwrap();
        let cmd = node
            .create_topic(&Name::new("/feed", "command").unwrap(), MessageTypeName::new("feed_msgs", "DriveCommand"), &qos)
            .unwrap();
        let command = node.create_publisher(&cmd, Some(qos)).unwrap();
        Peer { node, joint_states, clock, command }
    }

    pub fn send(&self, stamp: Time, voltage: f64) {
        self.send_planned(stamp, voltage, &[]);
    }

    /// A command with its plan for the next period (`planned`: none or one value).
    pub fn send_planned(&self, stamp: Time, voltage: f64, planned: &[f64]) {
        let header = Header { stamp, frame_id: String::new() };
        self.command.publish(DriveCommand { header, voltage, planned_voltage: planned.to_vec() }).unwrap();
    }
}

/// The stats file the node wrote, parsed.
pub fn read_stats(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}: {text}", path.display()))
}
