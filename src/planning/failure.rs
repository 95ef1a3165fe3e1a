//! Why a candidate set failed with a strategy: reasons a user can act on.

use crate::hand::{ApertureOutOfRange, IncompatibleClosure};
use crate::hand::{Digit, HandError};
use serde::{Deserialize, Serialize};

/// How one digit's trajectory failed to reach its feature.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MissKind {
    /// The swept fingertip never comes within a fingertip radius of the feature's surface.
    NeverReaches,
    /// It reaches the surface, but outside the patch boundary.
    OutsideBoundary,
    /// It already touches or penetrates the surface at the preshape.
    StartsInside,
    /// It would hit the support (table) plane first.
    HitsSupport,
}

/// Why one candidate set × strategy gave no grasp: specific enough to say which digit, patch or stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    #[error("patch {patch}: {what} features are not supported by the planar preshape stage yet")]
    Unsupported { patch: u32, what: &'static str },
    #[error("patch {patch}'s normal is vertical: it has no trace in the aperture plane")]
    NoTrace { patch: u32 },
    #[error("the fingers would need abduction {needed:.3} rad, beyond the limit {max:.3} rad")]
    AbductionOutOfRange { needed: f64, max: f64 },
    #[error("{0}")]
    Aperture(#[from] ApertureOutOfRange),
    #[error("no aperture-plane height lets the fingertip trajectories overlap their features vertically")]
    NoVerticalOverlap,
    #[error("no thumb position over patch {thumb} ({samples} samples at {resolution} m) lets every projected trajectory reach its feature inside its boundary within the digit's travel ({why})")]
    NoFeasibleFit {
        thumb: u32,
        samples: usize,
        resolution: f64,
        why: String,
    },
    #[error("{digit} trajectory misses patch {patch} at every height within ±{max_shift} m ({})", miss_text(*.kind))]
    Miss {
        digit: Digit,
        patch: u32,
        kind: MissKind,
        max_shift: f64,
    },
    #[error("the contacts admit no static equilibrium in the aperture plane at any friction")]
    NoEquilibrium,
    #[error("the grasp needs friction μ = {needed:.3}, above max_friction_coefficient = {max}")]
    InsufficientFriction { needed: f64, max: f64 },
    #[error("{0}")]
    Closure(#[from] IncompatibleClosure),
    #[error("patch {patch} is not among the patches given")]
    MissingPatch { patch: u32 },
    #[error("hand posture: {0}")]
    Posture(#[from] HandError),
}

impl MissKind {
    /// "it never reaches the surface", …
    pub fn describe(self) -> &'static str {
        miss_text(self)
    }
}

fn miss_text(k: MissKind) -> &'static str {
    match k {
        MissKind::NeverReaches => "it never reaches the surface",
        MissKind::OutsideBoundary => "it meets the surface outside the patch boundary",
        MissKind::StartsInside => "the preshape already penetrates the surface",
        MissKind::HitsSupport => "it would hit the table first",
    }
}
