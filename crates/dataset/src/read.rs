//! Reading and validating trajectory files, including untrusted uploads. Every size is checked
//! before it is allocated: the file against `MAX_FILE_BYTES`, each record against
//! `MAX_RECORD_BYTES` (the mcap sans-io reader enforces it, also inside compressed chunks), the
//! summary, the metadata record, the schema/channel tables, the step count and the total
//! decompressed bytes. mcap only frames records, decompresses and checks CRCs; record bodies
//! are parsed by `records` (bounds-checked). Steps are validated one by one as decoded.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{Cursor, ErrorKind, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, McapError};
use prost::Message;

use dexfly_core::{Step, Trajectory, TrajectoryMeta};

use crate::limits::*;
use crate::step::{StepMsg, step_channel_metadata};
use crate::validate::StepChecker;
use crate::{DatasetError, META_RECORD_NAME, Result, STEP_SCHEMA_NAME, STEP_TOPIC, meta, records};

/// Footer record (opcode, length, 20-byte body) plus the end magic.
const FOOTER_TAIL: u64 = 1 + 8 + 20 + 8;
/// Opcode and length prefix of every record.
const RECORD_PREFIX: u64 = 1 + 8;
const MEMORY: &str = "<memory>";

/// Reads and validates the trajectory file at `path`.
pub fn read_trajectory(path: impl AsRef<Path>) -> Result<Trajectory> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| DatasetError::io("open", path, e))?;
    let size = file
        .metadata()
        .map_err(|e| DatasetError::io("stat", path, e))?
        .len();
    check_size(size)?;
    // `take` guards against the file growing between the stat and the read.
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| DatasetError::io("read", path, e))?;
    read_bytes(&bytes)
}

/// Decodes and validates a trajectory file held in memory (an upload body, a fuzz input).
pub fn read_bytes(bytes: &[u8]) -> Result<Trajectory> {
    let len = bytes.len() as u64;
    check_size(len)?;
    let memory = Path::new(MEMORY);
    let mut cursor = Cursor::new(bytes);
    check_magic(&mut cursor, len, memory)?;
    let (meta, record) = locate_meta(&mut cursor, len, memory)?;
    let steps = read_steps(bytes, &meta, &record)?;
    Ok(Trajectory { meta, steps })
}

/// Reads and validates only the metadata, through the summary's metadata index where there is
/// one: a few small reads at the end of the file plus the record itself.
pub fn read_meta(path: impl AsRef<Path>) -> Result<TrajectoryMeta> {
    let path = path.as_ref();
    let mut file = File::open(path).map_err(|e| DatasetError::io("open", path, e))?;
    let len = file
        .metadata()
        .map_err(|e| DatasetError::io("stat", path, e))?
        .len();
    check_size(len)?;
    check_magic(&mut file, len, path)?;
    Ok(locate_meta(&mut file, len, path)?.0)
}

fn check_size(size: u64) -> Result<()> {
    if size > MAX_FILE_BYTES {
        return Err(DatasetError::FileTooLarge {
            size,
            max: MAX_FILE_BYTES,
        });
    }
    Ok(())
}

fn read_exact_at<R: Read + Seek>(r: &mut R, pos: u64, buf: &mut [u8], path: &Path) -> Result<()> {
    r.seek(SeekFrom::Start(pos))
        .map_err(|e| DatasetError::io("seek", path, e))?;
    r.read_exact(buf).map_err(|e| match e.kind() {
        ErrorKind::UnexpectedEof => DatasetError::Truncated,
        _ => DatasetError::io("read", path, e),
    })
}

/// Reads into `buf` once, retrying on EINTR; 0 means end of file.
fn read_some<R: Read>(r: &mut R, buf: &mut [u8], path: &Path) -> Result<usize> {
    loop {
        match r.read(buf) {
            Ok(n) => return Ok(n),
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(DatasetError::io("read", path, e)),
        }
    }
}

