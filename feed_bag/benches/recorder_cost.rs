//! What feed_recorder costs.
//!
//! 1. Writer path, no DDS: the recorder's own receive-side capture (`RawCdr` from a CDR
//!    payload) → batches of 30 → channel → writer thread (`node::spawn_writer`) → zstd bag, as fast as it
//!    goes, on the 3 loop topics with real messages. Prints messages/s.
//! 2. The feed_recorder binary recording a 1 kHz loop of 3 topics published from this process
//!    (ROS_DOMAIN_ID 86): its CPU time from /proc/<pid>/stat before/after the measured window,
//!    and getrusage(RUSAGE_CHILDREN) for its whole life. Prints % of one core. Twice: default, then
//!    recorder and publisher on CPU 0 with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (domain 87).
//! 3. The RustDDS floor, in both setups: this binary as a bare ros2-client node with the same three
//!    reliable subscriptions (same QoS, same take period) that takes every sample and drops
//!    it. No recorder on RustDDS can cost less; `recorder − floor` is what feed_recorder itself adds.
//!
//! Run: cargo bench -p feed_bag --bench recorder_cost [-- MESSAGES [SECONDS [ROUNDS]]]
//! (defaults 1,000,000 messages, a 10 s window, 3 rounds; medians are reported).
use feed_bag::node::{spawn_writer, topic_info, Item, RawCdrAdapter};
use feed_bag::{BagOptions, BagReader, BagWriter};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_msgs::topics::{self, TopicSpec};
use rustdds::no_key::DeserializerAdapter;
use rustdds::RepresentationIdentifier;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions};
use std::io::BufRead;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn header(k: u64) -> Header {
    Header { stamp: Time::from_nanos(1_700_000_000_000_000_000 + k as i64 * 1_000_000), frame_id: "feed".into() }
}
fn js(k: u64) -> JointState {
    JointState { header: header(k), name: vec!["feed_joint".into()], position: vec![(k as f64 * 1e-3).sin() * 0.05], ..Default::default() }
}
fn cmd(k: u64) -> DriveCommand {
    DriveCommand { header: header(k), voltage: (k as f64 * 1e-3).cos(), planned_voltage: vec![(k as f64 * 1e-3 + 1e-3).cos()] }
}
fn cs(k: u64) -> ControllerState {
    ControllerState {
        header: header(k),
        controller: "mrac".into(),
        mrac_structure: "relative_degree_3".into(),
        reference: (k as f64 * 1e-3).sin() * 0.05,
        position: (k as f64 * 1e-3).sin() * 0.0499,
        theta: vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        cycle: k,
        ..Default::default()
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feed_recorder-bench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn cpu_seconds_of(pid: u32) -> f64 {
    cpu_seconds_in(&format!("/proc/{pid}/stat"))
}

/// CPU seconds per thread of `pid`, by thread name.
fn threads_of(pid: u32) -> std::collections::BTreeMap<String, f64> {
    let mut out = std::collections::BTreeMap::new();
    for t in std::fs::read_dir(format!("/proc/{pid}/task")).into_iter().flatten().flatten() {
        let comm = std::fs::read_to_string(t.path().join("comm")).unwrap_or_default().trim().to_string();
        let stat = t.path().join("stat");
        if stat.exists() {
            *out.entry(comm).or_insert(0.0) += cpu_seconds_in(stat.to_str().unwrap());
        }
    }
    out
}

fn cpu_seconds_in(path: &str) -> f64 {
    let stat = std::fs::read_to_string(path).expect("/proc/<pid>/stat");
    // Fields after the parenthesised command name: state is field 3; utime 14, stime 15.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

fn rusage(who: libc::c_int) -> f64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::getrusage(who, &mut u) }, 0);
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Returns messages per second through the writer path.
fn writer_path(n: u64) -> f64 {
    let dir = tmp("writer");
    let mut w = BagWriter::create(&dir, BagOptions::default()).expect("create bag");
    let ids: Vec<_> = TOPICS.iter().map(|t| w.add_topic(topic_info(&t.absolute(), t.type_name).unwrap()).unwrap()).collect();
    // Payloads as DDS hands them over (no encapsulation header), 1000 distinct per topic.
    let payloads: Vec<Vec<Vec<u8>>> = (0..3)
        .map(|i| {
            (0..1000u64)
                .map(|k| {
                    let cdr = match i {
                        0 => feed_msgs::to_cdr(&js(k)),
                        1 => feed_msgs::to_cdr(&cmd(k)),
                        _ => feed_msgs::to_cdr(&cs(k)),
                    };
                    cdr[4..].to_vec()
                })
                .collect()
        })
        .collect();
    let bytes: usize = payloads.iter().map(|p| p[0].len() + 4).sum();
    let (tx, rx) = std::sync::mpsc::channel();
    let cpu0 = rusage(libc::RUSAGE_SELF);
    let start = Instant::now();
    let writer = spawn_writer(w, rx, Duration::from_secs(1));
    let t0 = feed_bag::node::now_ns();
    // Batches as the node's receive task sends them at 1 kHz x 3 topics, one per receive period.
    let batch_len = 3 * feed_bag::node::RECEIVE_PERIOD.as_millis() as usize;
    let mut batch = Vec::with_capacity(batch_len);
    for k in 0..n {
        let topic = (k % 3) as usize;
        let payload = &payloads[topic][((k / 3) % 1000) as usize];
        let raw = RawCdrAdapter::from_bytes(payload, RepresentationIdentifier::CDR_LE).expect("capture");
        batch.push(Item { topic: ids[topic], log_time_ns: t0 + k * 333_333, data: raw.0 });
        if batch.len() == batch_len || k + 1 == n {
            tx.send(std::mem::replace(&mut batch, Vec::with_capacity(batch_len))).expect("writer alive");
        }
    }
    drop(tx);
    let meta = writer.join().expect("writer thread").expect("bag finished");
    let secs = start.elapsed().as_secs_f64();
    let cpu = rusage(libc::RUSAGE_SELF) - cpu0;
    let size: u64 = meta.files.iter().map(|f| std::fs::metadata(dir.join(&f.path)).unwrap().len()).sum();
    println!(
        "writer path: {n} messages ({} B per 3-topic cycle) in {secs:.3} s wall, {cpu:.3} s CPU (capture + channel + writer thread): \
         {:.0} msg/s, {:.0} msg per CPU-second; bag {:.1} MB",
        bytes,
        n as f64 / secs,
        n as f64 / cpu,
        size as f64 / 1e6
    );
    assert_eq!(BagReader::open(&dir).unwrap().message_count(), n, "messages read back");
    let _ = std::fs::remove_dir_all(&dir);
    n as f64 / secs
}

/// What listens to the 1 kHz loop while its CPU time is measured.
#[derive(Clone, Copy, PartialEq)]
enum Subject {
    /// The feed_recorder binary, writing a bag.
    Recorder,
    /// This binary as a bare ros2-client node that takes and drops ([`rustdds_floor`]).
    Floor,
}

/// The loop's three topics, at 1 kHz each.
const TOPICS: [TopicSpec; 3] = [topics::JOINT_STATES.spec(), topics::COMMAND.spec(), topics::CONTROLLER_STATE.spec()];

/// The setup of this process: in the one-CPU setup it is pinned to CPU 0 and discovers on
/// LOCALHOST only, as a loop on one machine runs (README).
fn setup(one_cpu: bool) -> feed_ros::DiscoveryRange {
    if one_cpu {
        feed_ros::scheduling::apply(Some(0), None).expect("pin this process to CPU 0");
        feed_ros::DiscoveryRange::Localhost
    } else {
        feed_ros::DiscoveryRange::Subnet
    }
}

/// The name and type of topic `i` of [`TOPICS`], as `create_topic` takes them.
fn topic(i: usize) -> (Name, MessageTypeName) {
    let (pkg, t) = TOPICS[i].package_and_type();
    (Name::parse(&TOPICS[i].absolute()).unwrap(), MessageTypeName::new(pkg, t))
}

/// A sample taken and dropped without reading its bytes: the cheapest decode RustDDS allows.
struct Discard;

impl<'de> serde::Deserialize<'de> for Discard {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Discard, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Discard;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("anything")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, _: A) -> Result<Discard, A::Error> {
                Ok(Discard)
            }
        }
        d.deserialize_tuple(0, V)
    }
}

