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
    DriveCommand { header: stamp(k), voltage: k as f64 * 1e-3, ..Default::default() }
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
    keys_and_log_times(r).into_iter().map(|(t, v)| (t, v.into_iter().map(|(k, _)| k).collect())).collect()
}

/// Per topic: (k, log time = DDS receive time [ns]) of every message, in bag order.
fn keys_and_log_times(r: &BagReader) -> BTreeMap<String, Vec<(u64, u64)>> {
    let mut out: BTreeMap<String, Vec<(u64, u64)>> = BTreeMap::new();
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
        out.entry(m.topic.to_string()).or_default().push((k, m.log_time_ns));
    }
    out
}

fn count(r: &BagReader, topic: &str) -> u64 {
    r.topics().iter().find(|t| t.name == topic).map_or(0, |t| t.message_count)
}

/// Waits until the bag on disk (torn, still being written) shows `want[i]` messages on `topics[i]`.
async fn wait_on_disk_for<const N: usize>(dir: &Path, topics: [&str; N], want: [u64; N], timeout: Duration) {
    if let Err(have) = on_disk_within(dir, topics, want, timeout).await {
        panic!("bag {} holds {have:?} messages on {topics:?}, not {want:?}, after {timeout:?}", dir.display());
    }
}

/// Polls the bag on disk until it shows `want` messages on `topics`; after `timeout`, what it held.
async fn on_disk_within<const N: usize>(dir: &Path, topics: [&str; N], want: [u64; N], timeout: Duration) -> Result<(), [u64; N]> {
    let deadline = Instant::now() + timeout;
    let mut have = [0; N];
    while Instant::now() < deadline {
        if let Ok(r) = BagReader::open(dir) {
            have = topics.map(|t| count(&r, t));
            if have == want {
                return Ok(());
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    Err(have)
}

/// Waits until the bag on disk shows `want` messages on the loop's three topics.
async fn wait_on_disk(dir: &Path, want: [u64; 3], timeout: Duration) {
    wait_on_disk_for(dir, [JS, CMD, CS], want, timeout).await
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

/// A recorder whose process stands still for a moment (starved on a loaded machine, a debugger,
/// SIGSTOP) misses datagrams; its reliable readers get them repaired, withhold what came after
/// the gap meanwhile, and then hand it all over at once. With the readers' keep-last depth at
/// 1,000 that burst overflowed it and the oldest were dropped before the next take: stopped
/// 3.5 s here (past what its socket buffer holds at 3 × 1 kHz), 190–346 messages per topic were
/// lost (and 343 controller_states in a fresh-clone CI run of test_departing_readers, its
/// recorder starved ~0.2 s at 3 kHz); none at 8,192 (`SUBSCRIPTION_DEPTH`).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recorder_stopped_for_a_moment_keeps_every_message() {
    let work = fresh_dir("sigstop");
    let bag = work.join("bag");
    let mut rec = Recorder::start(99, &work, &[format!("output:={}", bag.display()), format!("topics:={THREE}")]);
    rec.wait_line("recording ", Duration::from_secs(20));
    let p = TestPublisher::new(99);
    p.wait_matched(Duration::from_secs(20)).await;

    let pid = rec.child.id() as libc::pid_t;
    let (stop_at, continue_at, n) = (1000, 4500, 7000);
    let published = publish_at_1khz(&p, n, |k| {
        let sig = match k + 1 {
            n if n == stop_at => libc::SIGSTOP,
            n if n == continue_at => libc::SIGCONT,
            _ => return true,
        };
        assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
        true
    })
    .await;
    assert!(published.iter().all(|c| *c == n), "publishes failed: {published:?} of {n}");
    if on_disk_within(&bag, [JS, CMD, CS], published, Duration::from_secs(30)).await.is_err() {
        // Seen once in a full suite run (952 per topic, the messages before the stop, and
        // nothing after in 30 s), never alone: say what the recorder was doing.
        let state = |pid: libc::pid_t| {
            let threads = std::fs::read_dir(format!("/proc/{pid}/task")).map(|d| d.count()).unwrap_or(0);
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
            let wchans: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/task"))
                .into_iter()
                .flatten()
                .flatten()
                .map(|t| {
                    let comm = std::fs::read_to_string(t.path().join("comm")).unwrap_or_default();
                    let wchan = std::fs::read_to_string(t.path().join("wchan")).unwrap_or_default();
                    format!("{}:{}", comm.trim(), wchan.trim())
                })
                .collect();
            format!("{threads} threads, stat {stat}, {wchans:?}")
        };
        let before = state(pid);
        rec.signal(libc::SIGINT);
        let exited = (0..1000).find_map(|_| {
            std::thread::sleep(Duration::from_millis(10));
            rec.child.try_wait().unwrap()
        });
        let counts = BagReader::open(&bag).map(|r| [JS, CMD, CS].map(|t| count(&r, t)));
        panic!(
            "after 30 s the bag holds fewer than {published:?}; the recorder then: {before}; after SIGINT: exit {exited:?}, bag {counts:?}; stderr:\n{}",
            rec.stderr()
        );
    }
    rec.signal(libc::SIGINT);
    let status = rec.wait_exit(Duration::from_secs(20));
    assert!(status.success(), "exit {status:?}; stderr:\n{}", rec.stderr());
    let keys = keys(&BagReader::open(&bag).unwrap());
    for t in [JS, CMD, CS] {
        let mut ks = keys[t].clone();
        ks.sort_unstable();
        ks.dedup();
        assert_eq!(ks, (0..n).collect::<Vec<_>>(), "{t}: every message once");
    }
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
    let mut published_ns = Vec::new();
    let mut kill_ns = 0;
    let published = publish_at_1khz(&p, 10_000, |k| {
        published_ns.push(now_ns());
        if k + 1 == kill_at {
            kill_ns = now_ns();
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
    let log_times = keys_and_log_times(&torn);
    // The claim: what the recorder received more than chunk_max_duration_s before the kill is in
    // the bag. A lost message was received no earlier than it was published plus the transit time
    // DDS took for the messages just before it (their log time is their receive time), so the
    // first lost one must have been published within chunk_s + that transit of the kill.
    let chunk_ns = (chunk_s * 1e9) as u64;
    for (i, t) in [JS, CMD, CS].into_iter().enumerate() {
        let ks = readable.get(t).cloned().unwrap_or_default();
        let got = ks.len() as u64;
        assert!(got <= published[i], "{t}: {got} readable of {} published", published[i]);
        assert_eq!(ks, (0..got).collect::<Vec<_>>(), "{t}: the readable part is the first {got} messages, in order");
        let recent = log_times.get(t).map_or(&[][..], |v| &v[v.len().saturating_sub(100)..]);
        let transit_ns = recent.iter().map(|&(k, log)| log.saturating_sub(published_ns[k as usize])).max().unwrap_or(0);
        let lost_for_ns = published_ns.get(got as usize).map_or(0, |first_lost| kill_ns.saturating_sub(*first_lost));
        assert!(
            lost_for_ns <= chunk_ns + transit_ns,
            "{t}: messages from {:.0} ms before the kill on are lost (chunk {:.0} ms, DDS transit up to {:.1} ms)",
            lost_for_ns as f64 * 1e-6,
            chunk_s * 1e3,
            transit_ns as f64 * 1e-6
        );
        eprintln!(
            "{t}: killed after {} published, {got} readable before repair: the last {:.0} ms lost (chunk {:.0} ms, transit {:.1} ms)",
            published[i],
            lost_for_ns as f64 * 1e-6,
            chunk_s * 1e3,
            transit_ns as f64 * 1e-6
        );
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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn samples_of_either_byte_order_are_recorded_with_their_own_header() {
    use byteorder::BigEndian;
    let work = fresh_dir("byte_order");
    let bag = work.join("bag");
    let mut rec = Recorder::start(83, &work, &[format!("output:={}", bag.display()), "topics:=feed/command".into()]);
    rec.wait_line("recording ", Duration::from_secs(20));
    let ctx = Context::with_options(ContextOptions::new().domain_id(83)).unwrap();
    let qos = feed_ros::qos::reliable_depth(100);
    let mut node = ctx.new_node(NodeName::new("/", "byte_order_pub").unwrap(), NodeOptions::new().enable_rosout(false)).unwrap();
    let spinner = node.spinner().unwrap();
    tokio::spawn(async move {
        let _ = spinner.spin().await;
    });
    let topic = node.create_topic(&Name::parse(CMD).unwrap(), MessageTypeName::new("feed_msgs", "DriveCommand"), &qos).unwrap();
    // ros2-client's Publisher writes little-endian; a writer straight on RustDDS writes big-endian.
    let dds_qos: rustdds::QosPolicies = (&qos).into();
    let big = ctx
        .domain_participant()
        .create_publisher(&dds_qos)
        .unwrap()
        .create_datawriter_no_key::<DriveCommand, rustdds::CDRSerializerAdapter<DriveCommand, BigEndian>>(&topic, Some(dds_qos))
        .unwrap();
    let little = node.create_publisher::<DriveCommand>(&topic, Some(qos.clone())).unwrap();
    // Both writers belong to one participant: once the recorder's reader is matched to one, it
    // was discovered for both.
    let deadline = Instant::now() + Duration::from_secs(20);
    while little.get_subscription_count(&node) == 0 {
        assert!(Instant::now() < deadline, "the recorder's reader was not matched");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    const N: u64 = 20;
    for k in 0..N {
        big.write(command(2 * k), None).unwrap();
        little.publish(command(2 * k + 1)).unwrap();
    }
    assert_eq!(big.wait_for_acknowledgments(Duration::from_secs(10)).ok(), Some(true), "big-endian samples not acknowledged");
    wait_on_disk_for(&bag, [CMD], [2 * N], Duration::from_secs(30)).await;
    rec.signal(libc::SIGINT);
    let status = rec.wait_exit(Duration::from_secs(20));
    assert!(status.success(), "exit {status:?}; stderr:\n{}", rec.stderr());

    let r = BagReader::open(&bag).unwrap();
    let mut seen = [0u64; 2];
    for m in r.messages().unwrap() {
        let m = m.unwrap();
        let c = m.decode::<DriveCommand>().unwrap();
        let k = (c.voltage * 1e3).round() as u64;
        assert_eq!(c, command(k), "decoded as sent");
        // Even k went out big-endian (representation identifier CDR_BE = 00 00), odd k little.
        let want: [u8; 4] = if k % 2 == 0 { [0, 0, 0, 0] } else { [0, 1, 0, 0] };
        assert_eq!(&m.data[..4], &want, "k = {k}: encapsulation header");
        assert_eq!(&m.data[4..], &cdr_payload(&c, k % 2 == 0)[..], "k = {k}: payload bytes as sent");
        seen[(k % 2) as usize] += 1;
    }
    assert_eq!(seen, [N, N], "big-endian, little-endian samples recorded");
}

/// The payload bytes RustDDS's CDR serializer writes for `c` in one byte order.
fn cdr_payload(c: &DriveCommand, big_endian: bool) -> Vec<u8> {
    if big_endian {
        cdr_encoding::to_vec::<_, byteorder::BigEndian>(c).unwrap()
    } else {
        cdr_encoding::to_vec::<_, byteorder::LittleEndian>(c).unwrap()
    }
}

/// A small tmpfs mounted for one test, unmounted and removed when dropped (also on a failure).
struct TmpfsMount(PathBuf);

impl TmpfsMount {
    fn new(dir: &Path, size: &str) -> TmpfsMount {
        std::fs::create_dir_all(dir).unwrap();
        let out = Command::new("mount").args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"]).arg(dir).output().unwrap();
        assert!(out.status.success(), "mount tmpfs (the test needs root, as CI has): {}", String::from_utf8_lossy(&out.stderr));
        TmpfsMount(dir.to_path_buf())
    }
}

impl Drop for TmpfsMount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

/// A full disk: the recorder says "no space left on device" and the path, leaves metadata.yaml
/// for what it saved (the bag opens and holds that many messages) and says how many it lost.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_is_named_and_what_was_saved_is_described() {
    let dir = fresh_dir("disk-full");
    let mount = TmpfsMount::new(&dir.join("small"), "512k");
    let bag = mount.0.join("bag");
    let p = TestPublisher::new(86);
    let mut rec = Recorder::start(
        86,
        &dir,
        &[format!("output:={}", bag.display()), "topics:=feed/joint_states".into(), "chunk_max_duration_s:=0.05".into()],
    );
    rec.wait_line("recording", Duration::from_secs(30));
    let started = Instant::now();
    {
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        tokio::time::timeout(Duration::from_secs(30), async {
            while p.js.get_subscription_count(&p.node) == 0 {
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        })
        .await
        .expect("the recorder's subscription did not match");
        // Incompressible frames (hex of a random stream): the 512 KiB fill in about a second.
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut k = 0u64;
        while rec.child.try_wait().unwrap().is_none() {
            assert!(started.elapsed() < Duration::from_secs(60), "the disk never filled; stderr:\n{}", rec.stderr());
            tick.tick().await;
            let frame: String = (0..500)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    format!("{:04x}", x as u16)
                })
                .collect();
            let mut js = joint_state(k);
            js.header.frame_id = frame;
            let _ = p.js.publish(js);
            k += 1;
        }
    }
    let status = rec.wait_exit(Duration::from_secs(10));
    let stderr = rec.stderr();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no space left on device"), "{stderr}");
    assert!(stderr.contains(&format!("{}", bag.join("bag_0.mcap").display())), "the path is named: {stderr}");
    let saved: u64 = stderr.split(" message(s) saved").next().and_then(|s| s.rsplit(' ').next()).and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("{stderr}"));
    let lost: u64 = stderr.split(" received message(s) lost").next().and_then(|s| s.rsplit(' ').next()).and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("{stderr}"));
    assert!(saved > 50, "{stderr}");
    assert!(lost > 0, "the open chunk at least: {stderr}");
    assert!(bag.join("metadata.yaml").exists(), "{stderr}");
    let r = BagReader::open(&bag).unwrap();
    assert_eq!(r.metadata().map(|m| m.message_count), Some(saved), "metadata.yaml describes what was saved");
    assert_eq!(count(&r, JS), saved, "and the files hold it");
    assert!(!bag.join(".feed_recorder_reserve").exists(), "the reserve was spent on metadata.yaml");
}
