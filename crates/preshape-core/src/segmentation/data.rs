//! What segmentation takes and gives: one view's cloud with its sensor pose, the view's
//! patches and labels, and why a view could not be segmented.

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

/// Why a view could not be segmented.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentationError {
    /// No point with a return.
    #[error("view {view}: the cloud is empty")]
    Empty {
        /// The view.
        view: u32,
    },
    /// Width × height does not match the point count.
    #[error("view {view}: width × height = {width} × {height} does not match {points} points")]
    Dimensions {
        /// The view.
        view: u32,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The points it has.
        points: usize,
    },
    /// Fewer valid points than one derivative window needs.
    #[error("view {view}: only {valid} valid points, fewer than one {window} × {window} window")]
    TooFewPoints {
        /// The view.
        view: u32,
        /// Its valid points.
        valid: usize,
        /// The derivative window, pixels.
        window: usize,
    },
    #[error(
        "view {view}: the cloud spans {:.3e} × {:.3e} m, {cells:.3e} grid cells at {resolution} m, \
         more than {max} for its {points} points (a stray point far off, or a sparse cloud?)",
        extent[0],
        extent[1]
    )]
    /// The projected grid would be too large (a stray point far off).
    TooLarge {
        /// The view.
        view: u32,
        /// x and y extent of the finite points, m.
        extent: [f64; 2],
        /// Cells the grid would have.
        cells: f64,
        /// The grid's resolution, m.
        resolution: f64,
        /// The most cells allowed for this many points.
        max: usize,
        /// The view's valid points.
        points: usize,
    },
    /// The sensor pose is not a pose (non-finite, or a zero quaternion).
    #[error("view {view}: the sensor pose is not finite")]
    SensorPose {
        /// The view.
        view: u32,
    },
    /// A parameter out of its range.
    #[error("{0}")]
    Param(#[from] crate::param::ParamError),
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
}
