//! rosbag2's sqlite3 storage (`.db3`, Humble's default): tables `topics` and `messages`, and
//! from Iron on `message_definitions`. Read through the system's SQLite, read-only, in the order
//! the messages were written, a few at a time. Shell code: files.

use super::{BagError, BagMessage, MAX_RECORD};
use rusqlite::types::Value;
use rusqlite::{Connection, OpenFlags, OptionalExtension};
use std::collections::HashMap;
use std::path::Path;

/// The most topics one storage file may declare.
const MAX_TOPICS: usize = 10_000;

/// Messages fetched per query: a batch of clouds stays a few of them in memory.
const BATCH: i64 = 8;

/// An sqlite3 storage file opened for reading.
pub(super) struct SqliteFile {
    path: String,
    db: Connection,
    topics: HashMap<i64, Topic>,
}

/// What stops reading a storage file part way.
#[derive(Debug, thiserror::Error)]
enum Fault {
    #[error("{0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("message row {row}: topic id {topic} is not in topics")]
    UnknownTopic { row: i64, topic: i64 },
    #[error("message row {row}: timestamp {time} ns is before 1970")]
    Timestamp { row: i64, time: i64 },
    #[error("message row {row}: {bytes} bytes, over the {MAX_RECORD} read")]
    TooLarge { row: i64, bytes: i64 },
    #[error("message row {row}: data is {kind}, not a blob")]
    NotBlob { row: i64, kind: String },
    #[error("{table}: {source}")]
    Table {
        table: &'static str,
        source: rusqlite::Error,
    },
    #[error("more than {MAX_TOPICS} topics")]
    TooManyTopics,
}

/// A row of `topics`, with its type's definition.
struct Topic {
    name: String,
    ty: String,
    format: String,
    definition: (String, Vec<u8>),
}

impl SqliteFile {
    /// Opens the file read-only and reads its topics. A file that is not SQLite, or has no
    /// `messages` and `topics` tables, is refused with the reason.
    pub(super) fn open(path: &Path) -> Result<Self, BagError> {
        let p = path.display().to_string();
        let open = |why: String| BagError::Open {
            path: p.clone(),
            why,
        };
        let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let db = Connection::open_with_flags(path, flags).map_err(|e| open(e.to_string()))?;
        // The file is untrusted: no SQL functions from its schema, and every page's cells
        // checked as they are read.
        db.execute_batch("PRAGMA trusted_schema = OFF; PRAGMA cell_size_check = ON;")
            .map_err(|e| open(e.to_string()))?;
        for table in ["messages", "topics"] {
            if !has_table(&db, table).map_err(|e| open(e.to_string()))? {
                return Err(open(format!("not a rosbag2 sqlite3 bag: no {table} table")));
            }
        }
        let topics = topics(&db).map_err(|e| open(e.to_string()))?;
        Ok(SqliteFile {
            path: p,
            db,
            topics,
        })
    }

    /// How many messages the file holds.
    pub(super) fn message_count(&self) -> Option<u64> {
        self.db
            .query_row("SELECT count(*) FROM messages", [], |r| r.get::<_, i64>(0))
            .ok()
            .map(|n| n.max(0) as u64)
    }

    /// The topics of sensor_msgs/PointCloud2.
    pub(super) fn cloud_topics(&self) -> Vec<String> {
        self.topics
            .values()
            .filter(|t| t.ty == "sensor_msgs/msg/PointCloud2")
            .map(|t| t.name.clone())
            .collect()
    }

