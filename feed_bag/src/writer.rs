//! The bag writer: raw CDR in, a rosbag2-compatible MCAP bag directory out.
//!
//! The core API takes topic descriptions as plain strings and messages as CDR bytes, so it does
//! not depend on how messages are generated (see `typed` for the `RosMessage` convenience).
use crate::metadata::{BagMetadata, FileMetadata, TopicMetadata, METADATA_VERSION, ROS_DISTRO};
use crate::{qos_profiles_to_yaml, BagError, QosProfile};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Chunk compression. rosbag2's MCAP plugin compresses per chunk, never per message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagCompression {
    Zstd,
    None,
}

/// How the writer cuts chunks and files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagOptions {
    /// A chunk is closed (written and fsynced) once it spans this much log time, so a killed
    /// writer loses at most this much data. Default 1 s; at least [`MIN_CHUNK_MAX_DURATION`].
    pub chunk_max_duration: Duration,
    /// A chunk is closed once it holds this many uncompressed bytes. Default 1 MiB.
    pub chunk_size: u64,
    /// Start a new file once the current one has this many bytes on disk (checked at chunk
    /// boundaries, like rosbag2: a file may exceed it by up to one chunk).
    pub split_max_bytes: Option<u64>,
    /// Start a new file once the current one spans this much log time.
    pub split_max_duration: Option<Duration>,
    pub compression: BagCompression,
    /// zstd level; 0 means zstd's default (3).
    pub compression_level: u32,
}

/// The shortest chunk bound: every closed chunk costs an fsync, and the recorder's timers
/// (a quarter of the bound) must stay well above zero.
pub const MIN_CHUNK_MAX_DURATION: Duration = Duration::from_millis(1);

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            chunk_max_duration: Duration::from_secs(1),
            chunk_size: 1024 * 1024,
            split_max_bytes: None,
            split_max_duration: None,
            compression: BagCompression::Zstd,
            compression_level: 0,
        }
    }
}

impl BagOptions {
    fn validate(&self) -> Result<(), BagError> {
        let bad = |reason: &str| Err(BagError::BadOptions { reason: reason.into() });
        if self.chunk_max_duration < MIN_CHUNK_MAX_DURATION {
            return bad("chunk_max_duration must be at least 1 ms (each closed chunk is fsynced)");
        }
        if self.chunk_size == 0 {
            return bad("chunk_size must be > 0");
        }
        if self.split_max_bytes == Some(0) {
            return bad("split_max_bytes must be > 0 (or None)");
        }
        if self.split_max_duration.is_some_and(|d| d.is_zero()) {
            return bad("split_max_duration must be > 0 (or None)");
        }
        Ok(())
    }
}

/// A topic as rosbag2 records it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Fully qualified name, e.g. `/feed/joint_states`.
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// The ros2msg schema: the type's .msg text, then its dependencies, each after a line of
    /// 80 `=` and a line `MSG: pkg/Type`.
    pub schema_text: String,
    /// `RIHS01_<64 hex>`; empty if unknown.
    pub type_hash: String,
    pub qos: QosProfile,
}

/// Handle returned by [`BagWriter::add_topic`]; indexes the writer's topic table, so writing
/// does no name lookup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(pub(crate) usize);

impl TopicId {
    pub fn index(self) -> usize {
        self.0
    }
}

struct TopicState {
    info: TopicInfo,
    channel_metadata: BTreeMap<String, String>,
    qos_yaml: String,
    count: u64,
}

/// One open .mcap file of the bag.
struct OpenFile {
    mcap: mcap::Writer<BufWriter<File>>,
    /// A second handle on the same file, to ask its size without a path lookup.
    probe: File,
    rel: String,
    path: PathBuf,
    /// MCAP channel id per topic index.
    channels: Vec<u16>,
    first: Option<u64>,
    last: u64,
    count: u64,
    chunk_first: Option<u64>,
    chunk_bytes: u64,
    /// File size on disk after the last closed chunk.
    closed_bytes: u64,
}

/// Bytes a message record adds to a chunk besides its payload: opcode, length, channel id,
/// sequence, log time, publish time.
const MESSAGE_RECORD_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

