//! MCAP bags in the `ros2` profile (shell): reading and writing them, replaying one through the
//! pipeline without DDS, and recovering one whose recorder was killed.

mod mcap;
mod recover;
mod replay;

pub use mcap::{read, BagError, BagMessage, BagReader, BagWriter, MAX_RECORD};
pub use recover::{recover, same_file, Recovered};
pub use replay::{replay, replay_stream, ReplayOptions, ReplayStats};
