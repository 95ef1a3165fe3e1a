//! Segmentation of one striper view into planar and quadric surface patches (paper §2.1,
//! DESIGN.md §4.2): local derivatives → H, K → the eight HK surface types → seeds from the
//! interiors of large same-type regions → region growing by plane and quadric fits (variable
//! order: a plane first, a graph quadric when the plane does not fit) with residual and normal
//! tests → a residual-only competitive fill of the edge margins the derivative window could not
//! see → patches in the planning frame. The table is found and marked as the support.
//!
//! Input clouds may be organized (width × height, NaN for no return) or not. Organized clouds on a
//! regular x/y grid are used as they are; any other cloud is projected onto a regular grid along
//! the sensor's optical axis (the nearest point per cell), and labels map back to every input
//! point through its cell.

mod boundary;
mod data;
mod decimation;
mod derivatives;
mod fit;
mod flying;
mod grid;
mod grow;
mod margins;
mod params;
mod patch;
mod projection;
mod regions;
mod seeds;
mod support;
mod view;

pub use data::{ViewInput, ViewSegmentation};
pub use grid::{DepthGrid, Projection};
pub use params::SegmentationParams;
pub use view::{segment_view, segment_views};
