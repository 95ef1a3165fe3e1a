//! The command-line tools that speak DDS as the ROS 2 CLI does: `play`, `echo`, `record`,
//! `param`. Each makes its own node on its own participant.

// `with_known_type!(name, T => body, otherwise)`: the message types `play`, `echo` and `record`
// know, by ROS 2 type name; build.rs writes one arm per type under msg/. Included before the
// tools' modules, so that they see it.
include!(concat!(env!("OUT_DIR"), "/known_types.rs"));

mod echo;
mod options;
mod param;
mod play;
mod record;
mod types;

pub use echo::{echo, to_yaml};
pub use options::MAX_SECONDS;
pub use param::param;
pub use play::play;
pub use record::record;
pub use types::guess_type;
