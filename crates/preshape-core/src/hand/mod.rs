//! The three-digit hand: its model and forward kinematics ([`HandModel`], DESIGN.md §2) and its
//! two grasp strategy sets with their preshapes and closure trajectories ([`Strategy`], §3); the
//! hand as a URDF ([`urdf`]).

mod model;
mod strategy;
mod urdf;

pub use model::{Digit, DigitJoints, HandError, HandModel, HandPosture, JointLimits, JOINT_NAMES};
pub use strategy::{
    aperture, flexion_for_aperture, ApertureOutOfRange, Closure, IncompatibleClosure, Preshape,
    Strategy,
};
pub use urdf::{urdf, PALM_LINK, ROBOT_NAME};
