//! Which measured points lie on a piece of measured surface (`objects/pieces.rs`): a piece
//! overlaps the segmented patches its points are in, so its contacts are backed by, and its
//! fingertip may touch, the points on its fitted surface within its disc, whatever their label.

use super::{Shape, SurfacePatch};
use crate::geometry::P3;

/// Points this far off a piece's surface, beyond three times its fit's RMS, are not on it:
/// a quarter millimetre, the order of a striper's and a near depth camera's noise.
const NOISE_ALLOWANCE: f64 = 2.5e-4;

/// A piece's surface and disc, for telling its points.
#[derive(Debug, Clone, Copy)]
pub struct PieceSurface {
    shape: Shape,
    centre: P3,
    reach_sq: f64,
    tolerance: f64,
}

impl PieceSurface {
    /// The surface of `patch` when it is a piece whose quadric rebuilds.
    pub fn of(patch: &SurfacePatch) -> Option<PieceSurface> {
        if !patch.piece {
            return None;
        }
        let shape = Shape::of(patch).ok()?;
        let reach_sq = patch
            .boundary
            .iter()
            .map(|b| (b - patch.centroid).norm_squared())
            .fold(0.0, f64::max);
        Some(PieceSurface {
            shape,
            centre: patch.centroid,
            reach_sq,
            tolerance: 3.0 * patch.fit_rms + NOISE_ALLOWANCE,
        })
    }

    /// Whether a measured point lies on the piece: within its disc and its fit's tolerance of
    /// its surface.
    pub fn holds(&self, q: &P3) -> bool {
        (q - self.centre).norm_squared() <= self.reach_sq
            && self.shape.distance(q).abs() <= self.tolerance
    }
}
