//! MCAP bags in the `ros2` profile as rosbag2 writes them: schema encoding `ros2msg` with the
//! message definition text, message encoding `cdr`. Shell code: files.

use crate::wire::msgs::{encode, RosMessage};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::path::Path;

/// Why a bag could not be read or written; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file could not be opened, mapped or written.
    #[error("{path}: {source}")]
    Io {
        /// The bag.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// An output that is the bag being read: creating it would truncate that bag.
    #[error("{path}: it is the bag being read: give another file")]
    SameFile {
        /// The output as given.
        path: String,
    },
    /// Not an MCAP file, or one without a readable summary.
    #[error("{path}: not a readable MCAP file: {why}")]
    Open {
        /// The bag.
        path: String,
        /// What the MCAP reader said.
        why: String,
    },
    #[error(
        "{path}: corrupt or truncated after message {index} (log time {log_time} ns): {source}"
    )]
    /// A damaged or truncated record; what came before it was read.
    Corrupt {
        /// The bag.
        path: String,
        /// Messages read before the damage.
        index: usize,
        /// The last good message's log time, ns.
        log_time: u64,
        /// The MCAP reader's reason.
        source: mcap::McapError,
    },
    /// The MCAP writer failed.
    #[error("writing bag: {0}")]
    Write(#[from] mcap::McapError),
}

/// One message of a bag, with its channel's schema, as read.
#[derive(Debug, Clone)]
pub struct BagMessage {
    /// The topic.
    pub topic: String,
    /// The message type, `pkg/msg/Type`.
    pub schema_name: String,
    /// `ros2msg` for ROS 2 bags.
    pub schema_encoding: String,
    /// The `.msg` definition text.
    pub schema_data: Vec<u8>,
    /// `cdr` for ROS 2 bags.
    pub message_encoding: String,
    /// When it was recorded, ns.
    pub log_time: u64,
    /// When it was published, ns.
    pub publish_time: u64,
    /// The serialized message.
    pub data: Vec<u8>,
}

/// Reads every message of a bag, in file order, into memory.
pub fn read(path: &Path) -> Result<Vec<BagMessage>, BagError> {
    BagReader::open(path)?.messages().collect()
}

/// A bag opened for reading. The file is memory-mapped and its messages are decoded one at a
/// time as they are asked for, so a bag of any size replays in about one message's memory.
pub struct BagReader {
    path: String,
    map: memmap2::Mmap,
}

