//! The `feed_recorder` node (feature `node`): records topics as the raw CDR bytes that arrived,
//! without decoding and re-encoding them, into a rosbag2-compatible bag.
//!
//! Layout of the running node:
//! - one subscription per topic (reliable, keep-last [`SUBSCRIPTION_DEPTH`]); one tokio task
//!   takes what every subscription holds each [`receive_period`] and sends the batch of
//!   `(topic, receive time, bytes)` into an unbounded channel, so receiving never waits for
//!   the disk;
//! - one writer thread ([`spawn_writer`]) owns the [`BagWriter`]; it closes a chunk once it spans
//!   `chunk_max_duration_s` of log time, and also one receive period earlier than that on its own
//!   clock, so a SIGKILL loses at most `chunk_max_duration_s` of data: the open chunk and the
//!   batch not yet handed over (`feed_bag repair BAG` restores the rest);
//! - SIGINT/SIGTERM: the task takes what DDS still holds, the writer drains the channel,
//!   writes the summary and metadata.yaml, and the node prints the bag's path.
//!
//! Log time is the receive time RustDDS stamps on each sample (system clock, ns since the
//! epoch); header stamps inside the messages are untouched.
use crate::{BagError, BagMetadata, BagOptions, BagWriter, Durability, History, QosDuration, QosProfile, TopicId, TopicInfo};
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile};
use feed_msgs::rcl_interfaces::{Log, ParameterEvent};
use feed_msgs::rosgraph_msgs::Clock;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use feed_msgs::RosMessage;
use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};
use serde::de::{Deserialize, Deserializer, SeqAccess, Visitor};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The parameter table of the `feed_recorder` node. Every row is read at start-up only.
pub static PARAMS: ParamTable = ParamTable {
    node: "feed_recorder",
    params: &[
        ParamSpec {
            name: "topics",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "Comma-separated topics to record. Each is `name` (a feed topic, clock, parameter_events or rosout: their types are known) or `name:pkg/msg/Type` (one of the feed_msgs types). Relative names resolve in the node's namespace. Empty: every feed topic, /clock, /parameter_events and /rosout.",
            runtime: false,
        },
        ParamSpec {
            name: "output",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "Bag directory to create (it must not exist, or be empty). Empty: bags/feed_YYYYMMDD_HHMMSS (local time) under the current directory.",
            runtime: false,
        },
        ParamSpec {
            name: "chunk_max_duration_s",
            default: Value::Double(1.0),
            range: Range::DoubleAbove { min: 0.0, max: 3600.0 },
            unit: "s",
            description: "A chunk is closed and handed to the OS once it spans this long, or once the topics are quiet this long: a killed recorder loses at most this much.",
            runtime: false,
        },
        ParamSpec {
            name: "split_max_bytes",
            default: Value::Integer(0),
            range: Range::Integer { min: 0, max: i64::MAX },
            unit: "B",
            description: "Start a new .mcap file once the current one holds this many bytes (checked at chunk boundaries); 0 = never split by size.",
            runtime: false,
        },
        ParamSpec {
            name: "split_max_duration_s",
            default: Value::Double(0.0),
            range: Range::Double { min: 0.0, max: 1e7 },
            unit: "s",
            description: "Start a new .mcap file once the current one spans this much log time; 0 = never split by time.",
            runtime: false,
        },
        feed_params::scheduling::CPU_AFFINITY,
        feed_params::scheduling::THREAD_PRIORITY,
    ],
};

/// Subscription history depth: at 1 kHz this is a second of samples the recorder may fall
/// behind before a keep-last reader drops any.
pub const SUBSCRIPTION_DEPTH: usize = 1000;

