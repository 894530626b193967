//! Helpers for feedctl's DDS tests: run the feedctl binary with a domain and a wall-clock limit,
//! ros2-client peer nodes, and the feed_ros example node.
#![allow(dead_code)]

use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription};
use serde::{de::DeserializeOwned, Serialize};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// No feedctl run in these tests may take longer than this (it is killed, and the test fails).
pub const WALL: Duration = Duration::from_secs(60);

#[derive(Debug)]
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// Waits for `child` up to `limit`, polling; kills it and panics if it is still running.
pub fn wait_with_limit(mut child: Child, limit: Duration, what: &str) -> (std::process::ExitStatus, String, String) {
    use std::io::Read;
    let deadline = Instant::now() + limit;
    // Read pipes on threads so a chatty child cannot block on a full pipe.
    let so = child.stdout.take();
    let se = child.stderr.take();
    let to = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(mut p) = so {
            let _ = p.read_to_string(&mut s);
        }
        s
    });
    let te = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(mut p) = se {
            let _ = p.read_to_string(&mut s);
        }
        s
    });
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    (status, to.join().unwrap(), te.join().unwrap())
}

/// Runs feedctl with ROS_DOMAIN_ID=`domain` (blocking).
pub fn feedctl(domain: u16, args: &[&str]) -> Run {
    let start = Instant::now();
    let child = Command::new(env!("CARGO_BIN_EXE_feedctl"))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start feedctl");
    let (status, stdout, stderr) = wait_with_limit(child, WALL, &format!("feedctl {args:?}"));
    Run { code: status.code().unwrap_or(-1), stdout, stderr, elapsed: start.elapsed() }
}

/// `feedctl` from async code (runs on a blocking thread so the test's DDS peers keep spinning).
pub async fn feedctl_async(domain: u16, args: &[&str]) -> Run {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    tokio::task::spawn_blocking(move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        feedctl(domain, &a)
    })
    .await
    .unwrap()
}

pub fn ok(r: &Run) {
    assert_eq!(r.code, 0, "feedctl failed: {r:?}");
}

/// A ros2-client node in this test process on its own domain, spinning on the tokio runtime.
pub struct Peer {
    pub node: Node,
    pub ctx: Context,
}

impl Peer {
    pub fn new(domain: u16, namespace: &str, name: &str) -> Peer {
        Self::with_options(domain, namespace, name, NodeOptions::new().enable_rosout(false).start_parameter_services(false))
    }

    /// With ros2-client's own parameter services, as a real node has.
    pub fn with_parameter_services(domain: u16, namespace: &str, name: &str) -> Peer {
        Self::with_options(domain, namespace, name, NodeOptions::new().enable_rosout(false))
    }

    fn with_options(domain: u16, namespace: &str, name: &str, options: NodeOptions) -> Peer {
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx.new_node(NodeName::new(namespace, name).unwrap(), options).unwrap();
        tokio::spawn(node.spinner().unwrap().spin());
        Peer { node, ctx }
    }

    fn topic(&mut self, topic: &str, pkg: &str, ty: &str, qos: &QosProfile) -> rustdds::Topic {
        self.node.create_topic(&Name::parse(topic).unwrap(), MessageTypeName::new(pkg, ty), qos).unwrap()
    }

    pub fn subscription<M: DeserializeOwned + 'static>(&mut self, topic: &str, pkg: &str, ty: &str) -> Subscription<M> {
        let qos = feed_ros::qos::reliable();
        let t = self.topic(topic, pkg, ty, &qos);
        self.node.create_subscription(&t, Some(qos)).unwrap()
    }

    pub fn publisher<M: Serialize>(&mut self, topic: &str, pkg: &str, ty: &str, qos: &QosProfile) -> Publisher<M> {
        let t = self.topic(topic, pkg, ty, qos);
        self.node.create_publisher(&t, Some(qos.clone())).unwrap()
    }
}

/// Takes the next message within `limit`.
pub async fn next_message<M: DeserializeOwned + 'static>(sub: &Subscription<M>, limit: Duration) -> M {
    let (m, _) = tokio::time::timeout(limit, sub.async_take()).await.expect("no message within the limit").expect("decodes");
    m
}

/// A child process killed (and reaped) when dropped.
pub struct Proc(pub Child, pub String);
impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// target/<profile>/ of this test binary.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

/// Builds workspace targets with the cargo that runs these tests, into the same target dir and
/// profile (once per target list and test binary).
pub fn cargo_build(args: &[&str]) {
    let dir = profile_dir();
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.arg("build").args(args);
    cmd.arg("--manifest-path").arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml"));
    if dir.file_name().is_some_and(|n| n == "release") {
        cmd.arg("--release");
    }
    if let Some(target) = dir.parent() {
        cmd.env("CARGO_TARGET_DIR", target);
    }
    let out = cmd.output().expect("run cargo build");
    assert!(out.status.success(), "cargo build {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
}

/// feed_ros's shell_demo example node (built on first use).
pub fn shell_demo_exe() -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            cargo_build(&["-p", "feed_ros", "--example", "shell_demo"]);
            let p = profile_dir().join("examples").join("shell_demo");
            assert!(p.exists(), "{} missing after cargo build", p.display());
            p
        })
        .clone()
}

/// Starts a node executable on `domain`; its stdout is returned through [`Proc::1`] on demand.
pub fn start_node(exe: &std::path::Path, domain: u16, args: &[&str]) -> Proc {
    let child = Command::new(exe)
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("start {}: {e}", exe.display()));
    Proc(child, exe.display().to_string())
}

/// Retries `f` until it returns `Some`, or panics after `limit`.
pub async fn eventually<T, F, Fut>(limit: Duration, what: &str, mut f: F) -> T
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let deadline = Instant::now() + limit;
    loop {
        if let Some(v) = f().await {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: not within {limit:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
