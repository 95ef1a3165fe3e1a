//! Any bag a ROS 2 user has: an MCAP file, an sqlite3 `.db3` file, or a rosbag2 directory
//! (its `metadata.yaml` and storage files, split bags in order), read one message at a time.

use super::mcap::McapFile;
use super::rosbag2::Rosbag2Dir;
use super::sqlite::SqliteFile;
use super::{BagError, BagMessage};
use std::io::Read;
use std::path::Path;

/// A bag opened for reading: its storage files, each opened and checked.
pub struct BagReader {
    parts: Vec<Part>,
}

enum Part {
    Mcap(McapFile),
    Sqlite(SqliteFile),
}

/// Reads every message of a bag, in order, into memory.
pub fn read(path: &Path) -> Result<Vec<BagMessage>, BagError> {
    BagReader::open(path)?.messages().collect()
}

impl BagReader {
    /// Opens a bag: a directory by its `metadata.yaml`, a file by what its first bytes say it is.
    pub fn open(path: &Path) -> Result<Self, BagError> {
        let is_dir = std::fs::metadata(path)
            .map_err(|source| BagError::Io {
                path: path.display().to_string(),
                source,
            })?
            .is_dir();
        let parts = if is_dir {
            let dir = Rosbag2Dir::read(path)?;
            dir.files
                .iter()
                .map(|f| Part::open(f))
                .collect::<Result<_, _>>()?
        } else {
            vec![Part::open(path)?]
        };
        Ok(BagReader { parts })
    }

    /// How many messages the bag holds (None when a file cannot say, as a truncated MCAP file
    /// without its summary cannot).
    pub fn message_count(&self) -> Option<u64> {
        self.parts.iter().map(Part::message_count).sum()
    }

    /// The topics of sensor_msgs/PointCloud2 in the bag, sorted (`None` when a file cannot
    /// say: a truncated recording, before `preshape bag recover`).
    pub fn cloud_topics(&self) -> Option<Vec<String>> {
        let mut topics = Vec::new();
        for p in &self.parts {
            topics.extend(p.cloud_topics()?);
        }
        topics.sort();
        topics.dedup();
        Some(topics)
    }

    /// The messages, file after file, each file's in its order. The first error ends the
    /// sequence; it counts the messages read before it over the whole bag.
    pub fn messages(&self) -> impl Iterator<Item = Result<BagMessage, BagError>> + '_ {
        type Messages<'a> = Box<dyn Iterator<Item = Result<BagMessage, BagError>> + 'a>;
        let mut parts = self.parts.iter();
        let mut current: Option<Messages> = None;
        let (mut index, mut log_time, mut failed) = (0usize, 0u64, false);
        std::iter::from_fn(move || loop {
            if failed {
                return None;
            }
            let messages = match &mut current {
                Some(m) => m,
                None => current.insert(parts.next()?.messages(index, log_time)),
            };
            match messages.next() {
                Some(Ok(m)) => {
                    (index, log_time) = (index + 1, m.log_time);
                    return Some(Ok(m));
                }
                Some(Err(e)) => {
                    failed = true;
                    return Some(Err(e));
                }
                None => current = None,
            }
        })
    }
}

/// The first bytes of an sqlite3 database.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

impl Part {
    fn open(path: &Path) -> Result<Self, BagError> {
        let p = path.display().to_string();
        let mut head = Vec::with_capacity(SQLITE_MAGIC.len());
        std::fs::File::open(path)
            .and_then(|f| f.take(SQLITE_MAGIC.len() as u64).read_to_end(&mut head))
            .map_err(|source| BagError::Io {
                path: p.clone(),
                source,
            })?;
        if head.starts_with(::mcap::MAGIC) {
            Ok(Part::Mcap(McapFile::open(path)?))
        } else if head == SQLITE_MAGIC[..] {
            Ok(Part::Sqlite(SqliteFile::open(path)?))
        } else {
            Err(BagError::Open {
                path: p,
                why: "neither MCAP nor sqlite3: it does not start with either's magic bytes".into(),
            })
        }
    }

    fn message_count(&self) -> Option<u64> {
        match self {
            Part::Mcap(f) => f.message_count(),
            Part::Sqlite(f) => f.message_count(),
        }
    }

    fn cloud_topics(&self) -> Option<Vec<String>> {
        match self {
            Part::Mcap(f) => f.cloud_topics(),
            Part::Sqlite(f) => Some(f.cloud_topics()),
        }
    }

    fn messages(
        &self,
        index: usize,
        log_time: u64,
    ) -> Box<dyn Iterator<Item = Result<BagMessage, BagError>> + '_> {
        match self {
            Part::Mcap(f) => Box::new(f.messages(index, log_time)),
            Part::Sqlite(f) => Box::new(f.messages(index, log_time)),
        }
    }
}
