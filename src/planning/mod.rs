//! Planning on analytic surface patches in the planning frame, one module per stage of the
//! paper's §2: graspable [`features`], [`candidates`] sets, the [`preshape_choice`], [`fitting`],
//! [`verification`] and [`quality`], joined by the [`planner`]; a [`failure`] says why an
//! attempt did not make a grasp.

#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod candidates;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod failure;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod features;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod fitting;
pub mod planner;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod preshape_choice;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod quality;
#[allow(missing_docs)] // items here still to be documented (issue 10)
pub mod verification;
