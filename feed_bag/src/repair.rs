//! Repair: a killed writer leaves its last file without summary and footer. Rewrite such
//! files into valid, indexed MCAP holding every intact message, then regenerate metadata.yaml.
use crate::metadata::{BagMetadata, TopicMetadata};
use crate::reader::BagReader;
use crate::scan::{Item, LinearFile};
use crate::writer::build_metadata;
use crate::BagError;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// One rewritten file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RepairedFile {
    pub path: PathBuf,
    pub messages_recovered: u64,
    pub bytes_before: u64,
    pub bytes_after: u64,
    /// Why the original ended early.
    pub tear: String,
}

/// What [`repair`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RepairReport {
    pub path: PathBuf,
    pub repaired_files: Vec<RepairedFile>,
    /// metadata.yaml was (re)written (bag directories only).
    pub metadata_written: bool,
    pub message_count: u64,
}

impl RepairReport {
    /// True if the bag was already whole.
    pub fn nothing_to_do(&self) -> bool {
        self.repaired_files.is_empty() && !self.metadata_written
    }
}

/// Repairs the bag directory or bare .mcap at `path`.
///
/// Every file is scanned first; a file that is not MCAP is an error and nothing is changed.
/// Torn files are rewritten next to themselves and renamed over the original only once all
/// rewrites succeeded. metadata.yaml is regenerated when a file was rewritten or when it is
/// missing or does not match the files.
pub fn repair(path: &Path) -> Result<RepairReport, BagError> {
    let reader = BagReader::open(path)?;
    let regenerated = regenerate_metadata(&reader);
    let torn: Vec<_> = reader.files().into_iter().filter(|f| !f.intact).cloned().collect();

    let mut staged: Vec<(PathBuf, PathBuf, RepairedFile)> = Vec::new();
    for f in &torn {
        let tmp = f.path.with_extension("mcap.repair-tmp");
        match rewrite(&f.path, f.size_bytes, &tmp, &regenerated) {
            Ok(n) => {
                let after = std::fs::metadata(&tmp).map_err(|e| BagError::io(&tmp, e))?.len();
                let rf = RepairedFile {
                    path: f.path.clone(),
                    messages_recovered: n,
                    bytes_before: f.size_bytes,
                    bytes_after: after,
                    tear: f.tear.clone().unwrap_or_default(),
                };
                staged.push((tmp, f.path.clone(), rf));
            }
            Err(e) => {
                // Leave the bag exactly as it was.
                let _ = std::fs::remove_file(&tmp);
                for (t, _, _) in &staged {
                    let _ = std::fs::remove_file(t);
                }
                return Err(e);
            }
        }
    }
    let mut repaired_files = Vec::with_capacity(staged.len());
    for (tmp, dest, rf) in staged {
        std::fs::rename(&tmp, &dest).map_err(|e| BagError::io(&dest, e))?;
        repaired_files.push(rf);
    }
    let mut metadata_written = false;
    if reader.is_dir() {
        let stale = reader.metadata() != Some(&regenerated);
        if !repaired_files.is_empty() || stale {
            regenerated.write_dir(reader.root())?;
            metadata_written = true;
        }
    }
    Ok(RepairReport {
        path: path.to_path_buf(),
        repaired_files,
        metadata_written,
        message_count: regenerated.message_count,
    })
}

/// Writes metadata.yaml for what the files of the bag directory `dir` hold readably, without
/// rewriting them (which needs space): what a recorder stopped by a full disk leaves. The torn
/// file stays as it is; `feed_bag repair` makes it indexed once there is room.
pub fn describe_saved(dir: &Path) -> Result<BagMetadata, BagError> {
    let reader = BagReader::open(dir)?;
    let meta = regenerate_metadata(&reader);
    meta.write_dir(dir)?;
    Ok(meta)
}

/// metadata.yaml as it should be for the readable content of the files.
fn regenerate_metadata(reader: &BagReader) -> BagMetadata {
    let topics = reader.topics().iter().map(|t| TopicMetadata {
        name: t.name.clone(),
        type_name: t.type_name.clone(),
        serialization_format: "cdr".into(),
        offered_qos_profiles: t.offered_qos_profiles.clone(),
        type_description_hash: t.type_hash.clone(),
        message_count: t.message_count,
    });
    let files = reader.files().iter().map(|f| f.file_metadata()).collect();
    build_metadata(topics, files)
}

/// Copies the intact part of `src` into a new valid file `dst`; returns the message count.
fn rewrite(src: &Path, len: u64, dst: &Path, meta: &BagMetadata) -> Result<u64, BagError> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(dst)
        .map_err(|e| BagError::io(dst, e))?;
    let opts = mcap::WriteOptions::new()
        .profile("ros2")
        .library(format!("feed_bag/{} repair {}", env!("CARGO_PKG_VERSION"), mcap::LIBRARY_IDENTIFIER))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0);
    let mut out = opts.create(BufWriter::new(file)).map_err(|e| BagError::mcap(dst, e))?;
    let mut lf = LinearFile::open(src, len)?;
    let mut n = 0u64;
    // Keep the original ids, so the repaired file describes its channels exactly as before.
    while let Some(item) = lf.next_item()? {
        match item {
            Item::Schema { id, name, encoding, data } => {
                out.add_schema_with_id(id, &name, &encoding, &data).map_err(|e| BagError::mcap(dst, e))?;
            }
            Item::Channel(c) => {
                out.add_channel_with_id(c.id, c.schema_id, &c.topic, &c.message_encoding, &c.metadata)
                    .map_err(|e| BagError::mcap(dst, e))?;
            }
            Item::Message { header, data } => {
                out.write_to_known_channel(&header, &data).map_err(|e| BagError::mcap(dst, e))?;
                n += 1;
            }
        }
    }
    let record = mcap::records::Metadata {
        name: "rosbag2".into(),
        metadata: BTreeMap::from([("serialized_metadata".to_string(), meta.to_yaml())]),
    };
    out.write_metadata(&record).map_err(|e| BagError::mcap(dst, e))?;
    out.finish().map_err(|e| BagError::mcap(dst, e))?;
    let file = out.into_inner().into_inner().map_err(|e| BagError::io(dst, e.into_error()))?;
    file.sync_all().map_err(|e| BagError::io(dst, e))?;
    Ok(n)
}