    /// The messages in the order they were written, counted on from `index` messages read
    /// before them (the last at `log_time`, ns). The first error ends the sequence.
    pub(super) fn messages(
        &self,
        index: usize,
        log_time: u64,
    ) -> impl Iterator<Item = Result<BagMessage, BagError>> + '_ {
        let (mut index, mut log_time) = (index, log_time);
        let (mut after, mut batch, mut done) = (i64::MIN, std::collections::VecDeque::new(), false);
        std::iter::from_fn(move || {
            if batch.is_empty() && !done {
                match self.batch(after) {
                    Ok(rows) => {
                        done = (rows.len() as i64) < BATCH;
                        batch.extend(rows);
                    }
                    Err(why) => {
                        done = true;
                        return Some(Err(self.broken(index, log_time, why)));
                    }
                }
            }
            let (id, m) = batch.pop_front()?;
            after = id;
            let m = match m {
                Ok(m) => m,
                Err(why) => {
                    (done, batch) = (true, Default::default());
                    return Some(Err(self.broken(index, log_time, why)));
                }
            };
            (index, log_time) = (index + 1, m.log_time);
            Some(Ok(m))
        })
    }

    fn broken(&self, index: usize, log_time: u64, why: Fault) -> BagError {
        BagError::Storage {
            path: self.path.clone(),
            index,
            log_time,
            why: why.to_string(),
        }
    }

    /// The next [`BATCH`] messages after row `after`, each with its row id. A blob over
    /// [`MAX_RECORD`] is not fetched.
    #[allow(clippy::type_complexity)]
    fn batch(&self, after: i64) -> Result<Vec<(i64, Result<BagMessage, Fault>)>, Fault> {
        let mut q = self.db.prepare_cached(
            "SELECT id, topic_id, timestamp, length(data), \
                 CASE WHEN length(data) <= ?2 THEN data END \
                 FROM messages WHERE id > ?1 ORDER BY id LIMIT ?3",
        )?;
        let rows = q.query_map((after, MAX_RECORD as i64, BATCH), |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, i64>(2)?,
                r.get::<_, Option<i64>>(3)?,
                r.get::<_, Value>(4)?,
            ))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (id, topic, time, len, data) = row?;
            out.push((id, self.message(id, topic, time, len, data)));
        }
        Ok(out)
    }

    /// One row as a message, or what is wrong with it.
    fn message(
        &self,
        id: i64,
        topic: i64,
        time: i64,
        len: Option<i64>,
        data: Value,
    ) -> Result<BagMessage, Fault> {
        let t = self
            .topics
            .get(&topic)
            .ok_or(Fault::UnknownTopic { row: id, topic })?;
        let time = u64::try_from(time).map_err(|_| Fault::Timestamp { row: id, time })?;
        let data = match (data, len) {
            (Value::Blob(data), _) => data,
            (Value::Null, Some(bytes)) => return Err(Fault::TooLarge { row: id, bytes }),
            (other, _) => {
                let kind = format!("{:?}", other.data_type());
                return Err(Fault::NotBlob { row: id, kind });
            }
        };
        Ok(BagMessage {
            topic: t.name.clone(),
            schema_name: t.ty.clone(),
            schema_encoding: t.definition.0.clone(),
            schema_data: t.definition.1.clone(),
            message_encoding: t.format.clone(),
            log_time: time,
            publish_time: time,
            data,
        })
    }
}

fn has_table(db: &Connection, name: &str) -> rusqlite::Result<bool> {
    db.query_row(
        "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1",
        [name],
        |_| Ok(()),
    )
    .optional()
    .map(|r| r.is_some())
}

/// The `topics` table, each with its type's definition: the file's own (`message_definitions`,
/// Iron and later), else the one preshape knows, else none.
fn topics(db: &Connection) -> Result<HashMap<i64, Topic>, Fault> {
    let table = |table| move |source| Fault::Table { table, source };
    let definitions = definitions(db).map_err(table("message_definitions"))?;
    let mut q = db
        .prepare(
            "SELECT id, name, type, serialization_format FROM topics \
             WHERE length(name) <= 1024 AND length(type) <= 256 LIMIT ?1",
        )
        .map_err(table("topics"))?;
    let rows = q
        .query_map([MAX_TOPICS as i64 + 1], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?))
        })
        .map_err(table("topics"))?;
    let mut out = HashMap::new();
    for row in rows {
        let (id, name, ty, format): (i64, String, String, String) = row.map_err(table("topics"))?;
        if out.len() == MAX_TOPICS {
            return Err(Fault::TooManyTopics);
        }
        let definition = definitions
            .get(&ty)
            .cloned()
            .or_else(|| known_definition(&ty))
            .unwrap_or_default();
        out.insert(
            id,
            Topic {
                name,
                ty,
                format,
                definition,
            },
        );
    }
    Ok(out)
}

/// `message_definitions` by type: (encoding, text), those with text only.
fn definitions(db: &Connection) -> rusqlite::Result<HashMap<String, (String, Vec<u8>)>> {
    let mut out = HashMap::new();
    if !has_table(db, "message_definitions")? {
        return Ok(out);
    }
    let mut q = db.prepare(
        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions \
         WHERE length(encoded_message_definition) BETWEEN 1 AND 1048576 \
         AND length(topic_type) <= 256 LIMIT ?1",
    )?;
    let rows = q.query_map([MAX_TOPICS as i64], |r| {
        Ok((r.get(0)?, r.get(1)?, r.get::<_, String>(2)?))
    })?;
    for row in rows {
        let (ty, encoding, text): (String, String, String) = row?;
        out.insert(ty, (encoding, text.into_bytes()));
    }
    Ok(out)
}

/// The `.msg` definition of a type preshape knows.
fn known_definition(ty: &str) -> Option<(String, Vec<u8>)> {
    let text = crate::wire::msgs::definition_of(ty)?;
    Some(("ros2msg".to_string(), text.as_bytes().to_vec()))
}
