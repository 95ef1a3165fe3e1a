//! MCAP bags in the `ros2` profile, as rosbag2 writes them: reading and writing them, and
//! recovering one whose recorder was killed. Replaying one through the pipeline is the
//! session's ([`crate::session::replay`]).

mod mcap;
mod recover;

pub use mcap::{read, BagError, BagMessage, BagReader, BagWriter, MAX_RECORD};
pub use recover::{recover, same_file, Recovered};