/// Start magic wrong: not MCAP. End magic missing: cut off (the common case for a bad upload).
fn check_magic<R: Read + Seek>(r: &mut R, len: u64, path: &Path) -> Result<()> {
    let mut head = [0u8; 8];
    let n = (len as usize).min(8);
    read_exact_at(r, 0, &mut head[..n], path)?;
    if head[..n] != MAGIC[..n] {
        return Err(DatasetError::BadMagic);
    }
    if len < 8 + FOOTER_TAIL {
        return Err(DatasetError::Truncated);
    }
    let mut tail = [0u8; 8];
    read_exact_at(r, len - 8, &mut tail, path)?;
    if tail != MAGIC {
        return Err(DatasetError::Truncated);
    }
    Ok(())
}

/// Feeds `src` to the mcap sans-io linear reader and hands each record to `on_record` until it
/// returns `false` or the file ends.
fn drive<R: Read>(
    src: &mut R,
    options: LinearReaderOptions,
    path: &Path,
    mut on_record: impl FnMut(u8, &[u8]) -> Result<bool>,
) -> Result<()> {
    let mut reader = LinearReader::new_with_options(options);
    loop {
        // Defence in depth: `check_uncompressed_chunks` keeps the one panic we know of away
        // from mcap's reader (a third-party parser of untrusted bytes); should another one
        // surface, it is a corrupt file, never a crashed request. The reader is dropped.
        let r = &mut reader;
        let event = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
            let r = r; // moved into the body: the closure is FnOnce and the event may borrow it
            r.next_event()
        })) {
            Ok(Some(event)) => event,
            Ok(None) => break,
            Err(_) => return Err(DatasetError::ChunkOverrun),
        };
        match event.map_err(DatasetError::from_mcap)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = read_some(src, reader.insert(need), path)?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if !on_record(opcode, data)? {
                    break;
                }
            }
        }
    }
    Ok(())
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    let s = b.get(at..at.checked_add(8)?)?;
    Some(u64::from_le_bytes(s.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes(s.try_into().ok()?))
}

/// mcap 0.26's linear reader subtracts each inner record of an uncompressed chunk from the
/// chunk's remaining length without a check: records that overrun their chunk panic it (found
/// by CI's proptest and by the upload fuzz target). So before the reader runs, the data
/// section's top-level records are walked as framed and every uncompressed chunk's inner
/// records are checked to tile its records area exactly. Compressed chunks are the
/// decompressor's (bounds-checked) business; anything else odd ends the walk and is left to the
/// reader, which names it.
fn check_uncompressed_chunks(bytes: &[u8]) -> Result<()> {
    let mut at = MAGIC.len();
    while let (Some(&opcode), Some(len)) = (bytes.get(at), u64_at(bytes, at + 1)) {
        let body = at + RECORD_PREFIX as usize;
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| body.checked_add(l))
            .filter(|&e| e <= bytes.len())
        else {
            return Ok(());
        };
        match opcode {
            op::FOOTER | op::DATA_END => return Ok(()),
            op::CHUNK => check_chunk(&bytes[body..end])?,
            _ => {}
        }
        at = end;
    }
    Ok(())
}

/// A chunk body: start and end time, uncompressed size (u64 each), uncompressed CRC (u32),
/// compression (u32 length + string), records (u64 length + bytes).
fn check_chunk(c: &[u8]) -> Result<()> {
    let Some(clen) = u32_at(c, 28) else {
        return Ok(());
    };
    if clen != 0 {
        return Ok(());
    }
    let Some(rlen) = u64_at(c, 32) else {
        return Ok(());
    };
    let start = 40usize;
    let records = usize::try_from(rlen)
        .ok()
        .and_then(|l| c.get(start..start.checked_add(l)?))
        .ok_or(DatasetError::ChunkOverrun)?;
    let mut off = 0usize;
    let prefix = RECORD_PREFIX as usize;
    while off < records.len() {
        let rest = &records[off..];
        // An opcode and a length that fit, then a body that fits.
        let len = u64_at(rest, 1).ok_or(DatasetError::ChunkOverrun)?;
        if len > (rest.len() - prefix) as u64 {
            return Err(DatasetError::ChunkOverrun);
        }
        off += prefix + len as usize;
    }
    Ok(())
}