/// The child process of [`Subject::Floor`]: the recorder's three subscriptions (same QoS, same
/// take period, a node with rosout as the shell makes it) and nothing else. Prints `recording`
/// once subscribed and `taken A B C` once it has `expected` samples per topic (or after 60 s).
fn rustdds_floor(domain: u16, one_cpu: bool, expected: u64) {
    let range = setup(one_cpu);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async move {
        let ctx = Context::from_domain_participant(range.participant(domain).unwrap()).unwrap();
        let options = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
        let mut node = ctx.new_node(NodeName::new("/", "rustdds_floor").unwrap(), options).unwrap();
        let spinner = node.spinner().unwrap();
        tokio::spawn(async move {
            let _ = spinner.spin().await;
        });
        let qos = feed_ros::qos::reliable_depth(feed_bag::node::SUBSCRIPTION_DEPTH);
        let subs: Vec<_> = (0..3)
            .map(|i| {
                let (name, ty) = topic(i);
                let t = node.create_topic(&name, ty, &qos).unwrap();
                node.create_subscription::<Discard>(&t, Some(qos.clone())).unwrap()
            })
            .collect();
        println!("recording floor ({} topics)", subs.len());
        let mut taken = [0u64; 3];
        let mut tick = tokio::time::interval(feed_bag::node::receive_period(feed_bag::BagOptions::default().chunk_max_duration));
        let give_up = Instant::now() + Duration::from_secs(60);
        while taken.iter().any(|n| *n < expected) && Instant::now() < give_up {
            tick.tick().await;
            for (n, s) in taken.iter_mut().zip(&subs) {
                while let Ok(Some(_)) = s.take() {
                    *n += 1;
                }
            }
        }
        println!("taken {} {} {}", taken[0], taken[1], taken[2]);
    });
}

