//! The MCAP layout of a MOOS log, written synchronously: one channel per MOOS variable (and
//! data type), schemas shared per data type, the derived Foxglove channels, the mission as an
//! attachment and a `moos` metadata record. [`crate::sink`] runs it on its own thread.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

use bytes::Bytes;
use mcap::records::MessageHeader;
use moos_lite::wire::{DataType, Message};

use crate::derive::{DeriveOptions, Derived, Deriver, Outline, Topic};
use crate::foxglove;
use crate::record;
use crate::time::moos_time_ns;

/// Why a log cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
}

/// What the `moos` metadata record says about the run.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub community: String,
    pub time_warp: f64,
    pub lat_origin: Option<f64>,
    pub long_origin: Option<f64>,
    /// The mission file's path and text, attached as `mission.moos`.
    pub mission_path: String,
    pub mission_text: Option<String>,
    /// Who wrote the file (`pLogMCAP`, `moos-mcap from-alog`, ...).
    pub writer: String,
    /// Unix ns the log started.
    pub start_ns: u64,
    /// Anything else for the metadata record.
    pub extra: BTreeMap<String, String>,
}

impl RunInfo {
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("community".into(), self.community.clone());
        m.insert("time_warp".into(), self.time_warp.to_string());
        if let Some(v) = self.lat_origin {
            m.insert("lat_origin".into(), v.to_string());
        }
        if let Some(v) = self.long_origin {
            m.insert("long_origin".into(), v.to_string());
        }
        m.insert("mission_file".into(), self.mission_path.clone());
        m.insert("writer".into(), self.writer.clone());
        m
    }
}

/// Options of the file itself.
#[derive(Debug, Clone)]
pub struct LayoutOptions {
    /// Target uncompressed chunk size (bytes); chunks also end at every flush.
    pub chunk_size: u64,
    pub zstd_level: u32,
    /// Write the derived channels (`/nav/*`, `/scene`, `/log`: [`crate::derive`]).
    pub derived: bool,
    /// Period of `/nav/path`, ns of log time.
    pub path_period_ns: u64,
    /// Most poses kept in `/nav/path` (older ones are thinned out by half when it is full).
    pub path_max_poses: usize,
    /// The mission's obstacles, for `/scene`.
    pub outlines: Vec<Outline>,
    /// The mission's seabed, for `/scene` (None: not known).
    pub seabed: Option<auv_sim::Seabed>,
}

impl Default for LayoutOptions {
    fn default() -> Self {
        LayoutOptions {
            chunk_size: 1 << 20,
            // zstd's fastest level: about half the CPU of its default (3) on bus traffic, for
            // files about 10 % larger
            zstd_level: 1,
            derived: true,
            path_period_ns: 1_000_000_000,
            path_max_poses: 4096,
            outlines: Vec::new(),
            seabed: None,
        }
    }
}

struct DerivedChannels {
    /// The MCAP channel of each derived topic, by `Topic as usize`.
    ids: [u16; Topic::ALL.len()],
    deriver: Deriver,
    out: Vec<Derived>,
}

/// Counters of a written log.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteStats {
    /// MOOS messages written to `/KEY` channels.
    pub messages: u64,
    /// Messages of the derived channels.
    pub derived: u64,
    pub channels: u64,
}

/// A MOOS log being written.
pub struct LogWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    schemas: HashMap<u8, u16>,
    channels: HashMap<(Bytes, u8), (u16, u32)>,
    derived: Option<DerivedChannels>,
    seq: HashMap<u16, u32>,
    stats: WriteStats,
    /// The record being written (reused).
    buf: Vec<u8>,
}