impl OpenFile {
    /// Closes the current chunk and hands it to the OS, so a SIGKILL after this loses nothing
    /// written so far.
    fn close_chunk(&mut self) -> Result<(), BagError> {
        self.mcap.flush().map_err(|e| BagError::mcap(&self.path, e))?;
        // On disk, not only in the page cache: a power cut loses at most the open chunk too
        // (cost measured in the README's recorder section).
        self.probe.sync_data().map_err(|e| BagError::io(&self.path, e))?;
        self.chunk_first = None;
        self.chunk_bytes = 0;
        self.closed_bytes = self.probe.metadata().map_err(|e| BagError::io(&self.path, e))?.len();
        Ok(())
    }

    fn file_metadata(&self) -> FileMetadata {
        let first = self.first.unwrap_or(0);
        FileMetadata {
            path: self.rel.clone(),
            starting_time_ns: first,
            duration_ns: self.last.saturating_sub(first),
            message_count: self.count,
        }
    }
}

/// Writes a rosbag2-compatible MCAP bag: `<dir>/<dirname>_N.mcap` plus `metadata.yaml`.
///
/// Call [`finish`](Self::finish) to write the summaries and metadata and see errors. Dropping
/// an unfinished writer finishes it best-effort and ignores errors.
pub struct BagWriter {
    dir: PathBuf,
    name: String,
    options: BagOptions,
    /// Effective chunk size: never more than the split size, so a file overshoots by less
    /// than one chunk.
    chunk_size: u64,
    chunk_max_duration_ns: u64,
    split_max_duration_ns: Option<u64>,
    topics: Vec<TopicState>,
    file: Option<OpenFile>,
    closed_files: Vec<FileMetadata>,
    next_file_index: usize,
    finished: bool,
    /// Reused serialization buffer of `write_msg`.
    pub(crate) scratch: Vec<u8>,
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn validate_topic(info: &TopicInfo) -> Result<(), BagError> {
    let bad = |reason: &str| {
        Err(BagError::InvalidTopic { topic: info.name.clone(), reason: reason.into() })
    };
    if !info.name.starts_with('/') || info.name.len() < 2 {
        return bad("a recorded topic name must be fully qualified (start with `/`)");
    }
    if info.name.chars().any(|c| c.is_whitespace()) {
        return bad("topic names contain no whitespace");
    }
    let parts: Vec<&str> = info.type_name.split('/').collect();
    if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
        return bad("type name must look like `pkg/msg/Type`");
    }
    Ok(())
}

impl BagWriter {
    /// Creates the bag directory `dir` (it must not exist, or be empty) and its first file.
    pub fn create(dir: &Path, options: BagOptions) -> Result<BagWriter, BagError> {
        options.validate()?;
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| BagError::BadOptions {
                reason: format!("bag path {} must end in a UTF-8 directory name", dir.display()),
            })?
            .to_string();
        match std::fs::read_dir(dir) {
            Ok(mut entries) => {
                if entries.next().is_some() {
                    return Err(BagError::AlreadyExists { path: dir.to_path_buf() });
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
            }
            // A plain file (or something unreadable) in the way: never overwrite it.
            Err(_) if dir.exists() => {
                return Err(BagError::AlreadyExists { path: dir.to_path_buf() })
            }
            Err(e) => return Err(BagError::io(dir, e)),
        }
        let chunk_size = match options.split_max_bytes {
            Some(s) => options.chunk_size.min(s),
            None => options.chunk_size,
        };
        let mut w = BagWriter {
            dir: dir.to_path_buf(),
            name,
            chunk_size,
            chunk_max_duration_ns: duration_ns(options.chunk_max_duration),
            split_max_duration_ns: options.split_max_duration.map(duration_ns),
            options,
            topics: Vec::new(),
            file: None,
            closed_files: Vec::new(),
            next_file_index: 0,
            finished: false,
            scratch: Vec::new(),
        };
        w.open_next_file()?;
        Ok(w)
    }

