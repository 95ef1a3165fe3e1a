//! Fitting the preshape to the features (paper §2.3): sample thumb-tip contact positions over the
//! thumb feature from its centre, and for each place the hand along the opposition axis so that
//! the variance of the three distances along the fingertip trajectories' projections into the
//! aperture plane is least; move off the centre only for a useful decrease. The aperture plane's
//! height is bounded to maximise the vertical overlap of the trajectories and their features.
//! This fixes the wrist pose.

mod curved;
mod planar;
mod search;
mod trajectory;

pub use curved::refine_abduction;
pub use planar::{fit, fit_ranked};
pub use search::Fit;
pub use trajectory::{height_band, trajectories, DigitTrajectory};
