//! Reading an MCAP file back, defensively: the whole file goes through the `mcap` crate's
//! sans-io [`LinearReader`] with chunk CRCs validated *before* any record of a chunk is used,
//! data- and summary-section CRCs checked and a record-length limit, so a truncated or
//! corrupted file is an error, never a panic. The file must also be complete: footer, summary
//! statistics and chunk indexes present and consistent with the data section.
//!
//! Messages are decoded with the schema embedded in the file ([`prost_reflect`]), not with
//! this build's generated types, so the reader checks what any other reader would see.

use super::error::TelemetryError;
use mcap::records::{ChunkIndex, Record, Statistics};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// MCAP magic bytes at the start and end of every file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Largest record (or decompressed chunk) accepted [bytes].
pub const RECORD_LENGTH_LIMIT: usize = 256 << 20;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaInfo {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema_id: u16,
    pub message_encoding: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// A validated MCAP file in memory.
#[derive(Debug, Clone)]
pub struct McapFile {
    pub path: PathBuf,
    pub profile: String,
    pub library: String,
    pub schemas: BTreeMap<u16, SchemaInfo>,
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// Messages in file order.
    pub messages: Vec<RawMessage>,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub attachments: Vec<AttachmentInfo>,
    pub statistics: Statistics,
    pub chunk_indexes: Vec<ChunkIndex>,
    pub message_index_count: usize,
    pub file_size: u64,
}

/// Read and validate `path`.
pub fn read_file(path: &Path) -> Result<McapFile, TelemetryError> {
    let bytes = std::fs::read(path).map_err(|e| TelemetryError::io(path, e))?;
    read_bytes(path, &bytes)
}

/// Validate an MCAP file held in memory; `path` names it in errors.
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<McapFile, TelemetryError> {
    let p = || path.to_path_buf();
    if bytes.is_empty() {
        return Err(TelemetryError::Empty { path: p() });
    }
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(TelemetryError::NotMcap { path: p() });
    }
    let mcap_err = |source| TelemetryError::Mcap { path: p(), source };
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut file = McapFile {
        path: p(),
        profile: String::new(),
        library: String::new(),
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        messages: Vec::new(),
        metadata: Vec::new(),
        attachments: Vec::new(),
        statistics: Statistics::default(),
        chunk_indexes: Vec::new(),
        message_index_count: 0,
        file_size: bytes.len() as u64,
    };
    let mut statistics = None;
    let mut footer = false;
    let mut data_end = false;
    let mut offset = 0usize;
    while let Some(event) = reader.next_event() {
        match event.map_err(mcap_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(bytes.len() - offset);
                reader.insert(n).copy_from_slice(&bytes[offset..offset + n]);
                reader.notify_read(n);
                offset += n;
            }
            LinearReadEvent::Record { opcode, data } => {
                match mcap::parse_record(opcode, data).map_err(mcap_err)? {
                    Record::Header(h) => {
                        file.profile = h.profile;
                        file.library = h.library;
                    }
                    Record::Schema { header, data } => {
                        file.schemas.insert(
                            header.id,
                            SchemaInfo {
                                name: header.name,
                                encoding: header.encoding,
                                data: data.into_owned(),
                            },
                        );
                    }
                    Record::Channel(c) => {
                        file.channels.insert(
                            c.id,
                            ChannelInfo {
                                topic: c.topic,
                                schema_id: c.schema_id,
                                message_encoding: c.message_encoding,
                            },
                        );
                    }
                    Record::Message { header, data } => file.messages.push(RawMessage {
                        channel_id: header.channel_id,
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.into_owned(),
                    }),
                    Record::Metadata(m) => file.metadata.push((m.name, m.metadata)),
                    Record::Attachment { header, data, .. } => {
                        file.attachments.push(AttachmentInfo {
                            name: header.name,
                            media_type: header.media_type,
                            log_time: header.log_time,
                            data: data.into_owned(),
                        })
                    }
                    Record::Statistics(s) => statistics = Some(s),
                    Record::ChunkIndex(c) => file.chunk_indexes.push(c),
                    Record::MessageIndex(_) => file.message_index_count += 1,
                    Record::DataEnd(_) => data_end = true,
                    Record::Footer(_) => footer = true,
                    _ => {}
                }
            }
        }
    }
    let incomplete = |what: String| TelemetryError::Incomplete { path: p(), what };
    if !data_end || !footer {
        return Err(incomplete(String::from("no data end or footer record")));
    }
    let stats = statistics.ok_or_else(|| incomplete(String::from("no statistics record")))?;
    if stats.message_count != file.messages.len() as u64 {
        return Err(incomplete(format!(
            "statistics count {} messages, the data section holds {}",
            stats.message_count,
            file.messages.len()
        )));
    }
    if stats.chunk_count as usize != file.chunk_indexes.len() {
        return Err(incomplete(format!(
            "statistics count {} chunks, the summary indexes {}",
            stats.chunk_count,
            file.chunk_indexes.len()
        )));
    }
    for m in &file.messages {
        if !file.channels.contains_key(&m.channel_id) {
            return Err(incomplete(format!(
                "message on unknown channel id {}",
                m.channel_id
            )));
        }
    }
    file.statistics = stats;
    Ok(file)
}

