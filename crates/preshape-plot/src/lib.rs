//! Drawings of a planned grasp the way the paper's figures show them (§3): patch boundaries, the
//! hand at its preshape with links as lines and joints and fingertips as circles, and each
//! fingertip's trajectory from the preshape to its contact, in a 3-D view beside a top view.
//! Part of the shell: [`Figure`] is built from planner data, written as SVG, and rasterised to
//! PNG by resvg.

mod figure;
mod render;

pub use figure::{Figure, MAX_WIDTH};
pub use render::PlotError;
