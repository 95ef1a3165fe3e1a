//! Preshape: dextrous-hand precision grasps from range data, after Wren & Fisher, "Planning
//! dextrous hand precision grasps from range data, using preshaping and finger trajectories".
//!
//! The core is pure functions from data to data, one module per pipeline stage:
//! [`hand`] and [`strategy`] (the hand and its two strategy sets), [`features`], [`candidates`],
//! [`preshape`], [`fitting`], [`verification`], [`quality`], joined by [`planner`].
//! Units are SI throughout; the planning frame has z up.

pub mod bag;
pub mod candidates;
pub mod config;
pub mod convert;
pub mod failure;
pub mod features;
pub mod fitting;
pub mod geometry;
pub mod hand;
pub mod hoover;
pub mod msgs;
pub mod node;
pub mod obj;
pub mod objects;
pub mod pairing;
pub mod pcd;
pub mod pipeline;
pub mod planner;
pub mod plot;
pub mod pointcloud;
pub mod preshape;
pub mod quality;
pub mod replay;
pub mod rosargs;
pub mod scene;
pub mod segmentation;
pub mod strategy;
pub mod striper;
pub mod surface;
pub mod verification;

pub use config::{PlannerConfig, PlannerParams};
pub use hand::{Digit, HandModel};
pub use planner::{plan, Plan, PlannedGrasp};
pub use strategy::Strategy;
pub use surface::SurfacePatch;
