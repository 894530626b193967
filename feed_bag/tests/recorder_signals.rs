//! The feed_recorder binary against a ros2-client publisher in this process: every message a
//! reliable publisher sent at 1 kHz is in the bag after SIGINT; after SIGKILL at most the last
//! chunk is lost and `feed_bag repair` makes the bag whole; SIGTERM with the default output
//! directory. Each test has its own ROS_DOMAIN_ID (80-82).
//!
//! FEED_RECORDER_TEST_SECONDS (default 5) sets how long the SIGINT test publishes; the issue's
//! acceptance run is `FEED_RECORDER_TEST_SECONDS=60`.
use feed_bag::BagReader;
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_msgs::RosMessage;
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const JS: &str = "/feed/joint_states";
const CMD: &str = "/feed/command";
const CS: &str = "/feed/controller_state";
const THREE: &str = "feed/joint_states,feed/command,feed/controller_state";

fn fresh_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("recorder-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos() as u64
}

/// The recorder process: stdout lines on a channel, stderr in a file (shown on failure);
/// killed when dropped.
struct Recorder {
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: PathBuf,
}

impl Recorder {
    fn start(domain: u16, cwd: &Path, params: &[String]) -> Recorder {
        let stderr = cwd.join("recorder.stderr");
        let mut args = vec!["--ros-args".to_string()];
        for p in params {
            args.push("-p".into());
            args.push(p.clone());
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_feed_recorder"))
            .args(&args)
            .current_dir(cwd)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap();
        let out = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Recorder { child, lines, stderr }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// The first stdout line starting with `prefix`, within `timeout`.
    fn wait_line(&self, prefix: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(e) => panic!("no line '{prefix}…' from feed_recorder within {timeout:?} ({e}); stderr:\n{}", self.stderr()),
            }
        }
    }

    fn signal(&self, sig: libc::c_int) {
        assert_eq!(unsafe { libc::kill(self.child.id() as libc::pid_t, sig) }, 0, "kill({sig})");
    }

    fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(Instant::now() < deadline, "feed_recorder did not exit within {timeout:?}; stderr:\n{}", self.stderr());
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A reliable publisher of the three loop topics, as the plant and controller publish them.
struct TestPublisher {
    node: Node,
    js: Publisher<JointState>,
    cmd: Publisher<DriveCommand>,
    cs: Publisher<ControllerState>,
    _ctx: Context,
}

/// The k-th message of each topic: k is in a field of each, and in the header stamp.
fn stamp(k: u64) -> Header {
    Header { stamp: Time::from_nanos(1_000_000_000 + k as i64 * 1_000_000), frame_id: "feed".into() }
}
fn joint_state(k: u64) -> JointState {
    JointState { header: stamp(k), name: vec!["feed_joint".into()], position: vec![k as f64 * 1e-6], ..Default::default() }
}
fn command(k: u64) -> DriveCommand {
    DriveCommand { header: stamp(k), voltage: k as f64 * 1e-3 }
}
fn controller_state(k: u64) -> ControllerState {
    ControllerState { header: stamp(k), controller: "mrac".into(), cycle: k, position: k as f64 * 1e-6, ..Default::default() }
}

impl TestPublisher {
    fn new(domain: u16) -> TestPublisher {
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(NodeName::new("/", "recorder_test_pub").unwrap(), NodeOptions::new().enable_rosout(false))
            .unwrap();
        let spinner = node.spinner().unwrap();
        tokio::spawn(async move {
            let _ = spinner.spin().await;
        });
        // Deep history on the publisher side too, so nothing is dropped before it is acked.
        let qos = feed_ros::qos::reliable_depth(1000);
        let make = |name: &str, ty: &str| {
            let (pkg, t) = ty.split_once("/msg/").unwrap();
            node.create_topic(&Name::parse(name).unwrap(), MessageTypeName::new(pkg, t), &qos).unwrap()
        };
        let (tjs, tcmd, tcs) =
            (make(JS, JointState::TYPE_NAME), make(CMD, DriveCommand::TYPE_NAME), make(CS, ControllerState::TYPE_NAME));
        let js = node.create_publisher(&tjs, Some(qos.clone())).unwrap();
        let cmd = node.create_publisher(&tcmd, Some(qos.clone())).unwrap();
        let cs = node.create_publisher(&tcs, Some(qos.clone())).unwrap();
        TestPublisher { node, js, cmd, cs, _ctx: ctx }
    }

