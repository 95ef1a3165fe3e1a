//! What segmentation takes and gives: one view's cloud with its sensor pose, and the view's
//! patches and labels.

use crate::surface::SurfacePatch;
use nalgebra::Isometry3;

/// One view's cloud in its sensor frame.
#[derive(Debug, Clone, Copy)]
pub struct ViewInput<'a> {
    /// The view's index (patches say which view they came from).
    pub view: u32,
    /// 1 for an unorganized cloud.
    pub height: usize,
    /// Points per row; the point count for an unorganized cloud.
    pub width: usize,
    /// Points in the sensor frame, m, row by row; NaN where there is no return.
    pub points: &'a [[f32; 3]],
    /// The sensor frame's pose in the planning frame.
    pub sensor_pose: Isometry3<f64>,
}

/// The result for one view.
#[derive(Debug, Clone)]
pub struct ViewSegmentation {
    /// The view's index.
    pub view: u32,
    /// Its patches, in the planning frame.
    pub patches: Vec<SurfacePatch>,
    /// Patch id per input point (0: unlabelled).
    pub labels: Vec<u32>,
    /// Estimated depth noise σ, m (a depth camera's at the view's median depth: it grows as z²).
    pub noise: f64,
    /// How many seeds region growing started from.
    pub seeds: usize,
    /// The depth grid of an organized view (its pixels are rays: what it saw through, see
    /// [`crate::planning::sight`]); `None` for an unorganized cloud.
    pub grid: Option<super::DepthGrid>,
}
