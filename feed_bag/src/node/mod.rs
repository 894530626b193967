//! The `feed_recorder` node (feature `node`): records topics as the raw CDR bytes that arrived,
//! without decoding and re-encoding them, into a rosbag2-compatible bag.
//!
//! Every feed node is laid out the same way (`feed_controller::node`, `feed_plant_sim::node` too):
//! - [`run`] (this file): start the shell from the parameter table, build the configuration,
//!   create the endpoints, run the loop, stop cleanly; the binary only calls it.
//! - [`params`]: the parameter table and the [`RecorderConfig`] checked whole from it.
//! - [`io`]: one reader per topic (reliable, keep-last [`SUBSCRIPTION_DEPTH`]) taking
//!   [`RawCdr`] through RustDDS's deserializer adapter, and the bag's description of each topic.
//! - the loop, in two threads:
//!   - [`receive`]: one tokio task takes what every reader holds each
//!     [`receive::receive_period`] and sends the batch of `(topic, receive time, bytes)` into a
//!     channel bounded to [`WRITER_QUEUE_BATCHES`], so receiving never waits for the disk and a
//!     slow disk costs dropped batches (counted, said), not unbounded memory; it also counts
//!     the samples missing from each publisher's sequence (keep-last overwrites, losses);
//!   - [`writer_thread`]: owns the [`BagWriter`]; it closes (and fsyncs) a chunk once it spans
//!     `chunk_max_duration_s` of log time, and also one receive period earlier than that on its
//!     own clock, so a SIGKILL loses at most `chunk_max_duration_s` of data: the open chunk and
//!     the batch not yet handed over (`feed_bag repair BAG` restores the rest).
//!
//! SIGINT/SIGTERM: the receive task goes on until every streaming topic delivered a sample its
//! publisher stamped at or after the signal (at most 2 s: a starved recorder receives late, and
//! would otherwise lose the last tenths of a second), the writer drains the channel,
//! writes the summary and metadata.yaml, and the node prints the bag's path.
//!
//! A full disk: the bag directory holds a small reserve file from the start; when a write fails
//! with "no space left on device" the recorder deletes it, writes metadata.yaml for what the
//! files hold readably ([`crate::describe_saved`]), and says where, what was saved and
//! how many received samples were lost.
//!
//! Log time is the receive time RustDDS stamps on each sample (system clock, ns since the
//! epoch); header stamps inside the messages are untouched.

pub mod io;
pub mod params;
pub mod receive;
pub mod writer_thread;

pub use io::{now_ns, offered_qos, topic_info, RawCdr, RawCdrAdapter, KNOWN_TYPES, SUBSCRIPTION_DEPTH};
pub use params::{default_bag_dir, default_bag_name, parse_topics, RecordedTopic, RecorderConfig, DEFAULT_TOPICS, PARAMS};
pub use receive::{receive_period, ReceiveReport, RECEIVE_PERIOD, WRITER_QUEUE_BATCHES};
pub use writer_thread::{spawn_writer, Item};

use crate::{BagError, BagMetadata, BagWriter};
use feed_ros::exit;
use receive::Receiver;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::SystemTime;

/// What a finished recording produced.
#[derive(Debug, Clone)]
pub struct Recording {
    pub path: PathBuf,
    pub metadata: BagMetadata,
    /// What the receive task saw: take errors and sequence gaps per topic, drops.
    pub received: ReceiveReport,
}

/// Bytes kept free in the bag directory for metadata.yaml when the disk fills up.
const RESERVE_BYTES: usize = 64 * 1024;
const RESERVE_FILE: &str = ".feed_recorder_reserve";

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
    #[error(
        "no space left on device writing {path}: {saved} message(s) saved in {dir} ({metadata}), \
         {lost} received message(s) lost (the open chunk and the queue); free space and run `feed_bag repair {dir}` to index the last file"
    )]
    DiskFull { path: PathBuf, dir: String, saved: u64, lost: u64, metadata: String },
}

impl RecorderError {
    /// [`exit::USAGE`] for what the user gave (arguments, parameters, an existing bag
    /// directory), [`exit::FAILURE`] otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            RecorderError::Config { .. } | RecorderError::Topic { .. } => exit::USAGE,
            RecorderError::Bag(BagError::AlreadyExists { .. }) => exit::USAGE,
            RecorderError::Start(e) => e.exit_code(),
            _ => exit::FAILURE,
        }
    }
}