impl McapFile {
    /// Channel id of `topic`.
    pub fn channel_id(&self, topic: &str) -> Option<u16> {
        self.channels
            .iter()
            .find(|(_, c)| c.topic == topic)
            .map(|(id, _)| *id)
    }

    /// Topics in the file, sorted.
    pub fn topics(&self) -> Vec<&str> {
        let mut t: Vec<&str> = self.channels.values().map(|c| c.topic.as_str()).collect();
        t.sort_unstable();
        t
    }

    /// The message descriptor of a channel, from the file's own schema record.
    pub fn descriptor(&self, channel_id: u16) -> Result<MessageDescriptor, TelemetryError> {
        let channel = self
            .channels
            .get(&channel_id)
            .ok_or_else(|| TelemetryError::Incomplete {
                path: self.path.clone(),
                what: format!("no channel with id {channel_id}"),
            })?;
        let schema_err = |schema: &str, reason: String| TelemetryError::Schema {
            path: self.path.clone(),
            topic: channel.topic.clone(),
            schema: schema.to_string(),
            reason,
        };
        let schema = self
            .schemas
            .get(&channel.schema_id)
            .ok_or_else(|| schema_err("?", format!("schema id {} missing", channel.schema_id)))?;
        if schema.encoding != "protobuf" || channel.message_encoding != "protobuf" {
            return Err(schema_err(
                &schema.name,
                format!(
                    "encodings `{}`/`{}` are not protobuf",
                    schema.encoding, channel.message_encoding
                ),
            ));
        }
        let pool = DescriptorPool::decode(schema.data.as_slice())
            .map_err(|e| schema_err(&schema.name, e.to_string()))?;
        pool.get_message_by_name(&schema.name).ok_or_else(|| {
            schema_err(
                &schema.name,
                String::from("message not in the descriptor set"),
            )
        })
    }

    /// Messages of one channel, in file order.
    pub fn messages_on(&self, channel_id: u16) -> impl Iterator<Item = &RawMessage> {
        self.messages
            .iter()
            .filter(move |m| m.channel_id == channel_id)
    }

    /// Decode one message with its channel's embedded schema.
    pub fn decode(
        &self,
        descriptor: &MessageDescriptor,
        message: &RawMessage,
    ) -> Result<DynamicMessage, TelemetryError> {
        DynamicMessage::decode(descriptor.clone(), message.data.as_slice()).map_err(|e| {
            TelemetryError::Decode {
                path: self.path.clone(),
                topic: self
                    .channels
                    .get(&message.channel_id)
                    .map_or_else(String::new, |c| c.topic.clone()),
                schema: descriptor.full_name().to_string(),
                sequence: message.sequence,
                reason: e.to_string(),
            }
        })
    }

