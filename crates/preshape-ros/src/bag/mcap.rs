//! MCAP bags in the `ros2` profile as rosbag2 writes them: schema encoding `ros2msg` with the
//! message definition text, message encoding `cdr`. Shell code: files.

use super::rosbag2::{Tally, METADATA_FILE};
use super::{BagError, BagMessage, MAX_RECORD};
use crate::wire::msgs::{encode, RosMessage};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

/// An MCAP file opened for reading. Its messages are read through a bounded buffer and decoded
/// one at a time as they are asked for, so a bag of any size replays in about one chunk's
/// memory. The file is read, not memory-mapped: a bag truncated or rewritten while it is read (a
/// recorder that rotates, a copy over it) ends in an error naming the last message read, never
/// in a SIGBUS.
pub(super) struct McapFile {
    path: String,
    file: std::fs::File,
}

impl McapFile {
    /// Opens a file whose first bytes the caller found to be MCAP's magic.
    pub(super) fn open(path: &Path) -> Result<Self, BagError> {
        let p = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|source| BagError::Io {
            path: p.clone(),
            source,
        })?;
        Ok(McapFile { path: p, file })
    }

    /// How many messages the bag holds, from its summary statistics (None when it has none,
    /// as a truncated bag has not).
    pub(super) fn message_count(&self) -> Option<u64> {
        self.summary()
            .and_then(|s| s.stats)
            .map(|s| s.message_count)
    }

    /// The topics of sensor_msgs/PointCloud2 in the bag, sorted, from its summary (`None`
    /// without one: a truncated recording, before `preshape bag recover`).
    pub(super) fn cloud_topics(&self) -> Option<Vec<String>> {
        let summary = self.summary()?;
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

    /// The summary section, read from the file's end through the footer; `None` when the bag
    /// has none or it cannot be read (each record at most [`MAX_RECORD`]).
    fn summary(&self) -> Option<mcap::Summary> {
        use mcap::sans_io::summary_reader::{
            SummaryReadEvent, SummaryReader, SummaryReaderOptions,
        };
        use std::io::Read;
        let size = self.file.metadata().ok()?.len();
        let mut file = At::start(&self.file);
        let mut reader = SummaryReader::new_with_options(
            SummaryReaderOptions::default()
                .with_file_size(size)
                .with_record_length_limit(MAX_RECORD),
        );
        while let Some(event) = reader.next_event() {
            match event.ok()? {
                SummaryReadEvent::ReadRequest(need) => {
                    let n = file.read(reader.insert(need)).ok()?;
                    reader.notify_read(n);
                }
                SummaryReadEvent::SeekRequest(to) => reader.notify_seeked(file.seek(to).ok()?),
            }
        }
        reader.finish()
    }

    /// The messages in file order, counted on from `index` messages read before them (the last
    /// at `log_time`, ns) for the error's words. The first error ends the sequence.
    ///
    /// Damaged files end in an error, never an abort: every record, inside a chunk or not, may
    /// be at most [`MAX_RECORD`] long (a corrupt length would otherwise be allocated as given),
    /// and each chunk's CRC is checked before any of its messages is handed out, so a damaged
    /// chunk yields no garbage clouds.
    pub(super) fn messages(
        &self,
        index: usize,
        log_time: u64,
    ) -> impl Iterator<Item = Result<BagMessage, BagError>> + '_ {
        let p = &self.path;
        let source = std::io::BufReader::with_capacity(1 << 20, At::start(&self.file));
        let mut reader = mcap::io::MessageReader::new_with_options(
            source,
            mcap::sans_io::LinearReaderOptions::default()
                .with_record_length_limit(MAX_RECORD)
                .with_prevalidate_chunk_crcs(true),
        );
        let (mut index, mut log_time) = (index, log_time);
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

/// A reader of a file at its own offset (positioned reads): passes over one bag do not move
/// each other.
struct At<'a> {
    file: &'a std::fs::File,
    pos: u64,
}

impl<'a> At<'a> {
    fn start(file: &'a std::fs::File) -> Self {
        At { file, pos: 0 }
    }
}

impl std::io::Read for At<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        use std::os::unix::fs::FileExt;
        let n = self.file.read_at(buf, self.pos)?;
        self.pos += n as u64;
        Ok(n)
    }
}

impl std::io::Seek for At<'_> {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        let base = match to {
            std::io::SeekFrom::Start(k) => Some(k),
            std::io::SeekFrom::End(d) => self.file.metadata()?.len().checked_add_signed(d),
            std::io::SeekFrom::Current(d) => self.pos.checked_add_signed(d),
        };
        self.pos = base.ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "seek before the file's start",
            )
        })?;
        Ok(self.pos)
    }
}

/// An MCAP writer in the ROS 2 profile: one schema and channel per type and topic. Written to
/// a path without the `.mcap` extension, it makes a rosbag2 directory, as `ros2 bag record -o`
/// does: `NAME/NAME_0.mcap` and, on [`BagWriter::finish`], `NAME/metadata.yaml`.
pub struct BagWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    /// Each topic's channel and its number in the tally.
    channels: HashMap<String, (u16, usize)>,
    sequence: HashMap<u16, u32>,
    tally: Tally,
    /// A rosbag2 directory's metadata file and its storage file's name.
    rosbag2: Option<(PathBuf, String)>,
}

impl BagWriter<std::io::BufWriter<std::fs::File>> {
    /// A new bag at `path`: an MCAP file when `path` ends in `.mcap`, else a new rosbag2
    /// directory (refused if `path` exists).
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let io = |source| BagError::Io {
            path: path.display().to_string(),
            source,
        };
        if path.extension().is_some_and(|e| e == "mcap") {
            let f = std::fs::File::create(path).map_err(io)?;
            return BagWriter::new(std::io::BufWriter::new(f));
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        std::fs::create_dir(path).map_err(io)?;
        let file = format!("{name}_0.mcap");
        let f = std::fs::File::create(path.join(&file)).map_err(io)?;
        let mut w = BagWriter::new(std::io::BufWriter::new(f))?;
        w.rosbag2 = Some((path.join(METADATA_FILE), file));
        Ok(w)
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
            tally: Tally::default(),
            rosbag2: None,
        })
    }

    fn channel(
        &mut self,
        topic: &str,
        schema: (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<(u16, usize), BagError> {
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
        let counted = self.tally.topic(topic, schema.0, message_encoding);
        self.channels.insert(topic.to_string(), (c, counted));
        Ok((c, counted))
    }

    fn put(
        &mut self,
        (channel, counted): (u16, usize),
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        self.tally.message(counted, log_time);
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

    /// Writes the summary and closes the bag; a rosbag2 directory's `metadata.yaml` last, so
    /// that a directory with one holds a whole bag.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.w.finish()?;
        if let Some((path, file)) = &self.rosbag2 {
            std::fs::write(path, self.tally.metadata_yaml(file)).map_err(|source| {
                BagError::Io {
                    path: path.display().to_string(),
                    source,
                }
            })?;
        }
        Ok(())
    }
}