/// Runs the node with `argv` (program name first) until SIGINT/SIGTERM and returns the process
/// exit code (errors are printed on stderr). Must be called inside a tokio runtime.
pub async fn run(argv: impl IntoIterator<Item = String>) -> i32 {
    match record(argv).await {
        Ok(_) => exit::OK,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// The node: parameters and names through [`feed_ros::NodeShell`], then records until SIGINT
/// or SIGTERM. Prints `recording <dir> (<n> topics)` once subscribed and `saved <dir> (...)`
/// at the end. Must run inside a tokio runtime.
pub async fn record(argv: impl IntoIterator<Item = String>) -> Result<Recording, RecorderError> {
    let shutdown = feed_ros::shutdown_signal().map_err(RecorderError::Signals)?;
    tokio::pin!(shutdown);
    let mut shell = feed_ros::NodeShell::start(&PARAMS, argv, params::validate)?;
    let logger = shell.logger();
    let config = RecorderConfig::from_params(&shell.params())?;

    let mut resolved: Vec<(RecordedTopic, String)> = Vec::with_capacity(config.topics.len());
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
    let reserve = dir.join(RESERVE_FILE);
    std::fs::write(&reserve, vec![0u8; RESERVE_BYTES]).map_err(|e| BagError::Io { path: reserve.clone(), source: e })?;
    let mut receivers = Vec::with_capacity(resolved.len());
    for (spec, full) in &resolved {
        let info = topic_info(full, spec.type_name).expect("parse_topics admits known types only");
        let id = writer.add_topic(info)?;
        let reader = io::raw_reader(&mut shell, &spec.name, spec.type_name)?;
        receivers.push(Receiver { name: full.clone(), id, reader });
    }

    // A sample waits up to one period in the receive task before the writer sees it, so the
    // writer closes its chunks one period early: what a SIGKILL loses stays within the bound.
    let (tx, rx) = mpsc::sync_channel::<Vec<Item>>(WRITER_QUEUE_BATCHES);
    let chunk_max = config.options.chunk_max_duration;
    let period = receive_period(chunk_max);
    let writer_thread = spawn_writer(writer, rx, chunk_max - period);
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let task = tokio::spawn(receive::receive(receivers, period, tx, stop_rx, logger.clone()));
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
    let received = task.await.unwrap_or_default();
    shell.shutdown().await;
    match received.catch_up {
        Some((waited, true)) => {
            logger.info(&format!("the streaming topics delivered what was published up to the stop within {} ms", waited.as_millis()))
        }
        Some((waited, false)) => logger.warn(&format!(
            "after {} ms some streaming topic had still not delivered a sample published at or after the stop; the bag ends before it",
            waited.as_millis()
        )),
        None => {}
    }
    for (name, n) in &received.take_errors {
        if *n > 0 {
            logger.warn(&format!("{name}: {n} sample(s) could not be taken"));
        }
    }
    for (name, n) in &received.sequence_gaps {
        if *n > 0 {
            logger.warn(&format!("{name}: {n} sample(s) missing from their publishers' sequences (keep-last overwrites or losses)"));
        }
    }
    if received.dropped > 0 {
        logger.warn(&format!("{} sample(s) dropped: the bag writer fell behind", received.dropped));
    }
    let joined = match early {
        Some(j) => j,
        None => writer_join.await,
    };
    let metadata = match joined {
        Ok(Ok(Ok(m))) => m,
        Ok(Ok(Err(e))) => {
            let Some(path) = e.no_space().map(Path::to_path_buf) else { return Err(e.into()) };
            return Err(disk_full(&dir, &reserve, path, &received));
        }
        _ => return Err(RecorderError::WriterPanicked),
    };
    let _ = std::fs::remove_file(&reserve);
    println!(
        "saved {} ({} messages on {} topics, {} file(s); {} dropped, {} missing from sequences)",
        dir.display(),
        metadata.message_count,
        metadata.topics.len(),
        metadata.files.len(),
        received.dropped,
        received.sequence_gaps.iter().map(|(_, n)| n).sum::<u64>()
    );
    Ok(Recording { path: dir, metadata, received })
}

/// After "no space left on device": frees the reserve, writes metadata.yaml for what the files
/// hold and counts what was lost.
fn disk_full(dir: &Path, reserve: &Path, path: PathBuf, received: &ReceiveReport) -> RecorderError {
    let _ = std::fs::remove_file(reserve);
    let (saved, metadata) = match crate::repair::describe_saved(dir) {
        Ok(m) => (m.message_count, "metadata.yaml written for them".to_string()),
        Err(e) => (0, format!("metadata.yaml could not be written: {e}")),
    };
    let lost = received.taken.saturating_sub(saved);
    RecorderError::DiskFull { path, dir: dir.display().to_string(), saved, lost, metadata }
}