/// The topics recorded when `topics` is empty, with their types. Relative names resolve in the
/// node's namespace.
pub const DEFAULT_TOPICS: &[(&str, &str)] = &[
    ("feed/joint_states", JointState::TYPE_NAME),
    ("feed/command", DriveCommand::TYPE_NAME),
    ("feed/controller_state", ControllerState::TYPE_NAME),
    ("feed/reference_profile", ReferenceProfile::TYPE_NAME),
    ("feed/setpoint", Float64::TYPE_NAME),
    ("/clock", Clock::TYPE_NAME),
    ("/parameter_events", ParameterEvent::TYPE_NAME),
    ("/rosout", Log::TYPE_NAME),
];

/// The message types the recorder can describe in a bag (schema text and type hash).
pub const KNOWN_TYPES: &[&str] = &[
    JointState::TYPE_NAME,
    DriveCommand::TYPE_NAME,
    ControllerState::TYPE_NAME,
    ReferenceProfile::TYPE_NAME,
    Float64::TYPE_NAME,
    Clock::TYPE_NAME,
    ParameterEvent::TYPE_NAME,
    Log::TYPE_NAME,
];

/// The bag's description of topic `name` carrying `type_name`, or None for an unknown type.
pub fn topic_info(name: &str, type_name: &str) -> Option<TopicInfo> {
    macro_rules! find {
        ($($ty:ty),*) => {
            $( if type_name == <$ty>::TYPE_NAME {
                return Some(TopicInfo::for_type::<$ty>(name, offered_qos(type_name)));
            } )*
        };
    }
    find!(JointState, DriveCommand, ControllerState, ReferenceProfile, Float64, Clock, ParameterEvent, Log);
    None
}

/// The QoS the publishers of a type offer, as stored for `ros2 bag play`: rclcpp's /rosout
/// and /parameter_events profiles, the shell's /clock publisher (keep-last 1), and rclpy's
/// default (reliable, keep-last 10, volatile) for the feed topics.
pub fn offered_qos(type_name: &str) -> QosProfile {
    let base = QosProfile::default();
    if type_name == Log::TYPE_NAME {
        QosProfile {
            depth: 1000,
            durability: Durability::TransientLocal,
            lifespan: QosDuration { sec: 10, nsec: 0 },
            ..base
        }
    } else if type_name == ParameterEvent::TYPE_NAME {
        QosProfile { depth: 1000, ..base }
    } else if type_name == Clock::TYPE_NAME {
        QosProfile { history: History::KeepLast, depth: 1, ..base }
    } else {
        base
    }
}

/// One topic to record: the name as configured (not yet resolved) and its type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSpec {
    pub name: String,
    pub type_name: &'static str,
}

/// The recorder's configuration, checked as a whole.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    pub topics: Vec<TopicSpec>,
    /// None: a fresh `bags/feed_YYYYMMDD_HHMMSS`.
    pub output: Option<PathBuf>,
    pub options: BagOptions,
}

/// Everything that stops the recorder, with what to tell the user.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("{name}: {reason}")]
    Config { name: &'static str, reason: String },
    #[error("topic '{topic}': {reason}")]
    Topic { topic: String, reason: String },
    #[error(transparent)]
    Start(#[from] feed_ros::StartError),
    #[error(transparent)]
    Shell(#[from] feed_ros::ShellError),
    #[error("bag: {0}")]
    Bag(#[from] BagError),
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(std::io::Error),
    #[error("the bag writer thread panicked; the bag may need `feed_bag repair`")]
    WriterPanicked,
}

impl RecorderError {
    /// 2 for what the user gave (arguments, parameters, an existing bag directory), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            RecorderError::Config { .. } | RecorderError::Topic { .. } => 2,
            RecorderError::Bag(BagError::AlreadyExists { .. }) => 2,
            RecorderError::Start(e) => e.exit_code() as u8,
            _ => 1,
        }
    }
}

fn check_name_syntax(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("empty topic name".into());
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~'))) {
        return Err(format!("'{c}' is not allowed in a topic name (use letters, digits, _ and /)"));
    }
    if name.contains("//") || name.ends_with('/') {
        return Err("a topic name has no empty segments and does not end in '/'".into());
    }
    Ok(())
}

