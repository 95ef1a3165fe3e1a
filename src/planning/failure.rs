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
    /// A feature kind this stage does not plan on.
    #[error("patch {patch}: {what} features are not supported by the planar preshape stage yet")]
    Unsupported {
        /// The patch.
        patch: u32,
        /// What kind of feature it is.
        what: &'static str,
    },
    /// A feature the aperture plane does not cut.
    #[error("patch {patch}'s normal is vertical: it has no trace in the aperture plane")]
    NoTrace {
        /// The patch.
        patch: u32,
    },
    /// Finger features that would need more abduction than the hand has.
    #[error("the fingers would need abduction {needed:.3} rad, beyond the limit {max:.3} rad")]
    AbductionOutOfRange {
        /// The abduction the finger features call for, rad.
        needed: f64,
        /// The hand's limit, rad.
        max: f64,
    },
    /// An aperture the strategy cannot open to.
    #[error("{0}")]
    Aperture(#[from] ApertureOutOfRange),
    /// No height band where every trajectory meets its feature.
    #[error("no aperture-plane height lets the fingertip trajectories overlap their features vertically")]
    NoVerticalOverlap,
    /// No thumb sample from which every projected trajectory reaches its feature.
    #[error("no thumb position over patch {thumb} ({samples} samples at {resolution} m) lets every projected trajectory reach its feature inside its boundary within the digit's travel ({why})")]
    NoFeasibleFit {
        /// The thumb feature.
        thumb: u32,
        /// Thumb samples tried.
        samples: usize,
        /// Their spacing, m.
        resolution: f64,
        /// What the best-placed samples ran into.
        why: String,
    },
    /// A digit whose 3-D sweep misses its feature at every height shift.
    #[error("{digit} trajectory misses patch {patch} at every height within ±{max_shift} m ({})", miss_text(*.kind))]
    Miss {
        /// The digit.
        digit: Digit,
        /// Its target feature.
        patch: u32,
        /// How it misses (at the fitted height).
        kind: MissKind,
        /// The largest height shift tried, m.
        max_shift: f64,
    },
    /// Contacts with no static equilibrium at any friction.
    #[error("the contacts admit no static equilibrium in the aperture plane at any friction")]
    NoEquilibrium,
    /// A grasp that needs more friction than allowed.
    #[error("the grasp needs friction μ = {needed:.3}, above max_friction_coefficient = {max}")]
    InsufficientFriction {
        /// The least friction coefficient the contacts need.
        needed: f64,
        /// `max_friction_coefficient`.
        max: f64,
    },
    /// A preshape closed along trajectories it is not on.
    #[error("{0}")]
    Closure(#[from] IncompatibleClosure),
    /// A grasp's patch that is not among those given.
    #[error("patch {patch} is not among the patches given")]
    MissingPatch {
        /// The id asked for.
        patch: u32,
    },
    /// A contact posture that breaks the hand's rules.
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
