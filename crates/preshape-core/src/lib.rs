//! Preshape: dextrous-hand precision grasps from range data, after Wren & Fisher, "Planning
//! dextrous hand precision grasps from range data, using preshaping and finger trajectories".
//!
//! The core's modules, lowest first:
//! - [`geometry`], [`config`], [`hand`]: vocabulary, parameters, the hand and its strategies;
//! - [`segmentation`]: range views → [`SurfacePatch`]es ([`surface`], the perception → planning
//!   boundary); [`objects`]: the patches above the support split into objects;
//! - [`planning`]: features → candidate sets → preshape → fitting → verification → quality,
//!   entered through [`plan`], [`plan_among`] and [`reclose`]; each stage is a module of its own;
//! - [`obstacles_of`]: what the views measured, as the obstacles [`plan_among`] checks;
//! - [`plan_views`]: all of it on a set of views, as the node runs it on each pair.
//!
//! This crate is pure: no DDS, no files, no async runtime, no drawing. The simulators are
//! `preshape-sim`'s, the ROS 2 node `preshape-ros`'s.
//!
//! Units are SI throughout; the planning frame has z up (DESIGN.md §1).
//!
//! ```no_run
//! use preshape_core::{plan_views, PlannerConfig, SegmentationParams, ViewInput};
//! # fn views() -> Vec<ViewInput<'static>> { vec![] }
//! let views: Vec<ViewInput> = views(); // organized or unorganized points, sensor pose
//! let cfg = PlannerConfig::default();
//! let out = plan_views(&views, &SegmentationParams::default(), &cfg)?;
//! let best = out.plan.grasps.into_iter().next();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod config;
mod error;
pub mod geometry;
pub mod hand;
pub mod objects;
mod obstacles;
pub mod param;
mod pipeline;
pub mod planning;
pub mod segmentation;
pub mod surface;

pub use config::{PlannerConfig, PlannerParams};
pub use error::Error;
pub use hand::{Digit, HandModel, Strategy};
pub use obstacles::{obstacle_points, obstacles_of, sight_of};
pub use param::ParamError;
pub use pipeline::{plan_measured, plan_views, ViewsPlan};
pub use planning::checked::Checked;
pub use planning::collision::Obstacles;
pub use planning::failure::Failure;
pub use planning::planner::{
    plan, plan_among, plan_objects, reclose, reclose_each, Plan, PlanAttempt, PlannedGrasp,
};
pub use segmentation::{
    segment_view, segment_views, SegmentationParams, ViewInput, ViewSegmentation,
};
pub use surface::SurfacePatch;
