//! The segmentation's parameters (the node's `segmentation.*`), their defaults and ranges.

use crate::param::ParamError;
use serde::{Deserialize, Serialize};

/// Segmentation parameters (the node's `segmentation.*`), SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationParams {
    /// Derivative window (odd), pixels.
    pub window: usize,
    /// Seeds are same-type pixels whose whole (2e+1)² neighbourhood has their type.
    pub seed_erosion: usize,
    /// Smallest seed, pixels.
    pub min_seed: usize,
    /// Smallest patch kept, pixels.
    pub min_region: usize,
    /// Growth accepts points within this many noise σ of the surface.
    pub residual_sigmas: f64,
    /// Curvature zero thresholds, in noise σ of the curvature estimate.
    pub curvature_sigmas: f64,
    /// Normal agreement for planes / quadrics, rad.
    pub plane_normal_tolerance: f64,
    /// Largest angle between a point's normal and a quadric's during growth, rad.
    pub quadric_normal_tolerance: f64,
    /// Grid spacing for unorganized clouds, m.
    pub grid_resolution: f64,
    /// Horizontal planes within this angle of up, at the lowest height, are the support.
    pub support_tilt: f64,
    /// An upright plane (within `support_tilt`) reaching down to the support is a wall when it
    /// is at least this wide, m, …
    pub wall_min_width: f64,
    /// … and at least this tall above the support, m: larger than the face of anything a hand
    /// grasps.
    pub wall_min_height: f64,
    /// Boundary simplification tolerance, pixels.
    pub boundary_tolerance: f64,
    /// A depth camera's view is grown on blocks of decimation × decimation pixels and its
    /// patches then finished on every pixel (1: every pixel throughout). Pixel counts above
    /// are the camera's pixels either way.
    pub decimation: usize,
}

impl Default for SegmentationParams {
    fn default() -> Self {
        SegmentationParams {
            window: 7,
            seed_erosion: 3,
            min_seed: 30,
            min_region: 60,
            residual_sigmas: 3.0,
            curvature_sigmas: 3.0,
            plane_normal_tolerance: 10f64.to_radians(),
            quadric_normal_tolerance: 15f64.to_radians(),
            grid_resolution: 0.001,
            support_tilt: 10f64.to_radians(),
            wall_min_width: 0.30,
            wall_min_height: 0.20,
            boundary_tolerance: 1.0,
            decimation: 2,
        }
    }
}

impl SegmentationParams {
    /// Checks every parameter's range: the node checks them when it starts, not at its first
    /// pair.
    pub fn validate(&self) -> Result<(), ParamError> {
        let check = |name, value, ok, why| ParamError::check("segmentation", name, value, ok, why);
        let w = self.window;
        check(
            "window",
            w as f64,
            (3..=15).contains(&w) && w % 2 == 1,
            "must be odd, 3..=15",
        )?;
        let n = self.decimation;
        check(
            "decimation",
            n as f64,
            (1..=4).contains(&n),
            "must be 1..=4",
        )?;
        let r = self.grid_resolution;
        check("grid_resolution", r, r > 1e-5, "must be > 1e-5 m")?;
        for (n, v) in [
            ("residual_sigmas", self.residual_sigmas),
            ("curvature_sigmas", self.curvature_sigmas),
            ("plane_normal_tolerance", self.plane_normal_tolerance),
            ("quadric_normal_tolerance", self.quadric_normal_tolerance),
            ("support_tilt", self.support_tilt),
            ("wall_min_width", self.wall_min_width),
            ("wall_min_height", self.wall_min_height),
            ("boundary_tolerance", self.boundary_tolerance),
        ] {
            check(n, v, v > 0.0, "must be positive")?;
        }
        Ok(())
    }
}

impl SegmentationParams {
    /// The parameters for a grid of n × n blocks: pixel counts and widths in blocks.
    pub(super) fn per_block(&self, n: usize) -> SegmentationParams {
        SegmentationParams {
            min_seed: (self.min_seed / (n * n)).max(4),
            min_region: (self.min_region / (n * n)).max(4),
            seed_erosion: (self.seed_erosion / n).max(1),
            ..*self
        }
    }
}
