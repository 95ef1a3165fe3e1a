//! MCAP bags in the `ros2` profile (shell): reading and writing them, and replaying one through
//! the pipeline without DDS.

mod mcap;
mod replay;

pub use mcap::{read, BagError, BagMessage, BagReader, BagWriter, MAX_RECORD};
pub use replay::{replay, replay_stream, ReplayOptions, ReplayStats};
