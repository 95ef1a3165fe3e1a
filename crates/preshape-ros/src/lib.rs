//! The ROS 2 shell around [`preshape_core`], in wings by concern, each using only those above
//! it in this list:
//! - [`wire`]: what travels — message types generated from `msg/`, their CDR encoding,
//!   PointCloud2 and depth images as data, the plan as GraspPlan, markers and moveit_msgs/Grasp,
//!   the QoS profiles, the DDS participant;
//! - [`bag`]: MCAP bags as rosbag2 writes them, and their recovery;
//! - [`session`]: transforms, pairing by stamp and the pair's job, shared by the node and
//!   [`session::replay`], which drives a session from a bag;
//! - [`node`]: the node that runs a session on DDS;
//! - [`tools`]: `play`, `echo`, `record` and `param`, as the ROS 2 command line has them.
//!
//! [`RosError`] is the shell's one error type.

pub mod bag;
mod error;
pub mod node;
pub mod session;
pub mod tools;
pub mod wire;

pub use error::RosError;
