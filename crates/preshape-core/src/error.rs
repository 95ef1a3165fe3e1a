//! The core's one error type: why a view could not be segmented, why the planner could not run
//! at all, or why a configuration cannot be used, each with its typed reason. (Why one
//! candidate set fails with one strategy is no error: it is a [`Failure`](crate::Failure) in
//! the plan.)

use crate::hand::HandError;
use crate::param::ParamError;

/// Why segmentation or planning could not run, or a configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum Error {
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
    /// No patches were given to plan on.
    #[error("no surface patches to plan on")]
    NoPatches,
    /// Two patches share an id.
    #[error("patch id {0} appears more than once")]
    DuplicateId(u32),
    /// A hand that cannot be built.
    #[error("{0}")]
    Hand(#[from] HandError),
    /// A parameter out of its range.
    #[error("{0}")]
    Param(#[from] ParamError),
    /// A configuration that is not YAML of the expected shape (an unknown field, a wrong type).
    #[error("config: {0}")]
    Yaml(#[from] serde_yaml_ng::Error),
}