/// The known type of an untyped entry: a default topic name, possibly under a namespace
/// (`/arm1/feed/command` is a DriveCommand like `feed/command`).
fn known_type_of(name: &str) -> Option<&'static str> {
    let bare = name.trim_start_matches('~').trim_start_matches('/');
    DEFAULT_TOPICS.iter().find_map(|(default, ty)| {
        let d = default.trim_start_matches('/');
        (bare == d || bare.ends_with(&format!("/{d}"))).then_some(*ty)
    })
}

/// Parses the `topics` parameter ("" = [`DEFAULT_TOPICS`]).
pub fn parse_topics(text: &str) -> Result<Vec<TopicSpec>, RecorderError> {
    let bad = |reason: String| RecorderError::Config { name: "topics", reason };
    if text.trim().is_empty() {
        return Ok(DEFAULT_TOPICS.iter().map(|(n, t)| TopicSpec { name: n.to_string(), type_name: t }).collect());
    }
    let mut out: Vec<TopicSpec> = Vec::new();
    for entry in text.split(',').map(str::trim) {
        if entry.is_empty() {
            return Err(bad(format!("empty entry in '{text}' (a stray comma?)")));
        }
        let (name, type_name) = match entry.split_once(':') {
            Some((n, t)) => {
                let t = t.trim();
                let known = KNOWN_TYPES.iter().find(|k| **k == t).ok_or_else(|| {
                    bad(format!("'{entry}': type '{t}' is not one the recorder knows; use one of {}", KNOWN_TYPES.join(", ")))
                })?;
                (n.trim(), *known)
            }
            None => {
                let t = known_type_of(entry).ok_or_else(|| {
                    bad(format!(
                        "'{entry}': its type is not known; give it as {entry}:pkg/msg/Type with one of {}",
                        KNOWN_TYPES.join(", ")
                    ))
                })?;
                (entry, t)
            }
        };
        check_name_syntax(name).map_err(|r| bad(format!("'{entry}': {r}")))?;
        if out.iter().any(|s| s.name == name) {
            return Err(bad(format!("'{name}' is listed twice")));
        }
        out.push(TopicSpec { name: name.to_string(), type_name });
    }
    Ok(out)
}

impl RecorderConfig {
    /// Builds and checks the configuration from the node's parameters.
    pub fn from_params(p: &ParamSet) -> Result<RecorderConfig, RecorderError> {
        if p.table().node != PARAMS.node {
            return Err(RecorderError::Config {
                name: "parameters",
                reason: format!("parameter set of node '{}' given to feed_recorder", p.table().node),
            });
        }
        let topics = parse_topics(p.str("topics"))?;
        let output = match p.str("output").trim() {
            "" => None,
            o => Some(PathBuf::from(o)),
        };
        let split_bytes = p.i64("split_max_bytes");
        let split_s = p.f64("split_max_duration_s");
        let options = BagOptions {
            chunk_max_duration: Duration::from_secs_f64(p.f64("chunk_max_duration_s")),
            split_max_bytes: (split_bytes > 0).then_some(split_bytes as u64),
            split_max_duration: (split_s > 0.0).then(|| Duration::from_secs_f64(split_s)),
            ..BagOptions::default()
        };
        Ok(RecorderConfig { topics, output, options })
    }
}

/// `feed_YYYYMMDD_HHMMSS` in local time.
pub fn default_bag_name(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0) as libc::time_t;
    // SAFETY: localtime_r only writes the tm we hand it.
    let mut tm: libc::tm = unsafe { std::mem::zeroed() };
    let ok = unsafe { !libc::localtime_r(&secs, &mut tm).is_null() };
    if !ok {
        return format!("feed_{secs}");
    }
    format!(
        "feed_{:04}{:02}{:02}_{:02}{:02}{:02}",
        tm.tm_year + 1900,
        tm.tm_mon + 1,
        tm.tm_mday,
        tm.tm_hour,
        tm.tm_min,
        tm.tm_sec
    )
}

