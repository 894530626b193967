//! The bag reader: a bag directory or a bare .mcap, intact or torn by a killed writer.
use crate::metadata::{BagMetadata, FileMetadata};
use crate::scan::{self, ChannelNames, IndexedFile, Item, LinearFile};
use crate::{qos_profiles_from_yaml, BagError, QosProfile};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A topic found in the bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopic {
    pub name: String,
    pub type_name: String,
    /// The schema encoding (`ros2msg` for rosbag2 bags).
    pub schema_encoding: String,
    pub schema_text: String,
    pub type_hash: String,
    /// rosbag2's `offered_qos_profiles` YAML string, as stored.
    pub offered_qos_profiles: String,
    /// The parsed profiles; empty if the string is empty or not understood.
    pub qos: Vec<QosProfile>,
    pub message_count: u64,
}

/// One message: topic and type are shared with every message of the channel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    pub topic: Arc<str>,
    pub type_name: Arc<str>,
    pub log_time_ns: u64,
    /// CDR with its 4-byte encapsulation header.
    pub data: Vec<u8>,
}

/// What opening found in one file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileStatus {
    pub path: PathBuf,
    /// Name relative to the bag directory (the file name for a bare file).
    pub relative_path: String,
    pub size_bytes: u64,
    /// Summary and footer present.
    pub intact: bool,
    /// Where and why a torn file ends, if it is torn.
    pub tear: Option<String>,
    pub message_count: u64,
    /// Log time of the first and last readable message.
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
}

impl FileStatus {
    pub(crate) fn file_metadata(&self) -> FileMetadata {
        let start = self.start_ns.unwrap_or(0);
        FileMetadata {
            path: self.relative_path.clone(),
            starting_time_ns: start,
            duration_ns: self.end_ns.unwrap_or(start).saturating_sub(start),
            message_count: self.message_count,
        }
    }
}

/// Per file: how to read its messages, and its channels.
struct FileEntry {
    status: FileStatus,
    summary: Option<mcap::Summary>,
    channels: HashMap<u16, ChannelNames>,
}

/// Opens a bag for reading. Everything that can be checked is checked in [`open`](Self::open);
/// iterating then only does I/O.
pub struct BagReader {
    root: PathBuf,
    is_dir: bool,
    metadata: Option<BagMetadata>,
    topics: Vec<BagTopic>,
    files: Vec<FileEntry>,
}

/// `name_12.mcap` sorts after `name_2.mcap`: by the numeric suffix, then by name.
fn split_index(name: &str) -> (u64, String) {
    let stem = name.strip_suffix(".mcap").unwrap_or(name);
    let idx = stem.rsplit('_').next().and_then(|s| s.parse().ok()).unwrap_or(u64::MAX);
    (idx, name.to_string())
}

fn list_files(dir: &Path, metadata: Option<&BagMetadata>) -> Result<Vec<String>, BagError> {
    let mut listed: Vec<String> = Vec::new();
    if let Some(m) = metadata {
        for f in &m.files {
            if !dir.join(&f.path).is_file() {
                return Err(BagError::MissingFile { path: dir.join(&f.path) });
            }
            listed.push(f.path.clone());
        }
    }
    // A killed writer leaves files that metadata.yaml (written at each split) does not list yet.
    let mut extra = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))? {
        let entry = entry.map_err(|e| BagError::io(dir, e))?;
        let Ok(name) = entry.file_name().into_string() else { continue };
        if name.ends_with(".mcap") && entry.path().is_file() && !listed.contains(&name) {
            extra.push(name);
        }
    }
    extra.sort_by_key(|n| split_index(n));
    listed.extend(extra);
    Ok(listed)
}

impl BagReader {
    /// Opens a bag directory (with or without metadata.yaml) or a bare .mcap file.
    pub fn open(path: &Path) -> Result<BagReader, BagError> {
        let meta = std::fs::metadata(path).map_err(|e| BagError::io(path, e))?;
        let (root, is_dir, metadata, names) = if meta.is_dir() {
            let metadata = BagMetadata::read_dir(path)?;
            let names = list_files(path, metadata.as_ref())?;
            (path.to_path_buf(), true, metadata, names)
        } else {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let parent = path.parent().unwrap_or(Path::new(".")).to_path_buf();
            (parent, false, None, vec![name])
        };
        if names.is_empty() {
            return Err(BagError::NoFiles { path: path.to_path_buf() });
        }
        let mut files = Vec::with_capacity(names.len());
        let mut topics: Vec<BagTopic> = Vec::new();
        for name in names {
            let fpath = root.join(&name);
            let (entry, file_topics) = scan_file(&fpath, name)?;
            for (t, count) in file_topics {
                match topics.iter_mut().find(|x| x.name == t.name) {
                    Some(x) => x.message_count += count,
                    None => topics.push(BagTopic { message_count: count, ..t }),
                }
            }
            files.push(entry);
        }
        Ok(BagReader { root: if is_dir { path.to_path_buf() } else { root }, is_dir, metadata, topics, files })
    }