    /// Waits until the recorder's subscriptions matched all three publishers.
    async fn wait_matched(&self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        loop {
            let counts = [
                self.js.get_subscription_count(&self.node),
                self.cmd.get_subscription_count(&self.node),
                self.cs.get_subscription_count(&self.node),
            ];
            if counts.iter().all(|c| *c >= 1) {
                return;
            }
            assert!(Instant::now() < deadline, "recorder subscriptions not matched within {timeout:?}: {counts:?}");
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    /// Publishes message k on every topic; returns how many publishes succeeded.
    fn publish(&self, k: u64) -> [u64; 3] {
        [
            self.js.publish(joint_state(k)).is_ok() as u64,
            self.cmd.publish(command(k)).is_ok() as u64,
            self.cs.publish(controller_state(k)).is_ok() as u64,
        ]
    }
}

/// Publishes messages 0..n on each topic at 1 kHz; `after(k)` runs after message k and stops
/// the loop when it returns false. Returns the successful publishes per topic.
async fn publish_at_1khz(p: &TestPublisher, n: u64, mut after: impl FnMut(u64) -> bool) -> [u64; 3] {
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    let mut ok = [0u64; 3];
    for k in 0..n {
        tick.tick().await;
        let r = p.publish(k);
        for i in 0..3 {
            ok[i] += r[i];
        }
        if !after(k) {
            break;
        }
    }
    ok
}

/// Per topic: the k of every message, in bag order.
fn keys(r: &BagReader) -> BTreeMap<String, Vec<u64>> {
    let mut out: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for m in r.messages().unwrap() {
        let m = m.unwrap();
        let k = match &*m.topic {
            JS => (m.decode::<JointState>().unwrap().position[0] * 1e6).round() as u64,
            CMD => (m.decode::<DriveCommand>().unwrap().voltage * 1e3).round() as u64,
            CS => {
                let s = m.decode::<ControllerState>().unwrap();
                assert_eq!(s.controller, "mrac");
                assert_eq!(s.header, stamp(s.cycle), "header stamps are recorded untouched");
                s.cycle
            }
            _ => continue,
        };
        out.entry(m.topic.to_string()).or_default().push(k);
    }
    out
}

fn count(r: &BagReader, topic: &str) -> u64 {
    r.topics().iter().find(|t| t.name == topic).map_or(0, |t| t.message_count)
}

/// Waits until the bag on disk (torn, still being written) shows `want` messages per topic.
async fn wait_on_disk(dir: &Path, want: [u64; 3], timeout: Duration) {
    let deadline = Instant::now() + timeout;
    let mut have = [0; 3];
    while Instant::now() < deadline {
        if let Ok(r) = BagReader::open(dir) {
            have = [count(&r, JS), count(&r, CMD), count(&r, CS)];
            if have == want {
                return;
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("bag {} holds {have:?} messages, not {want:?}, after {timeout:?}", dir.display());
}

fn test_seconds() -> u64 {
    match std::env::var("FEED_RECORDER_TEST_SECONDS") {
        Ok(s) => s.parse().unwrap_or_else(|_| panic!("FEED_RECORDER_TEST_SECONDS='{s}' is not a whole number of seconds")),
        Err(_) => 5,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigint_keeps_every_message_published_at_1khz() {
    let work = fresh_dir("sigint");
    let bag = work.join("bag");
    let mut rec = Recorder::start(80, &work, &[format!("output:={}", bag.display())]);
    rec.wait_line("recording ", Duration::from_secs(20));
    let p = TestPublisher::new(80);
    p.wait_matched(Duration::from_secs(20)).await;

    let n = 1000 * test_seconds();
    let t0 = now_ns();
    let started = Instant::now();
    let published = publish_at_1khz(&p, n, |_| true).await;
    let elapsed = started.elapsed().as_secs_f64();
    let t1 = now_ns();
    assert!(published.iter().all(|c| *c >= n * 99 / 100), "publishes failed: {published:?} of {n}");
    // Nothing else to wait for than the recorder itself: its quiet-topic flush puts the last
    // chunk on disk without further messages.
    wait_on_disk(&bag, published, Duration::from_secs(30)).await;
    rec.signal(libc::SIGINT);
    let status = rec.wait_exit(Duration::from_secs(20));
    assert!(status.success(), "exit {status:?}; stderr:\n{}", rec.stderr());
    let saved = rec.wait_line("saved ", Duration::from_secs(5));
    assert!(saved.contains(&bag.display().to_string()), "{saved}");

    let r = BagReader::open(&bag).unwrap();
    assert!(!r.needs_repair(), "a finished bag has its summaries");
    let meta = r.metadata().expect("metadata.yaml");
    let names: Vec<&str> = r.topics().iter().map(|t| t.name.as_str()).collect();
    for (t, ty) in [
        (JS, "sensor_msgs/msg/JointState"),
        (CMD, "feed_msgs/msg/DriveCommand"),
        (CS, "feed_msgs/msg/ControllerState"),
        ("/feed/reference_profile", "feed_msgs/msg/ReferenceProfile"),
        ("/feed/setpoint", "std_msgs/msg/Float64"),
        ("/clock", "rosgraph_msgs/msg/Clock"),
        ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
        ("/rosout", "rcl_interfaces/msg/Log"),
    ] {
        let topic = r.topics().iter().find(|x| x.name == t).unwrap_or_else(|| panic!("{t} not in {names:?}"));
        assert_eq!(topic.type_name, ty);
        assert!(topic.type_hash.starts_with("RIHS01_"), "{t}: {}", topic.type_hash);
    }
    for (i, t) in [JS, CMD, CS].into_iter().enumerate() {
        assert_eq!(count(&r, t), published[i], "{t}: recorded vs published");
        let m = meta.topics.iter().find(|x| x.name == t).unwrap();
        assert_eq!(m.message_count, published[i], "{t}: metadata.yaml count");
    }
    let keys = keys(&r);
    for (i, t) in [JS, CMD, CS].into_iter().enumerate() {
        let mut ks = keys[t].clone();
        ks.sort_unstable();
        ks.dedup();
        assert_eq!(ks.len() as u64, published[i], "{t}: duplicates or gaps");
    }
    // Log time is the receive time on the system clock.
    for m in r.messages().unwrap() {
        let m = m.unwrap();
        if [JS, CMD, CS].contains(&&*m.topic) {
            assert!(m.log_time_ns >= t0 && m.log_time_ns <= t1 + 1_000_000_000, "{}: log time {}", m.topic, m.log_time_ns);
        }
    }
    eprintln!(
        "published {published:?} in {elapsed:.2} s ({:.0} Hz per topic); recorded all; bag {} messages",
        n as f64 / elapsed,
        r.message_count()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_loses_at_most_the_last_chunk_and_repair_restores_the_rest() {
    let work = fresh_dir("sigkill");
    let bag = work.join("bag");
    let chunk_s = 0.25;
    let mut rec = Recorder::start(
        81,
        &work,
        &[format!("output:={}", bag.display()), format!("topics:={THREE}"), format!("chunk_max_duration_s:={chunk_s}")],
    );
    rec.wait_line("recording ", Duration::from_secs(20));
    let p = TestPublisher::new(81);
    p.wait_matched(Duration::from_secs(20)).await;

    // Kill it while the topics stream, after 2 s.
    let kill_at = 2000;
    let pid = rec.child.id() as libc::pid_t;
    let published = publish_at_1khz(&p, 10_000, |k| {
        if k + 1 == kill_at {
            assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0);
            return false;
        }
        true
    })
    .await;
    let status = rec.wait_exit(Duration::from_secs(10));
    assert!(!status.success());

    let torn = BagReader::open(&bag).unwrap();
    assert!(torn.needs_repair(), "a killed recorder leaves a file without summary");
    let readable = keys(&torn);
    // Allowed loss: one chunk plus scheduling slack, at 1 kHz.
    let max_lost = (1000.0 * (chunk_s + 0.35)) as u64;
    for (i, t) in [JS, CMD, CS].into_iter().enumerate() {
        let ks = readable.get(t).cloned().unwrap_or_default();
        let got = ks.len() as u64;
        assert!(got <= published[i] && published[i] - got <= max_lost, "{t}: {got} readable of {} published", published[i]);
        assert_eq!(ks, (0..got).collect::<Vec<_>>(), "{t}: the readable part is the first {got} messages, in order");
        eprintln!("{t}: killed after {} published, {got} readable before repair", published[i]);
    }

    let out = Command::new(env!("CARGO_BIN_EXE_feed_bag")).arg("repair").arg(&bag).output().unwrap();
    assert!(out.status.success(), "feed_bag repair: {}", String::from_utf8_lossy(&out.stderr));
    let fixed = BagReader::open(&bag).unwrap();
    assert!(!fixed.needs_repair());
    let meta = fixed.metadata().expect("repair writes metadata.yaml");
    assert_eq!(keys(&fixed), readable, "repair keeps every readable message");
    for t in [JS, CMD, CS] {
        assert_eq!(meta.topics.iter().find(|x| x.name == t).unwrap().message_count, readable[t].len() as u64);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_finishes_a_bag_under_bags_in_the_current_directory() {
    let work = fresh_dir("sigterm");
    let mut rec = Recorder::start(82, &work, &[]);
    let line = rec.wait_line("recording ", Duration::from_secs(20));
    rec.signal(libc::SIGTERM);
    let status = rec.wait_exit(Duration::from_secs(20));
    assert!(status.success(), "exit {status:?}; stderr:\n{}", rec.stderr());
    rec.wait_line("saved ", Duration::from_secs(5));

    let bags: Vec<PathBuf> = std::fs::read_dir(work.join("bags")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(bags.len(), 1, "{bags:?}");
    let name = bags[0].file_name().unwrap().to_str().unwrap().to_string();
    let stamp = name.strip_prefix("feed_").unwrap_or_else(|| panic!("{name}"));
    assert!(stamp.len() == 15 && stamp.as_bytes()[8] == b'_', "{name}: not feed_YYYYMMDD_HHMMSS");
    assert!(line.contains(&format!("bags/{name}")), "{line}");
    let r = BagReader::open(&bags[0]).unwrap();
    assert!(!r.needs_repair());
    assert!(r.metadata().is_some());
    assert_eq!(r.topics().len(), 8, "the default topic set");
}
