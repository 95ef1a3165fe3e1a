//! Bags as rosbag2 writes them: MCAP files in the `ros2` profile, sqlite3 files, and rosbag2
//! directories (`metadata.yaml` beside one or more storage files); reading any of them, writing
//! MCAP files and directories, and recovering an MCAP file whose recorder was killed. Replaying
//! one through the pipeline is the session's ([`crate::session::replay`]).

mod mcap;
mod message;
mod reader;
mod recover;
mod rosbag2;
mod sqlite;

pub use mcap::BagWriter;
pub use message::{BagError, BagMessage, MAX_RECORD};
pub use reader::{read, BagReader};
pub use recover::{recover, same_file, Recovered};
pub use rosbag2::{MAX_FILES, METADATA_FILE};