/// The data type byte a channel is made for (anything unknown is logged as a string).
fn type_byte(t: DataType) -> u8 {
    match t {
        DataType::DOUBLE | DataType::BINARY => t.0,
        _ => DataType::STRING.0,
    }
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts a file: header, the `moos` metadata record, the mission attachment.
    pub fn new(w: W, run: &RunInfo, opts: LayoutOptions) -> Result<Self, WriteError> {
        let mut mcap = mcap::WriteOptions::new()
            .profile("")
            .library(format!("moos-mcap {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(opts.zstd_level)
            // compress on the writer's own thread: zstd's worker threads cost more CPU in
            // hand-offs than they save for a stream of small messages
            .compression_threads(0)
            .chunk_size(Some(opts.chunk_size))
            .create(w)?;
        mcap.write_metadata(&mcap::records::Metadata {
            name: "moos".into(),
            metadata: run.metadata(),
        })?;
        if let Some(text) = &run.mission_text {
            mcap.attach(&mcap::Attachment {
                log_time: run.start_ns,
                create_time: run.start_ns,
                name: "mission.moos".into(),
                media_type: "text/plain".into(),
                data: std::borrow::Cow::Borrowed(text.as_bytes()),
            })?;
        }
        let derived = if opts.derived {
            let mut ids = [0; Topic::ALL.len()];
            for topic in Topic::ALL {
                let (name, schema) = topic.schema();
                let sid = mcap.add_schema(name, "jsonschema", schema.as_bytes())?;
                ids[topic as usize] =
                    mcap.add_channel(sid, topic.name(), "json", &BTreeMap::new())?;
            }
            let deriver = Deriver::new(DeriveOptions {
                path_period_ns: opts.path_period_ns,
                path_max_poses: opts.path_max_poses,
                ..DeriveOptions::default()
            })
            .with_water(&opts.outlines, opts.seabed.clone());
            Some(DerivedChannels {
                ids,
                deriver,
                out: Vec::new(),
            })
        } else {
            None
        };
        Ok(LogWriter {
            mcap,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            derived,
            seq: HashMap::new(),
            stats: WriteStats::default(),
            buf: Vec::with_capacity(256),
        })
    }

    pub fn stats(&self) -> WriteStats {
        self.stats
    }

    fn channel(&mut self, key: &Bytes, t: u8) -> Result<u16, WriteError> {
        if let Some((id, _)) = self.channels.get(&(key.clone(), t)) {
            return Ok(*id);
        }
        let sid = match self.schemas.get(&t) {
            Some(s) => *s,
            None => {
                let (name, schema) = record::schema(DataType(t));
                let s = self
                    .mcap
                    .add_schema(name, "jsonschema", schema.as_bytes())?;
                self.schemas.insert(t, s);
                s
            }
        };
        let k = String::from_utf8_lossy(key).into_owned();
        let mut meta = BTreeMap::new();
        meta.insert("moos.key".to_string(), k.clone());
        meta.insert(
            "moos.type".to_string(),
            match DataType(t) {
                DataType::DOUBLE => "double",
                DataType::BINARY => "binary",
                _ => "string",
            }
            .to_string(),
        );
        let id = self
            .mcap
            .add_channel(sid, &format!("/{k}"), "json", &meta)?;
        self.channels.insert((key.clone(), t), (id, 0));
        self.stats.channels += 1;
        Ok(id)
    }

    fn next_seq(&mut self, channel: u16) -> u32 {
        let s = self.seq.entry(channel).or_insert(0);
        *s = s.wrapping_add(1);
        *s
    }

    fn put(
        &mut self,
        channel: u16,
        log_ns: u64,
        pub_ns: u64,
        data: &[u8],
    ) -> Result<(), WriteError> {
        let sequence = self.next_seq(channel);
        self.mcap.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence,
                log_time: log_ns,
                publish_time: pub_ns,
            },
            data,
        )?;
        Ok(())
    }

    /// Writes one MOOS message received at `log_ns` (Unix ns), and what it derives.
    pub fn write_moos(&mut self, m: &Message, log_ns: u64) -> Result<(), WriteError> {
        let t = type_byte(m.data_type);
        let id = self.channel(&m.key, t)?;
        let mut data = std::mem::take(&mut self.buf);
        data.clear();
        record::write_into(m, &mut data);
        let r = self.put(id, log_ns, moos_time_ns(m.time), &data);
        self.buf = data;
        r?;
        self.stats.messages += 1;
        if self.derived.is_some() {
            self.derive(m, log_ns)?;
        }
        Ok(())
    }

    /// A `/log` entry (Foxglove's levels: 2 info, 3 warning, 4 error).
    pub fn write_log(
        &mut self,
        log_ns: u64,
        level: u8,
        name: &str,
        text: &str,
    ) -> Result<(), WriteError> {
        let Some(d) = &self.derived else {
            return Ok(());
        };
        let ch = d.ids[Topic::Log as usize];
        let data = foxglove::log(log_ns, level, name, text).to_string();
        self.put(ch, log_ns, log_ns, data.as_bytes())?;
        self.stats.derived += 1;
        Ok(())
    }

    fn derive(&mut self, m: &Message, ns: u64) -> Result<(), WriteError> {
        let Some(d) = self.derived.as_mut() else {
            return Ok(());
        };
        let mut out = std::mem::take(&mut d.out);
        d.deriver.on_message(m, ns, &mut out);
        let ids = d.ids;
        for x in out.drain(..) {
            self.put(ids[x.topic as usize], x.log_ns, x.pub_ns, x.json.as_bytes())?;
            self.stats.derived += 1;
        }
        if let Some(d) = self.derived.as_mut() {
            d.out = out;
        }
        Ok(())
    }

    /// Ends the current chunk and flushes it to the file: everything written so far survives
    /// a crash.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.mcap.flush()?;
        Ok(())
    }

    /// Writes the summary and the footer; returns the underlying writer.
    pub fn finish_into_inner(mut self) -> Result<W, WriteError> {
        self.mcap.finish()?;
        let mut w = self.mcap.into_inner();
        w.flush()?;
        Ok(w)
    }

    /// Writes the summary and the footer.
    pub fn finish(mut self) -> Result<WriteStats, WriteError> {
        self.mcap.finish()?;
        let mut w = self.mcap.into_inner();
        w.flush()?;
        Ok(self.stats)
    }
}