/// The raw key/value map of the metadata record.
type MetaRecord = BTreeMap<String, String>;

fn limit_err(what: &'static str, found: u64, max: u64) -> DatasetError {
    DatasetError::LimitExceeded { what, found, max }
}

/// Finds and parses the `dexfly.trajectory` record: through the summary's metadata index if
/// the file has one, else by scanning the data section's top-level records (chunks are skipped
/// whole, not decompressed). Returns the raw record too, so the full read can check that the
/// data section holds this very record.
fn locate_meta<R: Read + Seek>(
    r: &mut R,
    len: u64,
    path: &Path,
) -> Result<(TrajectoryMeta, MetaRecord)> {
    let mut tail = [0u8; FOOTER_TAIL as usize];
    read_exact_at(r, len - FOOTER_TAIL, &mut tail, path)?;
    let word = |at: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&tail[at..at + 8]);
        u64::from_le_bytes(b)
    };
    if tail[0] != op::FOOTER || word(1) != 20 {
        return Err(DatasetError::Corrupt(McapError::BadFooter));
    }
    let summary_start = word(9);
    let footer_start = len - FOOTER_TAIL;
    if summary_start != 0 {
        if summary_start < 8 || summary_start > footer_start {
            return Err(DatasetError::Corrupt(McapError::BadFooter));
        }
        let summary_len = footer_start - summary_start;
        if summary_len > MAX_SUMMARY_BYTES {
            return Err(limit_err(
                "summary section bytes",
                summary_len,
                MAX_SUMMARY_BYTES,
            ));
        }
        // Summary and summary-offset sections: a run of records, read whole (bounded above).
        let mut summary = vec![0u8; summary_len as usize];
        read_exact_at(r, summary_start, &mut summary, path)?;
        let mut found = None;
        for rec in records::split(&summary) {
            let (opcode, body) = rec?;
            if opcode != op::METADATA_INDEX {
                continue;
            }
            let index = records::metadata_index(body)?;
            if index.name == META_RECORD_NAME {
                if found.is_some() {
                    return Err(DatasetError::DuplicateMetadata);
                }
                found = Some(index);
            }
        }
        if let Some(index) = found {
            return read_indexed_meta(r, &index, summary_start, path);
        }
        // A writer without metadata indexes: scan below.
    }
    scan_meta(r, path)
}

fn read_indexed_meta<R: Read + Seek>(
    r: &mut R,
    index: &records::MetadataIndexRec,
    data_end: u64,
    path: &Path,
) -> Result<(TrajectoryMeta, MetaRecord)> {
    let bad = || DatasetError::Corrupt(McapError::BadIndex);
    if index.length > MAX_META_RECORD_BYTES + RECORD_PREFIX {
        return Err(limit_err(
            "metadata record bytes",
            index.length,
            MAX_META_RECORD_BYTES,
        ));
    }
    let end = index.offset.checked_add(index.length).ok_or_else(bad)?;
    if index.offset < 8 || index.length < RECORD_PREFIX || end > data_end {
        return Err(bad());
    }
    let mut record = vec![0u8; index.length as usize];
    read_exact_at(r, index.offset, &mut record, path)?;
    let mut split = records::split(&record);
    match (split.next(), split.next()) {
        (Some(Ok((op::METADATA, body))), None) => {
            let m = records::metadata(body)?;
            if m.name != META_RECORD_NAME {
                return Err(bad());
            }
            Ok((meta::from_record(&m.metadata)?, m.metadata))
        }
        _ => Err(bad()),
    }
}

fn scan_meta<R: Read + Seek>(r: &mut R, path: &Path) -> Result<(TrajectoryMeta, MetaRecord)> {
    r.seek(SeekFrom::Start(0))
        .map_err(|e| DatasetError::io("seek", path, e))?;
    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut found = None;
    drive(r, options, path, |opcode, data| {
        match opcode {
            op::METADATA => {
                check_meta_len(data.len())?;
                let m = records::metadata(data)?;
                if m.name == META_RECORD_NAME {
                    if found.is_some() {
                        return Err(DatasetError::DuplicateMetadata);
                    }
                    found = Some(m.metadata);
                }
            }
            // Metadata lives in the data section only.
            op::DATA_END => return Ok(false),
            _ => {}
        }
        Ok(true)
    })?;
    let record = found.ok_or(DatasetError::MissingMetadata)?;
    Ok((meta::from_record(&record)?, record))
}

