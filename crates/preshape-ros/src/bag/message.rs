//! What a bag holds, message by message, the largest record read, and why reading or writing
//! one fails.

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
    /// Neither MCAP nor sqlite3, or a storage file that cannot be opened as one.
    #[error("{path}: not a readable bag: {why}")]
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
        source: ::mcap::McapError,
    },
    /// A rosbag2 directory whose `metadata.yaml` is missing or says what cannot be read.
    #[error("{path}: {why}")]
    Metadata {
        /// The metadata file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// An sqlite3 storage file that fails part way; what came before was read.
    #[error("{path}: unreadable after message {index} (log time {log_time} ns): {why}")]
    Storage {
        /// The storage file.
        path: String,
        /// Messages read before it.
        index: usize,
        /// The last good message's log time, ns.
        log_time: u64,
        /// What SQLite or the row said.
        why: String,
    },
    /// The MCAP writer failed.
    #[error("writing bag: {0}")]
    Write(#[from] ::mcap::McapError),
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

/// The longest record (and chunk) a bag may hold: 256 MiB, sixteen times a cloud of
/// `max_points` (2²⁰) points of 16 bytes.
pub const MAX_RECORD: usize = 256 << 20;
