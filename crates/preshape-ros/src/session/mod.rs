//! A planning session over a stream of messages, as the node and `replay` both run it:
//! transforms from `/tf_static` and `/tf` ([`tf`]), the views' clouds paired by stamp
//! ([`pairing`]), and the pair's job through segmentation and planning ([`job`]). [`replay`]
//! drives a session from a bag, without DDS.

pub(crate) mod job;
pub(crate) mod pairing;
mod replay;
mod stream;
pub(crate) mod tf;

pub use job::{plan_pair, PairOutput};
pub use pairing::{Pairer, Push, JUMP_BACK, MAX_AHEAD};
pub use replay::{replay, replay_stream, ReplayOptions, ReplayStats};
pub use stream::{
    view_name, Arrival, Job, Refusal, Session, SessionConfig, DEFAULT_CLOUD_TOPICS,
    DEFAULT_MAX_POINTS, DEFAULT_PAIR_TOLERANCE, DEFAULT_PLANNING_FRAME,
};
pub use tf::{RefusedTransform, TfBuffer, TfRefusal, MAX_FRAMES, MAX_FRAME_NAME, STALE_NS};
