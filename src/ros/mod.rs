//! The ROS 2 shell: messages (generated from `msg/`), PointCloud2 as data, planner data as
//! GraspPlan and markers, the pair job, the [`Session`] shared by the node and `replay`
//! (transforms → pairing → job), `--ros-args` and parameters, QoS profiles, the grasps as MoveIt
//! 2 takes them and the planning requests (service and action), the node, and the command-line
//! tools that speak DDS.

pub mod args;
pub mod convert;
mod dds;
pub mod depth;
mod error;
mod job;
pub mod moveit;
pub mod msgs;
mod node;
mod on_request;
mod pairing;
mod parameters;
mod params;
pub mod pointcloud;
pub mod qos;
pub mod requests;
pub mod session;
mod tf;
pub mod tools;
mod worker;

pub use dds::{context, dds_environment, type_name};
pub use error::RosError;
pub use job::{plan_pair, PairError, PairOutput};
pub use node::run;
pub use pairing::{Pairer, Push};
pub use params::{
    configure, declared_parameters, Mode, NodeParams, WireMapping, MAX_PAIR_TOLERANCE,
};
pub use session::{Session, SessionConfig};
pub use tf::{RefusedTransform, TfBuffer, TfRefusal};
