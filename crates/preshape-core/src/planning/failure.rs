//! Why a candidate set failed with a strategy: reasons a user can act on.

use crate::geometry::P3;
use crate::hand::{ApertureOutOfRange, IncompatibleClosure};
use crate::hand::{Digit, HandError};
use crate::planning::collision::{HandPart, Stage};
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
    /// It would hit the support (table) plane or a wall first.
    HitsSupport,
}

/// Why one candidate set × strategy gave no grasp: specific enough to say which digit, patch or stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    /// A patch whose surface cannot be rebuilt from its parameters.
    #[error("{0}")]
    BadSurface(#[from] crate::surface::ShapeError),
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
    /// The preshape could not be placed at the normals' abduction, nor at any other the search
    /// tried (`planner.accessible_abduction`).
    #[error(
        "{normal}; no other abduction places it either ({tried} tried over the joint's range)"
    )]
    AtNoAbduction {
        /// Why not at the normals' abduction.
        normal: Box<Failure>,
        /// Other abductions tried.
        tried: usize,
    },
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
    /// A part of the hand runs into measured data: at the approach, during a digit's closure
    /// before its contact, or within `clearance` at the final posture.
    #[error("{stage}: the {part} hits {} at ({:.4}, {:.4}, {:.4}) m", patch_text(*.patch), .point.x, .point.y, .point.z)]
    Collision {
        /// When.
        stage: Stage,
        /// Which link or the palm.
        part: HandPart,
        /// What it hits: a patch, or 0 for measured points in no patch.
        patch: u32,
        /// The measured point it hits, planning frame.
        point: P3,
    },
    /// A part of the hand passes through space no view saw free: a view saw the point behind a
    /// measured surface and none saw past it (a shelf board seen from below at its two edges
    /// only).
    #[error("{stage}: the {part} passes through space no view saw free at ({:.4}, {:.4}, {:.4}) m", .point.x, .point.y, .point.z)]
    Unseen {
        /// When.
        stage: Stage,
        /// Which link or the palm.
        part: HandPart,
        /// A point of the part there, planning frame.
        point: P3,
    },
    /// The palm box would pass through the support's plane or a wall's at the approach or the
    /// grasp.
    #[error("the palm reaches through the support plane or a wall at ({:.4}, {:.4}, {:.4}) m", .point.x, .point.y, .point.z)]
    PalmBelowSupport {
        /// A palm box corner beyond the plane, planning frame.
        point: P3,
    },
    /// A contact too near its patch's boundary: it may meet the edge, not the face.
    #[error("{digit}'s contact is {:.1} mm inside patch {patch}'s boundary, under edge_margin + boundary_overshoot = {:.1} mm", .distance * 1e3, .margin * 1e3)]
    NearEdge {
        /// The digit.
        digit: Digit,
        /// Its patch.
        patch: u32,
        /// Distance to the boundary in the face's plane, m (negative: outside).
        distance: f64,
        /// `edge_margin` + `boundary_overshoot`, m.
        margin: f64,
    },
    /// A contact where nothing was measured (a hole or a gap the patch's polygon spans).
    #[error("{digit}'s contact on patch {patch} has {points} measured points of the patch within {:.1} mm, under min_contact_points = {min}", .footprint * 1e3)]
    NoDataAtContact {
        /// The digit.
        digit: Digit,
        /// Its patch.
        patch: u32,
        /// Measured points of the patch near the contact.
        points: usize,
        /// `min_contact_points`.
        min: usize,
        /// `contact_footprint`, m.
        footprint: f64,
    },
    /// A contact on a piece of measured surface at the edge of what was measured: its points
    /// near the contact lie to one side, so what lies beyond (the surface turning away) is
    /// the piece's extrapolation.
    #[error("{digit}'s contact on piece {patch} is at the edge of what was measured: no point on it within {:.1} mm in one quarter around the contact", .footprint * 1e3)]
    DataOnOneSide {
        /// The digit.
        digit: Digit,
        /// Its piece.
        patch: u32,
        /// `contact_footprint`, m.
        footprint: f64,
    },
    /// A contact whose normal disagrees with the measured points around it.
    #[error("{digit}'s contact normal on patch {patch} tilts {:.1}° against the measured points around it, beyond max_normal_error = {:.1}° and what the data's noise allows", .angle.to_degrees(), .max.to_degrees())]
    NormalOffData {
        /// The digit.
        digit: Digit,
        /// Its patch.
        patch: u32,
        /// The tilt of the fitted surface against the measured points there, rad.
        angle: f64,
        /// `max_normal_error`, rad.
        max: f64,
    },
    /// A contact posture that breaks the hand's rules.
    #[error("hand posture: {0}")]
    Posture(#[from] HandError),
}

impl Failure {
    /// Whether the digits reached their features but the grasp is not physically valid (a
    /// collision, a contact at an edge or where nothing was measured): another thumb position
    /// may do.
    pub fn is_invalid_grasp(&self) -> bool {
        matches!(
            self,
            Failure::Collision { .. }
                | Failure::Unseen { .. }
                | Failure::PalmBelowSupport { .. }
                | Failure::NearEdge { .. }
                | Failure::NoDataAtContact { .. }
                | Failure::DataOnOneSide { .. }
                | Failure::NormalOffData { .. }
        )
    }

    /// Whether the preshape could not be placed, so that another abduction might place it
    /// (issue 16): no thumb position keeps every finger on its patch within its travel, an
    /// aperture or abduction out of the hand's range there (the aperture range moves with the
    /// abduction). Not what verification finds once a placement exists (a miss, an edge, a
    /// collision: searching abductions for those costs the most and gained nothing on the shipped
    /// objects), nor friction or an unusable surface.
    pub fn is_inaccessible(&self) -> bool {
        matches!(
            self,
            Failure::NoFeasibleFit { .. }
                | Failure::Aperture(_)
                | Failure::AbductionOutOfRange { .. }
        )
    }
}

fn patch_text(patch: u32) -> String {
    if patch == 0 {
        "measured points in no patch".into()
    } else {
        format!("patch {patch}")
    }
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
        MissKind::HitsSupport => {
            "it would hit the table or a wall, or come within squeeze_travel of one, first"
        }
    }
}