impl BagReader {
    /// Memory-maps the bag and checks its structure.
    pub fn open(path: &Path) -> Result<Self, BagError> {
        let p = path.display().to_string();
        let io = |source| BagError::Io {
            path: p.clone(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        // SAFETY: the map is only ever read. Another process rewriting the bag while it is read
        // would show as corruption, or as SIGBUS if it truncated the file: the same terms as any
        // memory-mapped reader (ripgrep, the MCAP tools).
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        if !map.starts_with(mcap::MAGIC) {
            return Err(BagError::Open {
                path: p,
                why: "it does not start with the MCAP magic bytes".into(),
            });
        }
        Ok(BagReader { path: p, map })
    }

    /// How many messages the bag holds, from its summary statistics (None when it has none,
    /// as a truncated bag has not).
    pub fn message_count(&self) -> Option<u64> {
        mcap::Summary::read(&self.map)
            .ok()
            .flatten()
            .and_then(|s| s.stats)
            .map(|s| s.message_count)
    }

    /// The topics of sensor_msgs/PointCloud2 in the bag, sorted, from its summary (`None`
    /// without one: a truncated recording, before `preshape bag recover`).
    pub fn cloud_topics(&self) -> Option<Vec<String>> {
        let summary = mcap::Summary::read(&self.map).ok().flatten()?;
        let mut topics: Vec<String> = summary
            .channels
            .values()
            .filter(|c| {
                c.schema
                    .as_ref()
                    .is_some_and(|s| s.name == "sensor_msgs/msg/PointCloud2")
            })
            .map(|c| c.topic.clone())
            .collect();
        topics.sort();
        topics.dedup();
        Some(topics)
    }

    /// The messages in file order. The first error ends the sequence.
    ///
    /// Damaged files end in an error, never an abort: every record, inside a chunk or not, may
    /// be at most [`MAX_RECORD`] long (a corrupt length would otherwise be allocated as given),
    /// and each chunk's CRC is checked before any of its messages is handed out, so a damaged
    /// chunk yields no garbage clouds.
    pub fn messages(&self) -> impl Iterator<Item = Result<BagMessage, BagError>> + '_ {
        let p = &self.path;
        let mut reader = mcap::io::MessageReader::new_with_options(
            std::io::Cursor::new(&self.map[..]),
            mcap::sans_io::LinearReaderOptions::default()
                .with_record_length_limit(MAX_RECORD)
                .with_prevalidate_chunk_crcs(true),
        );
        let (mut index, mut log_time) = (0usize, 0u64);
        std::iter::from_fn(move || {
            let m = match reader.next()? {
                Ok(m) => m,
                Err(source) => {
                    return Some(Err(BagError::Corrupt {
                        path: p.clone(),
                        index,
                        log_time,
                        source,
                    }))
                }
            };
            let schema = m.channel.schema.as_ref();
            let out = BagMessage {
                topic: m.channel.topic.clone(),
                schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                schema_data: schema.map(|s| s.data.to_vec()).unwrap_or_default(),
                message_encoding: m.channel.message_encoding.clone(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: m.data.into_owned(),
            };
            (index, log_time) = (index + 1, out.log_time);
            Some(Ok(out))
        })
    }
}

/// The longest record (and chunk) a bag may hold: 256 MiB, sixteen times a cloud of
/// `max_points` (2²⁰) points of 16 bytes.
pub const MAX_RECORD: usize = 256 << 20;

/// An MCAP writer in the ROS 2 profile: one schema and channel per type and topic.
pub struct BagWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    channels: HashMap<String, u16>,
    sequence: HashMap<u16, u32>,
}

impl BagWriter<std::io::BufWriter<std::fs::File>> {
    /// A new bag at `path`.
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let f = std::fs::File::create(path).map_err(|source| BagError::Io {
            path: path.display().to_string(),
            source,
        })?;
        BagWriter::new(std::io::BufWriter::new(f))
    }
}

/// Bytes of messages per chunk. The writer keeps an index entry per chunk for the summary, so
/// its memory grows with the chunk count: at the mcap crate's 1 MiB a 256 × 256 cloud filled a
/// chunk, and a 6000-pair replay held 10 MB more than a 600-pair one. 8 MiB holds a few pairs.
const CHUNK_SIZE: u64 = 8 << 20;

impl<W: Write + Seek> BagWriter<W> {
    /// A new bag written to `w`.
    pub fn new(w: W) -> Result<Self, BagError> {
        let w = mcap::WriteOptions::new()
            .chunk_size(Some(CHUNK_SIZE))
            .profile("ros2")
            .library("preshape")
            .create(w)?;
        Ok(BagWriter {
            w,
            channels: HashMap::new(),
            sequence: HashMap::new(),
        })
    }

    fn channel(
        &mut self,
        topic: &str,
        schema: (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, BagError> {
        if let Some(&c) = self.channels.get(topic) {
            return Ok(c);
        }
        let sid = if schema.0.is_empty() {
            0
        } else {
            self.w.add_schema(schema.0, schema.1, schema.2)?
        };
        let c = self
            .w
            .add_channel(sid, topic, message_encoding, &BTreeMap::new())?;
        self.channels.insert(topic.to_string(), c);
        Ok(c)
    }

    fn put(
        &mut self,
        channel: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let seq = self.sequence.entry(channel).or_insert(0);
        *seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time,
            publish_time,
        };
        self.w.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Writes a message, CDR-encoded, on `topic` (its channel and schema are made on first use).
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let c = self.channel(
            topic,
            (T::TYPE_NAME, "ros2msg", T::DEFINITION.as_bytes()),
            "cdr",
        )?;
        self.put(c, log_time, log_time, &encode(msg))
    }

    /// Carries a message read from another bag through untouched.
    pub fn write_raw(&mut self, m: &BagMessage) -> Result<(), BagError> {
        let c = self.channel(
            &m.topic,
            (&m.schema_name, &m.schema_encoding, &m.schema_data),
            &m.message_encoding,
        )?;
        self.put(c, m.log_time, m.publish_time, &m.data)
    }

    /// Writes the summary and closes the bag.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.w.finish()?;
        Ok(())
    }
}