    /// The bag directory, or the directory holding the bare file.
    pub fn root(&self) -> &Path {
        &self.root
    }
    pub fn is_dir(&self) -> bool {
        self.is_dir
    }
    /// metadata.yaml as found (None for a bare file or a directory without one).
    pub fn metadata(&self) -> Option<&BagMetadata> {
        self.metadata.as_ref()
    }
    pub fn topics(&self) -> &[BagTopic] {
        &self.topics
    }
    pub fn files(&self) -> Vec<&FileStatus> {
        self.files.iter().map(|f| &f.status).collect()
    }
    /// Readable messages, all files.
    pub fn message_count(&self) -> u64 {
        self.files.iter().map(|f| f.status.message_count).sum()
    }
    /// True if some file lacks its summary (a killed writer): `repair` fixes it.
    pub fn needs_repair(&self) -> bool {
        self.files.iter().any(|f| !f.status.intact)
    }

    /// All readable messages in log-time order across files (ties: earlier file first). Intact
    /// files are read through their indexes in log-time order; a torn file is read in file
    /// order, which is log-time order for a writer fed by one monotonic clock, and ends
    /// cleanly at its tear.
    pub fn messages(&self) -> Result<Messages, BagError> {
        let mut sources = Vec::with_capacity(self.files.len());
        for f in &self.files {
            let source = match &f.summary {
                Some(s) => Source::Indexed(IndexedFile::open(&f.status.path, s)?),
                None => Source::Linear(LinearFile::open(&f.status.path, f.status.size_bytes)?),
            };
            sources.push(SourceState { source, channels: f.channels.clone(), head: None, done: false });
        }
        Ok(Messages { sources, failed: false })
    }
}

