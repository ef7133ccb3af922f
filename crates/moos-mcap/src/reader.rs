//! Reads a log whole or truncated: walks the records from the start (no summary needed), and
//! in a chunk cut short decompresses what is there, so every whole message is found. This is
//! what `recover` and every other tool read files with.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::sync::Arc;

use mcap::records::{Record, op};
use moos_lite::wire::Message;

use crate::foxglove;
use crate::record;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("not an MCAP file (bad magic)")]
    Magic,
    #[error("{path}: not an MCAP file (bad magic)")]
    NotMcap { path: String },
}

#[derive(Debug, Clone, PartialEq)]
pub struct SchemaInfo {
    pub id: u16,
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub schema_id: u16,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

impl ChannelInfo {
    /// Whether the channel holds MOOS messages (not a derived viewing channel).
    pub fn is_moos(&self) -> bool {
        self.metadata.contains_key("moos.key") && !foxglove::is_derived(&self.topic)
    }
}

#[derive(Debug, Clone)]
pub struct LoggedMessage {
    pub channel: u16,
    pub topic: Arc<str>,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub log_time: u64,
    pub create_time: u64,
    pub data: Vec<u8>,
}

/// Everything found in a file.
#[derive(Debug, Default)]
pub struct LogFile {
    pub schemas: BTreeMap<u16, SchemaInfo>,
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub messages: Vec<LoggedMessage>,
    pub attachments: Vec<AttachmentInfo>,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// The file ended with a footer and the closing magic.
    pub complete: bool,
    /// Why reading stopped early (truncation, a damaged record).
    pub damage: Option<String>,
    pub bytes: usize,
}

impl LogFile {
    pub fn open(path: impl AsRef<Path>) -> Result<LogFile, ReadError> {
        let p = path.as_ref();
        let buf = std::fs::read(p).map_err(|source| ReadError::Io {
            path: p.display().to_string(),
            source,
        })?;
        Self::parse(&buf).map_err(|e| match e {
            ReadError::Magic => ReadError::NotMcap {
                path: p.display().to_string(),
            },
            e => e,
        })
    }

    pub fn parse(buf: &[u8]) -> Result<LogFile, ReadError> {
        if buf.len() < mcap::MAGIC.len() || &buf[..mcap::MAGIC.len()] != mcap::MAGIC {
            return Err(ReadError::Magic);
        }
        let mut f = LogFile {
            bytes: buf.len(),
            ..Default::default()
        };
        let mut topics: BTreeMap<u16, Arc<str>> = BTreeMap::new();
        let body = &buf[mcap::MAGIC.len()..];
        f.walk(body, &mut topics, true);
        Ok(f)
    }

    /// Walks records; `top` is the file level (where a footer may end it).
    fn walk(&mut self, mut b: &[u8], topics: &mut BTreeMap<u16, Arc<str>>, top: bool) {
        while !b.is_empty() {
            if b.len() < 9 {
                if top && b == &mcap::MAGIC[..b.len().min(8)] && b.len() == 8 {
                    return;
                }
                self.damage
                    .get_or_insert_with(|| format!("{} stray bytes at the end", b.len()));
                return;
            }
            let opcode = b[0];
            let len = u64::from_le_bytes(b[1..9].try_into().expect("8 bytes")) as usize;
            let rest = &b[9..];
            if rest.len() < len {
                if opcode == op::CHUNK {
                    self.partial_chunk(rest, topics);
                }
                self.damage.get_or_insert_with(|| {
                    format!(
                        "file cut inside a record (opcode {opcode:#04x}, {} of {len} bytes)",
                        rest.len()
                    )
                });
                return;
            }
            let (body, next) = rest.split_at(len);
            b = next;
            match mcap::parse_record(opcode, body) {
                Ok(r) => {
                    if self.take(r, topics) && top {
                        self.complete = b == mcap::MAGIC;
                        if !self.complete {
                            self.damage
                                .get_or_insert_with(|| "footer without the closing magic".into());
                        }
                        return;
                    }
                }
                Err(e) => {
                    self.damage
                        .get_or_insert_with(|| format!("bad record (opcode {opcode:#04x}): {e}"));
                    return;
                }
            }
        }
    }