/// `one_cpu`: the subject (`cpu_affinity:=0`) and this publishing process in the one-CPU
/// [`setup`], the subject told ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST too.
/// Returns the subject's CPU share in % of one core.
async fn node_cpu(seconds: u64, one_cpu: bool, subject: Subject) -> f64 {
    let domain = 86 + u16::from(one_cpu) + 2 * u16::from(subject == Subject::Floor);
    let dir = tmp(if one_cpu { "node_one_cpu" } else { "node" });
    let children_before = rusage(libc::RUSAGE_CHILDREN);
    let warmup = 1000u64;
    let total = warmup + 1000 * seconds;
    let range = setup(one_cpu);
    let mut command = match subject {
        Subject::Recorder => {
            let mut c = Command::new(env!("CARGO_BIN_EXE_feed_recorder"));
            c.args(["--ros-args", "-p", &format!("output:={}", dir.display())]);
            if one_cpu {
                c.args(["-p", "cpu_affinity:=0"]);
            }
            c
        }
        Subject::Floor => {
            let mut c = Command::new(std::env::current_exe().unwrap());
            c.args(["rustdds-floor", &domain.to_string(), &u8::from(one_cpu).to_string(), &total.to_string()]);
            c
        }
    };
    let mut child = command
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", range.name())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the subject");
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().expect("a line").expect("stdout");
    assert!(first.starts_with("recording "), "{first}");

    let ctx = Context::from_domain_participant(range.participant(domain).unwrap()).unwrap();
    let mut node = ctx.new_node(NodeName::new("/", "recorder_bench_pub").unwrap(), NodeOptions::new().enable_rosout(false)).unwrap();
    let spinner = node.spinner().unwrap();
    tokio::spawn(async move {
        let _ = spinner.spin().await;
    });
    let qos = feed_ros::qos::reliable_depth(1000);
    let [t1, t2, t3] = [0, 1, 2].map(|i| {
        let (name, ty) = topic(i);
        node.create_topic(&name, ty, &qos).unwrap()
    });
    let p1 = node.create_publisher::<JointState>(&t1, Some(qos.clone())).unwrap();
    let p2 = node.create_publisher::<DriveCommand>(&t2, Some(qos.clone())).unwrap();
    let p3 = node.create_publisher::<ControllerState>(&t3, Some(qos.clone())).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while [p1.get_subscription_count(&node), p2.get_subscription_count(&node), p3.get_subscription_count(&node)].contains(&0) {
        assert!(Instant::now() < deadline, "the subject did not match the publishers");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }

    let mut tick = tokio::time::interval(Duration::from_millis(1));
    let (mut before, mut self_before, mut wall) = (0.0, 0.0, Instant::now());
    let mut failed = 0u64;
    let mut threads_before = Default::default();
    for k in 0..total {
        tick.tick().await;
        if k == warmup {
            before = cpu_seconds_of(child.id());
            threads_before = threads_of(child.id());
            self_before = rusage(libc::RUSAGE_SELF);
            wall = Instant::now();
        }
        failed += p1.publish(js(k)).is_err() as u64;
        failed += p2.publish(cmd(k)).is_err() as u64;
        failed += p3.publish(cs(k)).is_err() as u64;
    }
    let after = cpu_seconds_of(child.id());
    let threads_after = threads_of(child.id());
    let self_after = rusage(libc::RUSAGE_SELF);
    let wall = wall.elapsed().as_secs_f64();

    // Let the subject finish and check it got what was sent.
    let deadline = Instant::now() + Duration::from_secs(20);
    match subject {
        Subject::Recorder => {
            loop {
                let n = BagReader::open(&dir)
                    .map(|r| TOPICS.map(|t| r.topics().iter().find(|x| x.name == t.absolute()).map_or(0, |x| x.message_count)))
                    .unwrap_or([0; 3]);
                if n.iter().sum::<u64>() + failed == 3 * total {
                    break;
                }
                assert!(Instant::now() < deadline, "recorded {n:?} of {total} per topic ({failed} publishes failed)");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
        }
        Subject::Floor => {
            let last = lines.next().expect("the floor's count").expect("stdout");
            let n: Vec<u64> = last.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
            assert_eq!(n.iter().sum::<u64>() + failed, 3 * total, "floor took {n:?} of {total} per topic");
        }
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "subject exit {status:?}");
    let lifetime = rusage(libc::RUSAGE_CHILDREN) - children_before;
    let share = (after - before) / wall * 100.0;
    println!(
        "{} at 1 kHz x 3 topics{}: {:.3} s CPU in {wall:.2} s = {share:.2} % of one core \
         (whole life incl. start-up and finish: {lifetime:.2} s CPU); publisher process {:.1} %; {failed} publishes failed",
        if subject == Subject::Floor { "RustDDS floor (take and drop)" } else { "feed_recorder" },
        if one_cpu { ", one CPU + LOCALHOST" } else { ", default" },
        after - before,
        (self_after - self_before) / wall * 100.0
    );
    let mut per_thread: Vec<(String, f64)> = threads_after
        .iter()
        .map(|(n, a)| (n.clone(), a - threads_before.get(n).copied().unwrap_or(0.0)))
        .filter(|(_, d)| *d > 0.0)
        .collect();
    per_thread.sort_by(|a, b| b.1.total_cmp(&a.1));
    let shares: Vec<String> = per_thread.iter().map(|(n, d)| format!("{n} {:.2} %", d / wall * 100.0)).collect();
    println!("  by thread: {}", shares.join(", "));
    let mut load = String::new();
    if let Ok(l) = std::fs::read_to_string("/proc/loadavg") {
        load = l.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
    }
    println!("  load average during the run: {load} on {} CPUs", std::thread::available_parallelism().map_or(0, |n| n.get()));
    let _ = std::fs::remove_dir_all(&dir);
    share
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    if argv.first().map(String::as_str) == Some("rustdds-floor") {
        let num = |i: usize| argv[i].parse::<u64>().expect("rustdds-floor DOMAIN ONE_CPU EXPECTED");
        return rustdds_floor(num(1) as u16, num(2) == 1, num(3));
    }
    let mut args = argv.iter().filter_map(|a| a.parse::<u64>().ok());
    let n = args.next().unwrap_or(1_000_000);
    let seconds = args.next().unwrap_or(10);
    let rounds = args.next().unwrap_or(3).max(1) as usize;
    let writer = writer_path(n);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    // Recorder and floor alternate, so both see the same host noise; the medians are compared.
    let measure = |one_cpu| {
        let mut runs = [Vec::new(), Vec::new()];
        for _ in 0..rounds {
            for (i, s) in [Subject::Recorder, Subject::Floor].into_iter().enumerate() {
                runs[i].push(rt.block_on(node_cpu(seconds, one_cpu, s)));
            }
        }
        runs.map(|mut r| {
            r.sort_by(f64::total_cmp);
            (r[r.len() / 2], r[0], r[r.len() - 1])
        })
    };
    let [default, default_floor] = measure(false);
    // Last: it pins this process.
    let [one_cpu, one_cpu_floor] = measure(true);
    let show = |(median, lo, hi): (f64, f64, f64)| format!("{median:.2} % (range {lo:.2}-{hi:.2})");
    println!("\nmedians of {rounds} rounds of {seconds} s:");
    println!("  one CPU + LOCALHOST: feed_recorder {}, RustDDS floor {}", show(one_cpu), show(one_cpu_floor));
    println!("  default:             feed_recorder {}, RustDDS floor {}", show(default), show(default_floor));
    println!(
        "targets: writer path {writer:.0} msg/s >= 200,000 {}; one CPU {:.2} % < 5 % {} \
         (the RustDDS floor alone is {:.2} %; feed_recorder adds {:.2} %)",
        if writer >= 200_000.0 { "meets" } else { "MISSES" },
        one_cpu.0,
        if one_cpu.0 < 5.0 { "meets" } else { "MISSES" },
        one_cpu_floor.0,
        one_cpu.0 - one_cpu_floor.0,
    );
    println!(
        "BENCH recorder_cost writer_msg_per_s={writer:.0} one_cpu_pct={:.2} one_cpu_floor_pct={:.2} default_pct={:.2} default_floor_pct={:.2}",
        one_cpu.0, one_cpu_floor.0, default.0, default_floor.0
    );
}