fn check_meta_len(len: usize) -> Result<()> {
    if len as u64 > MAX_META_RECORD_BYTES {
        return Err(limit_err(
            "metadata record bytes",
            len as u64,
            MAX_META_RECORD_BYTES,
        ));
    }
    Ok(())
}

struct ChannelInfo {
    topic: String,
    schema_id: u16,
    message_encoding: String,
}

/// State of the one pass over every record (chunks decompressed): channel bookkeeping, step
/// decoding and validation. CRCs are checked by the mcap reader underneath.
struct StepReader<'a> {
    meta: &'a TrajectoryMeta,
    record: &'a MetaRecord,
    checker: StepChecker<'a>,
    expected_channel_meta: BTreeMap<String, String>,
    steps: Vec<Step>,
    /// id -> (name, encoding)
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelInfo>,
    step_channel: Option<u16>,
    meta_records: usize,
    total_bytes: u64,
}

fn read_steps(bytes: &[u8], meta: &TrajectoryMeta, record: &MetaRecord) -> Result<Vec<Step>> {
    let checker = StepChecker::new(meta);
    let expected_channel_meta = step_channel_metadata(checker.layout());
    let mut state = StepReader {
        meta,
        record,
        checker,
        expected_channel_meta,
        // meta.length is validated <= MAX_STEPS, so this is bounded.
        steps: Vec::with_capacity(meta.length as usize),
        schemas: HashMap::new(),
        channels: HashMap::new(),
        step_channel: None,
        meta_records: 0,
        total_bytes: 0,
    };
    let options = LinearReaderOptions::default()
        .with_record_length_limit(MAX_RECORD_BYTES)
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true);
    check_uncompressed_chunks(bytes)?;
    drive(
        &mut &bytes[..],
        options,
        Path::new(MEMORY),
        |opcode, data| {
            state.on_record(opcode, data)?;
            Ok(true)
        },
    )?;
    if state.step_channel.is_none() {
        return Err(DatasetError::MissingStepChannel);
    }
    if state.meta_records == 0 {
        // The index pointed at a record outside the data section's record stream.
        return Err(DatasetError::MissingMetadata);
    }
    state.checker.finish()?;
    Ok(state.steps)
}