/// Reads what one file holds: topics with counts, time bounds, and whether it is torn.
fn scan_file(path: &Path, rel: String) -> Result<(FileEntry, Vec<(BagTopic, u64)>), BagError> {
    let size = scan::check_magic(path)?;
    let summary = scan::read_summary(path, size)?;
    let mut channels: HashMap<u16, ChannelNames> = HashMap::new();
    let mut topics: Vec<(BagTopic, u64)> = Vec::new();
    let topic_of = |c: &mcap::records::Channel, schema: Option<(&str, &str, &[u8])>| BagTopic {
        name: c.topic.clone(),
        type_name: schema.map(|s| s.0.to_string()).unwrap_or_default(),
        schema_encoding: schema.map(|s| s.1.to_string()).unwrap_or_default(),
        schema_text: schema.map(|s| String::from_utf8_lossy(s.2).into_owned()).unwrap_or_default(),
        type_hash: c.metadata.get("topic_type_hash").cloned().unwrap_or_default(),
        offered_qos_profiles: c.metadata.get("offered_qos_profiles").cloned().unwrap_or_default(),
        qos: c
            .metadata
            .get("offered_qos_profiles")
            .and_then(|q| qos_profiles_from_yaml(q).ok())
            .unwrap_or_default(),
        message_count: 0,
    };
    let status = if let Some(s) = &summary {
        let stats = s.stats.as_ref().expect("read_summary keeps only summaries with statistics");
        let mut ids: Vec<&u16> = s.channels.keys().collect();
        ids.sort();
        for id in ids {
            let c = &s.channels[id];
            let rec = mcap::records::Channel {
                id: c.id,
                schema_id: c.schema.as_ref().map_or(0, |s| s.id),
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                metadata: c.metadata.clone(),
            };
            let schema = c.schema.as_ref().map(|s| (s.name.as_str(), s.encoding.as_str(), &s.data[..]));
            let t = topic_of(&rec, schema);
            channels.insert(c.id, (Arc::from(t.name.as_str()), Arc::from(t.type_name.as_str())));
            topics.push((t, stats.channel_message_counts.get(id).copied().unwrap_or(0)));
        }
        let n = stats.message_count;
        FileStatus {
            path: path.to_path_buf(),
            relative_path: rel,
            size_bytes: size,
            intact: true,
            tear: None,
            message_count: n,
            start_ns: (n > 0).then_some(stats.message_start_time),
            end_ns: (n > 0).then_some(stats.message_end_time),
        }
    } else {
        let mut lf = LinearFile::open(path, size)?;
        let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
        let mut counts: HashMap<u16, u64> = HashMap::new();
        let mut order: Vec<u16> = Vec::new();
        let mut chans: HashMap<u16, mcap::records::Channel> = HashMap::new();
        let (mut n, mut start, mut end) = (0u64, None::<u64>, None::<u64>);
        while let Some(item) = lf.next_item()? {
            match item {
                Item::Schema { id, name, encoding, data } => {
                    schemas.insert(id, (name, encoding, data));
                }
                Item::Channel(c) => {
                    if !chans.contains_key(&c.id) {
                        order.push(c.id);
                    }
                    chans.insert(c.id, c);
                }
                Item::Message { header, .. } => {
                    if !chans.contains_key(&header.channel_id) {
                        // A message on an unknown channel means the file is damaged, not torn.
                        return Err(BagError::NotMcap {
                            path: path.into(),
                            reason: format!("message on undeclared channel {}", header.channel_id),
                        });
                    }
                    *counts.entry(header.channel_id).or_default() += 1;
                    n += 1;
                    start = Some(start.map_or(header.log_time, |s: u64| s.min(header.log_time)));
                    end = Some(end.map_or(header.log_time, |e: u64| e.max(header.log_time)));
                }
            }
        }
        for id in order {
            let c = &chans[&id];
            let schema = schemas.get(&c.schema_id).map(|s| (s.0.as_str(), s.1.as_str(), &s.2[..]));
            let t = topic_of(c, schema);
            channels.insert(id, (Arc::from(t.name.as_str()), Arc::from(t.type_name.as_str())));
            topics.push((t, counts.get(&id).copied().unwrap_or(0)));
        }
        FileStatus {
            path: path.to_path_buf(),
            relative_path: rel,
            size_bytes: size,
            intact: false,
            tear: Some(lf.tear.clone().unwrap_or_else(|| "no summary or footer".into())),
            message_count: n,
            start_ns: start,
            end_ns: end,
        }
    };
    Ok((FileEntry { status, summary, channels }, topics))
}

enum Source {
    Indexed(IndexedFile),
    /// A torn file; its channels are all known from the scan in `open`.
    Linear(LinearFile),
}

struct SourceState {
    source: Source,
    channels: HashMap<u16, ChannelNames>,
    head: Option<BagMessage>,
    done: bool,
}

impl SourceState {
    fn fill(&mut self) -> Result<(), BagError> {
        if self.head.is_some() || self.done {
            return Ok(());
        }
        let names = |channels: &HashMap<u16, ChannelNames>, id: u16| {
            channels.get(&id).cloned().unwrap_or_else(|| (Arc::from(""), Arc::from("")))
        };
        let channels = &self.channels;
        let msg = match &mut self.source {
            Source::Indexed(f) => {
                f.next_with(|h, data| {
                    let (topic, type_name) = names(channels, h.channel_id);
                    BagMessage { topic, type_name, log_time_ns: h.log_time, data: data.to_vec() }
                })?
            }
            Source::Linear(f) => loop {
                match f.next_item()? {
                    None => break None,
                    Some(Item::Message { header, data }) => {
                        let (topic, type_name) = names(channels, header.channel_id);
                        break Some(BagMessage { topic, type_name, log_time_ns: header.log_time, data });
                    }
                    Some(_) => {}
                }
            },
        };
        match msg {
            Some(m) => self.head = Some(m),
            None => self.done = true,
        }
        Ok(())
    }
}

/// Iterator over a bag's messages; see [`BagReader::messages`].
pub struct Messages {
    sources: Vec<SourceState>,
    failed: bool,
}

impl Iterator for Messages {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let mut best: Option<(u64, usize)> = None;
        for (i, s) in self.sources.iter_mut().enumerate() {
            if let Err(e) = s.fill() {
                self.failed = true;
                return Some(Err(e));
            }
            if let Some(h) = &s.head {
                if best.is_none_or(|(t, _)| h.log_time_ns < t) {
                    best = Some((h.log_time_ns, i));
                }
            }
        }
        let (_, i) = best?;
        self.sources[i].head.take().map(Ok)
    }
}