/// A fresh bag directory under `parent/bags`: `feed_<time>`, or `feed_<time>_2`, … if a bag
/// of the same second exists.
pub fn default_bag_dir(parent: &Path, t: SystemTime) -> PathBuf {
    let base = parent.join("bags").join(default_bag_name(t));
    let mut dir = base.clone();
    let mut n = 2;
    while dir.exists() {
        dir = PathBuf::from(format!("{}_{n}", base.display()));
        n += 1;
    }
    dir
}

/// One message exactly as it arrived: the 4-byte encapsulation header, then the CDR payload.
///
/// Its `Deserialize` reads every remaining byte of the input one at a time, so it only makes
/// sense with RustDDS's CDR deserializer (which hands over one sample's payload). The byte order
/// is not part of the payload; it is taken from the deserializer's type (`BigEndian` or not).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

impl<'de> Deserialize<'de> for RawCdr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<RawCdr, D::Error> {
        let big_endian = std::any::type_name::<D>().contains("BigEndian");
        d.deserialize_tuple(usize::MAX, RawVisitor { big_endian })
    }
}

struct RawVisitor {
    big_endian: bool,
}

impl<'de> Visitor<'de> for RawVisitor {
    type Value = RawCdr;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("the raw bytes of a CDR payload")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawCdr, A::Error> {
        let mut bytes = Vec::with_capacity(256);
        let id = if self.big_endian { feed_msgs::ENCAPSULATION_CDR_BE } else { feed_msgs::ENCAPSULATION_CDR_LE };
        bytes.extend_from_slice(&id);
        bytes.extend_from_slice(&[0, 0]);
        // The input ends with an error (no more bytes): that is the end of the payload.
        while let Ok(Some(b)) = seq.next_element::<u8>() {
            bytes.push(b);
        }
        Ok(RawCdr(bytes))
    }
}