impl StepReader<'_> {
    fn on_record(&mut self, opcode: u8, data: &[u8]) -> Result<()> {
        self.total_bytes += data.len() as u64;
        if self.total_bytes > MAX_TOTAL_RECORD_BYTES {
            let max = MAX_TOTAL_RECORD_BYTES;
            return Err(limit_err(
                "decompressed record bytes",
                self.total_bytes,
                max,
            ));
        }
        match opcode {
            op::SCHEMA => self.on_schema(records::schema(data)?),
            op::CHANNEL => self.on_channel(records::channel(data)?),
            op::MESSAGE => self.on_message(records::message(data)?),
            op::METADATA => {
                check_meta_len(data.len())?;
                self.on_metadata(records::metadata(data)?)
            }
            _ => Ok(()),
        }
    }

    fn on_schema(&mut self, s: records::SchemaRec<'_>) -> Result<()> {
        if s.id == 0 {
            return Err(DatasetError::Corrupt(McapError::InvalidSchemaId));
        }
        match self.schemas.get(&s.id) {
            Some((name, enc)) if name == s.name && enc == s.encoding => Ok(()),
            Some(_) => Err(DatasetError::Corrupt(McapError::ConflictingSchemas(
                s.name.into(),
            ))),
            None => {
                cap_table(self.schemas.len(), "schemas")?;
                self.schemas
                    .insert(s.id, (s.name.to_owned(), s.encoding.to_owned()));
                Ok(())
            }
        }
    }

    fn on_channel(&mut self, c: records::ChannelRec) -> Result<()> {
        if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
            return Err(DatasetError::Corrupt(McapError::UnknownSchema(
                c.topic,
                c.schema_id,
            )));
        }
        if let Some(known) = self.channels.get(&c.id) {
            // Summary sections repeat channels; a repeat must say the same.
            if known.topic != c.topic
                || known.schema_id != c.schema_id
                || known.message_encoding != c.message_encoding
            {
                return Err(DatasetError::Corrupt(McapError::ConflictingChannels(
                    c.topic,
                )));
            }
            return Ok(());
        }
        cap_table(self.channels.len(), "channels")?;
        if c.topic == STEP_TOPIC {
            if self.step_channel.is_some() {
                return Err(DatasetError::DuplicateChannel(c.topic));
            }
            check_step_channel(&c, &self.schemas, &self.expected_channel_meta, self.meta)?;
            self.step_channel = Some(c.id);
        }
        let info = ChannelInfo {
            topic: c.topic,
            schema_id: c.schema_id,
            message_encoding: c.message_encoding,
        };
        self.channels.insert(c.id, info);
        Ok(())
    }

    fn on_message(&mut self, m: records::MessageRec<'_>) -> Result<()> {
        if !self.channels.contains_key(&m.channel_id) {
            return Err(DatasetError::Corrupt(McapError::UnknownChannel(
                m.sequence,
                m.channel_id,
            )));
        }
        if self.step_channel != Some(m.channel_id) {
            return Ok(());
        }
        let step = self.steps.len();
        let msg = StepMsg::decode(m.data).map_err(|e| DatasetError::StepDecode {
            step,
            reason: e.to_string(),
        })?;
        self.checker.check(&msg)?;
        let decoded = msg
            .into_step(self.checker.layout())
            .ok_or(DatasetError::Malformed {
                step,
                reason: "vector sizes",
            })?;
        self.steps.push(decoded);
        Ok(())
    }

    fn on_metadata(&mut self, m: records::MetadataRec) -> Result<()> {
        if m.name != META_RECORD_NAME {
            return Ok(());
        }
        self.meta_records += 1;
        if self.meta_records > 1 {
            return Err(DatasetError::DuplicateMetadata);
        }
        if m.metadata != *self.record {
            return Err(DatasetError::InvalidMeta(
                "the summary's metadata index points at another record than the data section \
                 holds"
                    .into(),
            ));
        }
        Ok(())
    }
}

fn cap_table(len: usize, what: &'static str) -> Result<()> {
    if len >= MAX_CHANNELS {
        return Err(limit_err(what, len as u64 + 1, MAX_CHANNELS as u64));
    }
    Ok(())
}

fn check_step_channel(
    c: &records::ChannelRec,
    schemas: &HashMap<u16, (String, String)>,
    expected_meta: &BTreeMap<String, String>,
    meta: &TrajectoryMeta,
) -> Result<()> {
    let (name, encoding) = schemas
        .get(&c.schema_id)
        .map(|(n, e)| (n.as_str(), e.as_str()))
        .unwrap_or(("none", ""));
    if name != STEP_SCHEMA_NAME || encoding != "protobuf" || c.message_encoding != "protobuf" {
        return Err(DatasetError::WrongSchema {
            topic: c.topic.clone(),
            expected: "schema dexfly.Step (protobuf), protobuf messages",
            found: format!(
                "schema {name} ({encoding}), {} messages",
                c.message_encoding
            ),
        });
    }
    // Absent keys are fine (a minimal writer); present ones must describe this layout.
    for (key, which) in [
        ("task", "task"),
        ("obs_names", "obs"),
        ("action_names", "action"),
    ] {
        if let (Some(found), Some(expected)) = (c.metadata.get(key), expected_meta.get(key))
            && found != expected
        {
            return Err(DatasetError::LayoutMismatch {
                task: meta.task,
                which,
            });
        }
    }
    Ok(())
}