    /// The bag directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Registers a topic (in the current file and every later split file). Adding the same
    /// topic again with identical info returns the same id.
    pub fn add_topic(&mut self, info: TopicInfo) -> Result<TopicId, BagError> {
        if self.finished {
            return Err(BagError::Closed);
        }
        validate_topic(&info)?;
        if let Some(i) = self.topics.iter().position(|t| t.info.name == info.name) {
            if self.topics[i].info == info {
                return Ok(TopicId(i));
            }
            return Err(BagError::ConflictingTopic { topic: info.name });
        }
        let qos_yaml = qos_profiles_to_yaml(&[info.qos]);
        let mut channel_metadata = BTreeMap::new();
        channel_metadata.insert("offered_qos_profiles".to_string(), qos_yaml.clone());
        channel_metadata.insert("topic_type_hash".to_string(), info.type_hash.clone());
        let state = TopicState { info, channel_metadata, qos_yaml, count: 0 };
        if let Some(f) = self.file.as_mut() {
            let id = register(f, &state)?;
            f.channels.push(id);
        }
        self.topics.push(state);
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Writes one message. `cdr` is the serialized message including its 4-byte encapsulation
    /// header. publish_time is set to log_time and sequence to 0, as rosbag2 does.
    pub fn write(&mut self, topic: TopicId, log_time_ns: u64, cdr: &[u8]) -> Result<(), BagError> {
        let Some(t) = self.topics.get(topic.0) else {
            return Err(BagError::UnknownTopic(topic.0));
        };
        if cdr.len() < 4 || cdr[0] != 0 {
            return Err(BagError::NotCdr { topic: t.info.name.clone(), len: cdr.len() });
        }
        if self.should_split(log_time_ns) {
            self.roll()?;
        }
        let f = self.file.as_mut().ok_or(BagError::Closed)?;
        if let Some(first) = f.chunk_first {
            if log_time_ns.saturating_sub(first) >= self.chunk_max_duration_ns {
                f.close_chunk()?;
            }
        }
        let header = mcap::records::MessageHeader {
            channel_id: f.channels[topic.0],
            sequence: 0,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        f.mcap.write_to_known_channel(&header, cdr).map_err(|e| BagError::mcap(&f.path, e))?;
        f.chunk_first = Some(f.chunk_first.map_or(log_time_ns, |c| c.min(log_time_ns)));
        f.chunk_bytes += MESSAGE_RECORD_OVERHEAD + cdr.len() as u64;
        f.first = Some(f.first.map_or(log_time_ns, |c| c.min(log_time_ns)));
        f.last = f.last.max(log_time_ns);
        f.count += 1;
        self.topics[topic.0].count += 1;
        if f.chunk_bytes >= self.chunk_size {
            f.close_chunk()?;
        }
        Ok(())
    }

    /// Closes the current chunk now and hands it to the OS. A recorder calls this when its
    /// topics go quiet, since the time bound is only checked when a message arrives.
    pub fn flush(&mut self) -> Result<(), BagError> {
        match self.file.as_mut() {
            Some(f) if f.chunk_first.is_some() => f.close_chunk(),
            _ => Ok(()),
        }
    }

    pub(crate) fn topic_type(&self, topic: TopicId) -> Result<&str, BagError> {
        self.topics.get(topic.0).map(|t| t.info.type_name.as_str()).ok_or(BagError::UnknownTopic(topic.0))
    }

    pub(crate) fn topic_name(&self, topic: TopicId) -> Result<&str, BagError> {
        self.topics.get(topic.0).map(|t| t.info.name.as_str()).ok_or(BagError::UnknownTopic(topic.0))
    }

    /// The topics added so far, by id.
    pub fn topics(&self) -> impl Iterator<Item = (TopicId, &TopicInfo)> {
        self.topics.iter().enumerate().map(|(i, t)| (TopicId(i), &t.info))
    }

    /// Messages written so far, all files.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    /// The bag's metadata as it stands now (what metadata.yaml would say).
    pub fn metadata(&self) -> BagMetadata {
        let mut files = self.closed_files.clone();
        if let Some(f) = &self.file {
            files.push(f.file_metadata());
        }
        build_metadata(
            self.topics.iter().map(|t| TopicMetadata {
                name: t.info.name.clone(),
                type_name: t.info.type_name.clone(),
                serialization_format: "cdr".into(),
                offered_qos_profiles: t.qos_yaml.clone(),
                type_description_hash: t.info.type_hash.clone(),
                message_count: t.count,
            }),
            files,
        )
    }

    /// Closes the last file (summary, footer) and writes metadata.yaml.
    pub fn finish(mut self) -> Result<BagMetadata, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<BagMetadata, BagError> {
        if self.finished {
            return Err(BagError::Closed);
        }
        self.finished = true;
        self.close_file()?;
        let meta = self.metadata();
        meta.write_dir(&self.dir)?;
        Ok(meta)
    }

    fn should_split(&self, log_time_ns: u64) -> bool {
        let Some(f) = &self.file else { return false };
        let Some(first) = f.first else { return false };
        self.options.split_max_bytes.is_some_and(|max| f.closed_bytes >= max)
            || self.split_max_duration_ns.is_some_and(|max| log_time_ns.saturating_sub(first) >= max)
    }

    /// Closes the current file, rewrites metadata.yaml, opens the next file.
    fn roll(&mut self) -> Result<(), BagError> {
        self.close_file()?;
        self.metadata().write_dir(&self.dir)?;
        self.open_next_file()
    }

    fn close_file(&mut self) -> Result<(), BagError> {
        // The whole-bag description as of this file's end, for rosbag2 readers that take the
        // file without its directory (it tells them the QoS strings are version 9).
        let meta = self.metadata();
        let Some(mut f) = self.file.take() else { return Ok(()) };
        let record = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), meta.to_yaml())]),
        };
        f.mcap.write_metadata(&record).map_err(|e| BagError::mcap(&f.path, e))?;
        f.mcap.finish().map_err(|e| BagError::mcap(&f.path, e))?;
        let done = f.file_metadata();
        let file = f.mcap.into_inner().into_inner().map_err(|e| BagError::io(&f.path, e.into_error()))?;
        // The file is complete only once it is on disk; a split is a natural point to pay that.
        file.sync_all().map_err(|e| BagError::io(&f.path, e))?;
        self.closed_files.push(done);
        Ok(())
    }

    fn open_next_file(&mut self) -> Result<(), BagError> {
        let rel = format!("{}_{}.mcap", self.name, self.next_file_index);
        let path = self.dir.join(&rel);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| BagError::io(&path, e))?;
        let probe = file.try_clone().map_err(|e| BagError::io(&path, e))?;
        let compression = match self.options.compression {
            BagCompression::Zstd => Some(mcap::Compression::Zstd),
            BagCompression::None => None,
        };
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("feed_bag/{} {}", env!("CARGO_PKG_VERSION"), mcap::LIBRARY_IDENTIFIER))
            .compression(compression)
            .compression_level(self.options.compression_level)
            // One core: the recorder shares the machine with the control loop.
            .compression_threads(0)
            // We close chunks ourselves (time and size) so every close is also flushed.
            .chunk_size(None);
        let mcap = opts
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|e| BagError::mcap(&path, e))?;
        let mut f = OpenFile {
            mcap,
            probe,
            rel,
            path,
            channels: Vec::with_capacity(self.topics.len()),
            first: None,
            last: 0,
            count: 0,
            chunk_first: None,
            chunk_bytes: 0,
            closed_bytes: 0,
        };
        for t in &self.topics {
            let id = register(&mut f, t)?;
            f.channels.push(id);
        }
        self.next_file_index += 1;
        self.file = Some(f);
        Ok(())
    }
}