/// One received message on its way to the writer thread.
#[derive(Debug)]
pub struct Item {
    pub topic: TopicId,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// Nanoseconds since the epoch on the system clock.
pub fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

/// Runs `writer` on a thread of its own: every batch of [`Item`]s from `rx` is written; a chunk still
/// open `chunk_max_duration` after its first message is closed even if nothing else arrives.
/// When every sender is gone the bag is finished (summary, metadata.yaml) and its metadata
/// returned. A write error ends the thread (dropping `rx`, so senders see it).
pub fn spawn_writer(
    writer: BagWriter,
    rx: mpsc::Receiver<Vec<Item>>,
    chunk_max_duration: Duration,
) -> std::thread::JoinHandle<Result<BagMetadata, BagError>> {
    std::thread::Builder::new()
        .name("bag-writer".into())
        .spawn(move || write_loop(writer, rx, chunk_max_duration))
        .expect("spawn the bag writer thread")
}

fn write_loop(mut writer: BagWriter, rx: mpsc::Receiver<Vec<Item>>, chunk_max: Duration) -> Result<BagMetadata, BagError> {
    // When the open chunk got its first message, on the monotonic clock (log times may come
    // from another clock). The writer may close chunks earlier by itself (log-time span, size,
    // split); flushing an already closed chunk again does nothing.
    let mut chunk_opened: Option<Instant> = None;
    loop {
        let batch = match chunk_opened {
            None => match rx.recv() {
                Ok(i) => i,
                Err(_) => break,
            },
            Some(opened) => {
                let left = chunk_max.saturating_sub(opened.elapsed());
                if left.is_zero() {
                    writer.flush()?;
                    chunk_opened = None;
                    continue;
                }
                match rx.recv_timeout(left) {
                    Ok(i) => i,
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        };
        for item in &batch {
            writer.write(item.topic, item.log_time_ns, &item.data)?;
        }
        if chunk_opened.is_none() && !batch.is_empty() {
            chunk_opened = Some(Instant::now());
        }
    }
    writer.finish()
}

/// What a finished recording produced.
#[derive(Debug, Clone)]
pub struct Recording {
    pub path: PathBuf,
    pub metadata: BagMetadata,
    /// Samples that arrived but could not be taken (DDS errors), per topic name.
    pub receive_errors: Vec<(String, u64)>,
}

struct Receiver {
    name: String,
    id: TopicId,
    subscription: feed_ros::Subscription<RawCdr>,
}

/// The longest the receive task waits between takes. Samples carry RustDDS's receive time, so
/// batching does not move log times; at 1 kHz a topic holds 50 samples per period, far below
/// [`SUBSCRIPTION_DEPTH`]. Each period wakes two threads (the receive task, the writer), and on a
/// VM a wake-up costs tens of µs: at 1 kHz × 3 topics the recorder's own threads took 3.8 % of a
/// core with a 10 ms period and 2.3 % with 50 ms (recorder_cost bench). Waking per sample (async
/// streams) cost several times more again.
pub const RECEIVE_PERIOD: Duration = Duration::from_millis(50);

/// The receive period for a chunk bound: [`RECEIVE_PERIOD`], or a quarter of the bound if that is
/// shorter, so that the batch in hand stays a small part of what a SIGKILL may lose.
pub fn receive_period(chunk_max_duration: Duration) -> Duration {
    RECEIVE_PERIOD.min(chunk_max_duration / 4)
}

/// Every `period` takes all samples of every subscription and sends them to the
/// writer as one batch; once `stop` flips, takes what DDS still holds and returns the number of
/// samples per topic that could not be taken.
async fn receive(
    receivers: Vec<Receiver>,
    period: Duration,
    tx: mpsc::Sender<Vec<Item>>,
    mut stop: tokio::sync::watch::Receiver<bool>,
    logger: feed_ros::Logger,
) -> Vec<(String, u64)> {
    let mut errors = vec![0u64; receivers.len()];
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut batch: Vec<Item> = Vec::new();
    loop {
        let stopping = tokio::select! {
            biased;
            _ = stop.changed() => true,
            _ = tick.tick() => false,
        };
        for (i, r) in receivers.iter().enumerate() {
            loop {
                match r.subscription.take() {
                    Ok(Some((raw, info))) => {
                        let log_time_ns = info
                            .received_timestamp()
                            .map(|t| t.to_nanos())
                            .filter(|t| *t > 0)
                            .map_or_else(now_ns, |t| t as u64);
                        batch.push(Item { topic: r.id, log_time_ns, data: raw.0 });
                    }
                    Ok(None) => break,
                    Err(e) => {
                        errors[i] += 1;
                        if errors[i].is_power_of_two() {
                            logger.warn(&format!("{}: cannot take a sample ({} so far): {e}", r.name, errors[i]));
                        }
                        break;
                    }
                }
            }
        }
        if !batch.is_empty() {
            let cap = batch.len().max(16);
            if tx.send(std::mem::replace(&mut batch, Vec::with_capacity(cap))).is_err() {
                break; // the writer stopped; run() reports why
            }
        }
        if stopping {
            break;
        }
    }
    receivers.into_iter().zip(errors).map(|(r, e)| (r.name, e)).collect()
}

/// The node: parameters and names through [`feed_ros::NodeShell`], then records until SIGINT
/// or SIGTERM. Prints `recording <dir> (<n> topics)` once subscribed and `saved <dir> (...)`
/// at the end. Must run inside a tokio runtime.
pub async fn run(argv: impl IntoIterator<Item = String>) -> Result<Recording, RecorderError> {
    let shutdown = feed_ros::shutdown_signal().map_err(RecorderError::Signals)?;
    tokio::pin!(shutdown);
    let mut shell = feed_ros::NodeShell::start(&PARAMS, argv, |p| {
        RecorderConfig::from_params(p).map(|_| ()).map_err(|e| e.to_string())
    })?;
    let logger = shell.logger();
    let config = RecorderConfig::from_params(&shell.params())?;

    let mut resolved: Vec<(TopicSpec, String)> = Vec::with_capacity(config.topics.len());
    for spec in &config.topics {
        let full = shell
            .resolve(&spec.name)
            .map_err(|e| RecorderError::Topic { topic: spec.name.clone(), reason: e.to_string() })?;
        if let Some((other, _)) = resolved.iter().find(|(_, f)| *f == full) {
            return Err(RecorderError::Topic {
                topic: spec.name.clone(),
                reason: format!("resolves to {full}, as '{}' does: listed twice", other.name),
            });
        }
        resolved.push((spec.clone(), full));
    }

    let dir = match &config.output {
        Some(d) => d.clone(),
        None => default_bag_dir(Path::new("."), SystemTime::now()),
    };
    let mut writer = BagWriter::create(&dir, config.options.clone())?;
    let qos = feed_ros::qos::reliable_depth(SUBSCRIPTION_DEPTH);
    let mut receivers = Vec::with_capacity(resolved.len());
    for (spec, full) in &resolved {
        let info = topic_info(full, spec.type_name).expect("parse_topics admits known types only");
        let id = writer.add_topic(info)?;
        let (package, ty) = split_type(spec.type_name);
        let subscription = shell.subscription::<RawCdr>(&spec.name, package, ty, &qos)?;
        receivers.push(Receiver { name: full.clone(), id, subscription });
    }

    // A sample waits up to one period in the receive task before the writer sees it, so the
    // writer closes its chunks one period early: what a SIGKILL loses stays within the bound.
    let (tx, rx) = mpsc::channel::<Vec<Item>>();
    let chunk_max = config.options.chunk_max_duration;
    let period = receive_period(chunk_max);
    let writer_thread = spawn_writer(writer, rx, chunk_max - period);
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let task = tokio::spawn(receive(receivers, period, tx, stop_rx, logger.clone()));
    let names: Vec<&str> = resolved.iter().map(|(_, f)| f.as_str()).collect();
    println!("recording {} ({} topics)", dir.display(), names.len());
    logger.info(&format!("recording {} into {}", names.join(", "), dir.display()));

    // Record until a signal, or until the writer stops on its own (an I/O error).
    let mut writer_join = tokio::task::spawn_blocking(move || writer_thread.join());
    let early = tokio::select! {
        sig = &mut shutdown => {
            logger.info(&format!("{sig:?}: finishing {}", dir.display()));
            None
        }
        joined = &mut writer_join => {
            logger.error("the bag writer stopped");
            Some(joined)
        }
    };
    let _ = stop_tx.send(true);
    let receive_errors = task.await.unwrap_or_default();
    for (name, n) in &receive_errors {
        if *n > 0 {
            logger.warn(&format!("{name}: {n} sample(s) could not be taken"));
        }
    }
    let joined = match early {
        Some(j) => j,
        None => writer_join.await,
    };
    let metadata = match joined {
        Ok(Ok(result)) => result?,
        _ => return Err(RecorderError::WriterPanicked),
    };
    println!(
        "saved {} ({} messages on {} topics, {} file(s))",
        dir.display(),
        metadata.message_count,
        metadata.topics.len(),
        metadata.files.len()
    );
    Ok(Recording { path: dir, metadata, receive_errors })
}

/// `pkg/msg/Type` → (`pkg`, `Type`).
fn split_type(type_name: &'static str) -> (&'static str, &'static str) {
    let package = type_name.split('/').next().unwrap_or("");
    let ty = type_name.rsplit('/').next().unwrap_or("");
    (package, ty)
}

#[cfg(test)]
mod tests {
    use super::*;
    use byteorder::{BigEndian, LittleEndian};
    use feed_msgs::builtin_interfaces::Time;
    use feed_msgs::std_msgs::Header;

    fn joint_state() -> JointState {
        JointState {
            header: Header { stamp: Time { sec: 12, nanosec: 345 }, frame_id: "base".into() },
            name: vec!["feed_joint".into()],
            position: vec![0.012345],
            velocity: vec![],
            effort: vec![],
        }
    }

    #[test]
    fn raw_cdr_keeps_every_byte_of_a_little_endian_payload() {
        let cdr = feed_msgs::to_cdr(&joint_state());
        let (raw, used): (RawCdr, usize) = cdr_encoding::from_bytes::<RawCdr, LittleEndian>(&cdr[4..]).unwrap();
        assert_eq!(used, cdr.len() - 4);
        assert_eq!(raw.0, cdr);
        let back: JointState = feed_msgs::from_cdr(&raw.0).unwrap();
        assert_eq!(back, joint_state());
    }

    #[test]
    fn raw_cdr_marks_a_big_endian_payload_as_such() {
        let payload = cdr_encoding::to_vec::<_, BigEndian>(&joint_state()).unwrap();
        let (raw, _): (RawCdr, usize) = cdr_encoding::from_bytes::<RawCdr, BigEndian>(&payload).unwrap();
        assert_eq!(&raw.0[..4], &[0, 0, 0, 0]);
        assert_eq!(&raw.0[4..], &payload[..]);
    }

    #[test]
    fn raw_cdr_of_an_empty_payload_is_the_header() {
        let (raw, _): (RawCdr, usize) = cdr_encoding::from_bytes::<RawCdr, LittleEndian>(&[]).unwrap();
        assert_eq!(raw.0, vec![0, 1, 0, 0]);
    }

    #[test]
    fn every_default_and_known_type_has_a_schema() {
        for ty in KNOWN_TYPES {
            let info = topic_info("/t", ty).unwrap();
            assert!(info.type_hash.starts_with("RIHS01_"), "{ty}: {}", info.type_hash);
            assert!(!info.schema_text.is_empty());
        }
        assert!(topic_info("/t", "std_msgs/msg/String").is_none());
        for (name, ty) in DEFAULT_TOPICS {
            assert_eq!(known_type_of(name), Some(*ty), "{name}");
        }
    }

    #[test]
    fn receive_period_is_a_small_part_of_the_chunk_bound() {
        assert_eq!(receive_period(Duration::from_secs(1)), RECEIVE_PERIOD);
        assert_eq!(receive_period(Duration::from_millis(100)), Duration::from_millis(25));
        for ms in [1, 7, 199, 200, 201, 1000, 3_600_000] {
            let chunk = Duration::from_millis(ms);
            let p = receive_period(chunk);
            assert!(p > Duration::ZERO && p <= chunk / 4 && p <= RECEIVE_PERIOD, "{ms} ms: {p:?}");
        }
    }

    #[test]
    fn default_bag_name_has_date_and_time() {
        let name = default_bag_name(SystemTime::now());
        let digits: Vec<&str> = name.strip_prefix("feed_").unwrap().split('_').collect();
        assert_eq!(digits.len(), 2, "{name}");
        assert_eq!(digits[0].len(), 8, "{name}");
        assert_eq!(digits[1].len(), 6, "{name}");
        assert!(digits.iter().all(|d| d.chars().all(|c| c.is_ascii_digit())), "{name}");
    }

    #[test]
    fn offered_qos_of_rosout_is_transient_local() {
        assert_eq!(offered_qos(Log::TYPE_NAME).durability, Durability::TransientLocal);
        assert_eq!(offered_qos(JointState::TYPE_NAME), QosProfile::default());
        assert_eq!(offered_qos(Clock::TYPE_NAME).depth, 1);
    }
}
