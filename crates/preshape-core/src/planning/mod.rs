//! Planning on analytic surface patches in the planning frame, one module per stage of the
//! paper's §2: graspable [`features`], [`candidates`] sets, the [`preshape_choice`], [`fitting`],
//! [`verification`] and [`quality`] (and 3-D force closure in the [`wrench`] space), joined by the [`planner`]; a [`failure`] says why an
//! attempt did not make a grasp. Each runs in a level frame: the [`aperture`] plane's.

pub mod aperture;
pub mod candidates;
pub mod checked;
pub mod collision;
pub mod extent;
pub mod failure;
pub mod features;
pub mod fitting;
pub mod plan;
pub mod planner;
pub mod preshape_choice;
pub mod quality;
pub mod sight;
pub mod verification;
pub mod wrench;