    /// Decode every message with its embedded schema (a full check of the file's contents).
    pub fn decode_all(&self) -> Result<u64, TelemetryError> {
        let mut descriptors = BTreeMap::new();
        for id in self.channels.keys() {
            descriptors.insert(*id, self.descriptor(*id)?);
        }
        let mut n = 0;
        for m in &self.messages {
            if let Some(d) = descriptors.get(&m.channel_id) {
                self.decode(d, m)?;
                n += 1;
            }
        }
        Ok(n)
    }
}

/// What `inspect` prints: the content of `mcap info` for a validated file.
#[derive(Debug, Clone)]
pub struct Inspection<'a> {
    pub file: &'a McapFile,
    /// Messages decoded with their embedded schemas.
    pub decoded: u64,
}

fn fmt_ns(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

impl std::fmt::Display for Inspection<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let file = self.file;
        let s = &file.statistics;
        writeln!(f, "file:        {}", file.path.display())?;
        writeln!(f, "size:        {} bytes", file.file_size)?;
        writeln!(f, "library:     {}", file.library)?;
        writeln!(f, "profile:     {}", file.profile)?;
        writeln!(
            f,
            "messages:    {} (all decoded with their embedded schemas: {})",
            s.message_count, self.decoded
        )?;
        let duration = s.message_end_time.saturating_sub(s.message_start_time);
        writeln!(f, "duration:    {} s", fmt_ns(duration))?;
        writeln!(
            f,
            "start:       {} s (simulation time)",
            fmt_ns(s.message_start_time)
        )?;
        writeln!(
            f,
            "end:         {} s (simulation time)",
            fmt_ns(s.message_end_time)
        )?;
        let mut compression: BTreeMap<&str, (usize, u64, u64)> = BTreeMap::new();
        for c in &file.chunk_indexes {
            let name = if c.compression.is_empty() {
                "none"
            } else {
                c.compression.as_str()
            };
            let e = compression.entry(name).or_default();
            e.0 += 1;
            e.1 += c.compressed_size;
            e.2 += c.uncompressed_size;
        }
        writeln!(f, "chunks:      {} (CRCs validated)", s.chunk_count)?;
        for (name, (n, comp, uncomp)) in compression {
            let ratio = if uncomp > 0 {
                comp as f64 / uncomp as f64
            } else {
                1.0
            };
            writeln!(
                f,
                "  {name}: [{n}/{} chunks] [{uncomp} → {comp} bytes, {:.1}%]",
                s.chunk_count,
                100.0 * ratio
            )?;
        }
        writeln!(f, "channels:")?;
        let dur_s = duration as f64 * 1e-9;
        let width = file
            .channels
            .values()
            .map(|c| c.topic.len())
            .max()
            .unwrap_or(0);
        for (id, c) in &file.channels {
            let count = s.channel_message_counts.get(id).copied().unwrap_or(0);
            let rate = if dur_s > 0.0 {
                count as f64 / dur_s
            } else {
                0.0
            };
            let schema = file
                .schemas
                .get(&c.schema_id)
                .map_or("?", |x| x.name.as_str());
            writeln!(
                f,
                "  ({id}) {:<width$}  {count:>7} msgs ({rate:.2} Hz) : {schema} [{}]",
                c.topic, c.message_encoding
            )?;
        }
        writeln!(f, "schemas:")?;
        for (id, sch) in &file.schemas {
            writeln!(
                f,
                "  ({id}) {} [{}, {} bytes]",
                sch.name,
                sch.encoding,
                sch.data.len()
            )?;
        }
        writeln!(f, "attachments: {}", file.attachments.len())?;
        for a in &file.attachments {
            writeln!(f, "  {}  {}  {} bytes", a.name, a.media_type, a.data.len())?;
        }
        writeln!(f, "metadata:    {}", file.metadata.len())?;
        for (name, kv) in &file.metadata {
            writeln!(f, "  {name}")?;
            for (k, v) in kv {
                writeln!(f, "    {k}: {v}")?;
            }
        }
        Ok(())
    }
}
