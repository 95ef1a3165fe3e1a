//! What travels, and how: the message types generated from `msg/` and their CDR encoding,
//! PointCloud2 and depth images as data, the planner's data as GraspPlan, markers and
//! moveit_msgs/Grasp, the QoS profiles by what they carry, the DDS participant as ROS 2
//! users expect it, and the type descriptions it serves (REP 2011).

pub mod convert;
pub mod dds;
pub mod depth;
pub mod moveit;
pub mod msgs;
pub mod pointcloud;
pub mod qos;
pub mod type_description;

pub use dds::{context, dds_environment, type_name};
