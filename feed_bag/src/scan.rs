//! Low-level file access shared by the reader and repair: the summary of an intact file, and
//! a linear record walk that stops cleanly where a killed writer tore the file.
use crate::BagError;
use mcap::records::{op, Record};
use mcap::sans_io::{
    IndexedReadEvent, IndexedReader, LinearReadEvent, LinearReader, LinearReaderOptions,
    SummaryReadEvent, SummaryReader,
};
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub(crate) fn open(path: &Path) -> Result<std::fs::File, BagError> {
    std::fs::File::open(path).map_err(|e| BagError::io(path, e))
}

/// Checks the start magic, so that a file that is not MCAP at all is a clear error rather than
/// "a bag torn at byte 0".
pub(crate) fn check_magic(path: &Path) -> Result<u64, BagError> {
    let mut f = open(path)?;
    let len = f.metadata().map_err(|e| BagError::io(path, e))?.len();
    let mut magic = [0u8; 8];
    if f.read_exact(&mut magic).is_err() || magic != mcap::MAGIC {
        return Err(BagError::NotMcap { path: path.into(), reason: "no MCAP magic at the start".into() });
    }
    Ok(len)
}

/// The summary of a file that was finished properly; `None` if the footer or summary is
/// missing or damaged (a torn file), in which case the caller walks it linearly.
pub(crate) fn read_summary(path: &Path, len: u64) -> Result<Option<mcap::Summary>, BagError> {
    let mut f = open(path)?;
    let mut reader = SummaryReader::new_with_options(
        mcap::sans_io::SummaryReaderOptions::default().with_file_size(len),
    );
    while let Some(event) = reader.next_event() {
        match event {
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let got = f.read(reader.insert(n)).map_err(|e| BagError::io(path, e))?;
                reader.notify_read(got);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let pos = f.seek(to).map_err(|e| BagError::io(path, e))?;
                reader.notify_seeked(pos);
            }
            Err(_) => return Ok(None),
        }
    }
    // A footer with no summary section (or no chunk indexes for a file that has chunks) cannot
    // drive the indexed reader; treat it like a torn file.
    Ok(reader.finish().filter(|s| s.stats.is_some()))
}

/// A record from the linear walk, owned so it can leave the reader's buffer.
pub(crate) enum Item {
    Schema { id: u16, name: String, encoding: String, data: Vec<u8> },
    Channel(mcap::records::Channel),
    Message { header: mcap::records::MessageHeader, data: Vec<u8> },
}

/// Walks a file record by record (through chunks), validating each chunk's CRC before any of
/// its messages is handed out, so a torn or damaged chunk yields nothing.
pub(crate) struct LinearFile {
    path: PathBuf,
    file: BufReader<std::fs::File>,
    reader: LinearReader,
    done: bool,
    /// Why the walk ended early, if it did.
    pub tear: Option<String>,
}

impl LinearFile {
    pub fn open(path: &Path, len: u64) -> Result<LinearFile, BagError> {
        let opts = LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            // Caps what a garbage length can make us allocate. The limit also applies to a
            // chunk's decompressed size, which exceeds the file's size whenever compression
            // works, so it is generous: 256 times the file, at least 256 MiB, at most 4 GiB.
            .with_record_length_limit(
                usize::try_from(len.saturating_mul(256).clamp(256 << 20, 4 << 30)).unwrap_or(usize::MAX),
            );
        Ok(LinearFile {
            path: path.to_path_buf(),
            file: BufReader::with_capacity(256 * 1024, open(path)?),
            reader: LinearReader::new_with_options(opts),
            done: false,
            tear: None,
        })
    }

    /// The next schema, channel or message; `Ok(None)` at the end of the data section or at
    /// the tear (see `tear`). Only I/O errors are errors.
    pub fn next_item(&mut self) -> Result<Option<Item>, BagError> {
        while !self.done {
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    break;
                }
                Some(Ok(e)) => e,
                Some(Err(e)) => {
                    self.done = true;
                    self.tear = Some(e.to_string());
                    break;
                }
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let got = loop {
                        match self.file.read(self.reader.insert(n)) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => return Err(BagError::io(&self.path, e)),
                        }
                    };
                    self.reader.notify_read(got);
                }
                LinearReadEvent::Record { opcode, data } => {
                    if opcode == op::DATA_END || opcode == op::FOOTER {
                        // The summary repeats schemas and channels; messages are all before.
                        self.done = true;
                        break;
                    }
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            self.done = true;
                            self.tear = Some(format!("unparsable record {opcode:#04x}: {e}"));
                            break;
                        }
                    };
                    match record {
                        Record::Schema { header, data } => {
                            return Ok(Some(Item::Schema {
                                id: header.id,
                                name: header.name,
                                encoding: header.encoding,
                                data: data.into_owned(),
                            }))
                        }
                        Record::Channel(c) => return Ok(Some(Item::Channel(c))),
                        Record::Message { header, data } => {
                            return Ok(Some(Item::Message { header, data: data.into_owned() }))
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(None)
    }
}

/// Messages of an intact file in log-time order, through its chunk indexes.
pub(crate) struct IndexedFile {
    path: PathBuf,
    file: std::fs::File,
    reader: IndexedReader,
    buf: Vec<u8>,
}

impl IndexedFile {
    pub fn open(path: &Path, summary: &mcap::Summary) -> Result<IndexedFile, BagError> {
        Ok(IndexedFile {
            path: path.to_path_buf(),
            file: open(path)?,
            reader: IndexedReader::new(summary).map_err(|e| BagError::mcap(path, e))?,
            buf: Vec::new(),
        })
    }

    /// Calls `f` with the next message's header and bytes; `Ok(false)` at the end.
    pub fn next_with<T>(
        &mut self,
        f: impl FnOnce(&mcap::records::MessageHeader, &[u8]) -> T,
    ) -> Result<Option<T>, BagError> {
        loop {
            match self.reader.next_event() {
                None => return Ok(None),
                Some(Err(e)) => return Err(BagError::mcap(&self.path, e)),
                Some(Ok(IndexedReadEvent::ReadChunkRequest { offset, length })) => {
                    self.buf.resize(length, 0);
                    self.file
                        .seek(SeekFrom::Start(offset))
                        .and_then(|_| self.file.read_exact(&mut self.buf))
                        .map_err(|e| BagError::io(&self.path, e))?;
                    self.reader
                        .insert_chunk_record_data(offset, &self.buf)
                        .map_err(|e| BagError::mcap(&self.path, e))?;
                }
                Some(Ok(IndexedReadEvent::Message { header, data })) => return Ok(Some(f(&header, data))),
            }
        }
    }
}

/// Topic name and type of a channel, shared by all its messages.
pub(crate) type ChannelNames = (Arc<str>, Arc<str>);