    /// Takes one record; true for the footer.
    fn take(&mut self, r: Record<'_>, topics: &mut BTreeMap<u16, Arc<str>>) -> bool {
        match r {
            Record::Schema { header, data } => {
                self.schemas.entry(header.id).or_insert(SchemaInfo {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                });
            }
            Record::Channel(c) => {
                topics
                    .entry(c.id)
                    .or_insert_with(|| Arc::from(c.topic.as_str()));
                self.channels.entry(c.id).or_insert(ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    schema_id: c.schema_id,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                });
            }
            Record::Message { header, data } => {
                let topic = topics
                    .get(&header.channel_id)
                    .cloned()
                    .unwrap_or_else(|| Arc::from("?"));
                self.messages.push(LoggedMessage {
                    channel: header.channel_id,
                    topic,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: data.into_owned(),
                });
            }
            Record::Chunk { header, data } => {
                let raw = match header.compression.as_str() {
                    "" => Ok(data.into_owned()),
                    "zstd" => {
                        let mut out = Vec::with_capacity(header.uncompressed_size as usize);
                        let mut d = match zstd::stream::read::Decoder::new(&data[..]) {
                            Ok(d) => d,
                            Err(e) => {
                                self.damage.get_or_insert_with(|| format!("chunk: {e}"));
                                return false;
                            }
                        };
                        d.read_to_end(&mut out).map(|_| out)
                    }
                    other => Err(std::io::Error::other(format!(
                        "compression {other} not supported"
                    ))),
                };
                match raw {
                    Ok(raw) => self.walk(&raw, topics, false),
                    Err(e) => {
                        self.damage.get_or_insert_with(|| format!("chunk: {e}"));
                    }
                }
            }
            Record::Attachment { header, data, .. } => self.attachments.push(AttachmentInfo {
                name: header.name,
                media_type: header.media_type,
                log_time: header.log_time,
                create_time: header.create_time,
                data: data.into_owned(),
            }),
            Record::Metadata(m) => self.metadata.push((m.name, m.metadata)),
            Record::Footer(_) => return true,
            _ => {}
        }
        false
    }

    /// A chunk cut short: decompress what is there and keep its whole records.
    fn partial_chunk(&mut self, body: &[u8], topics: &mut BTreeMap<u16, Arc<str>>) {
        // message_start_time, message_end_time, uncompressed_size (u64), uncompressed_crc (u32),
        // compression (u32 length + text), records length (u64), records.
        let mut p = 8 + 8 + 8 + 4;
        let Some(n) = body.get(p..p + 4) else { return };
        let n = u32::from_le_bytes(n.try_into().expect("4 bytes")) as usize;
        p += 4;
        let Some(comp) = body.get(p..p + n) else {
            return;
        };
        let comp = comp.to_vec();
        p += n + 8;
        let Some(data) = body.get(p..) else { return };
        let raw = match comp.as_slice() {
            b"" => data.to_vec(),
            b"zstd" => {
                let mut out = Vec::new();
                if let Ok(mut d) = zstd::stream::read::Decoder::new(data) {
                    let mut buf = [0u8; 1 << 16];
                    loop {
                        match d.read(&mut buf) {
                            Ok(0) | Err(_) => break,
                            Ok(k) => out.extend_from_slice(&buf[..k]),
                        }
                    }
                }
                out
            }
            _ => return,
        };
        let damage = self.damage.take();
        self.walk(&raw, topics, false);
        // A partial chunk always ends in a cut record; the file-level cause is what we report.
        self.damage = damage;
    }

    /// The MOOS messages in file order (derived channels skipped), with their log times.
    pub fn moos_messages(
        &self,
    ) -> impl Iterator<Item = (&LoggedMessage, Result<Message, record::RecordError>)> {
        self.messages.iter().filter_map(move |m| {
            let c = self.channels.get(&m.channel)?;
            c.is_moos().then(|| (m, record::from_bytes(&m.data)))
        })
    }

    /// The `moos` metadata record.
    pub fn moos_metadata(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == "moos")
            .map(|(_, m)| m)
    }

    /// The attached mission file's text.
    pub fn mission_text(&self) -> Option<String> {
        self.attachments
            .iter()
            .find(|a| a.name == "mission.moos")
            .map(|a| String::from_utf8_lossy(&a.data).into_owned())
    }
}