fn register(f: &mut OpenFile, t: &TopicState) -> Result<u16, BagError> {
    let schema = f
        .mcap
        .add_schema(&t.info.type_name, "ros2msg", t.info.schema_text.as_bytes())
        .map_err(|e| BagError::mcap(&f.path, e))?;
    f.mcap
        .add_channel(schema, &t.info.name, "cdr", &t.channel_metadata)
        .map_err(|e| BagError::mcap(&f.path, e))
}

/// Bag-level metadata from per-topic counts and the file list.
pub(crate) fn build_metadata(
    topics: impl Iterator<Item = TopicMetadata>,
    files: Vec<FileMetadata>,
) -> BagMetadata {
    let topics: Vec<TopicMetadata> = topics.collect();
    let with_msgs = files.iter().filter(|f| f.message_count > 0);
    let start = with_msgs.clone().map(|f| f.starting_time_ns).min();
    let end = with_msgs.map(|f| f.starting_time_ns + f.duration_ns).max();
    BagMetadata {
        version: METADATA_VERSION,
        storage_identifier: "mcap".into(),
        starting_time_ns: start.unwrap_or(0),
        duration_ns: match (start, end) {
            (Some(s), Some(e)) => e - s,
            _ => 0,
        },
        message_count: topics.iter().map(|t| t.message_count).sum(),
        topics,
        files,
        ros_distro: ROS_DISTRO.into(),
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if !self.finished {
            // Best effort: Drop cannot report errors, and must not panic.
            let _ = self.finish_inner();
        }
    }
}
