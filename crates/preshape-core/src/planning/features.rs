//! Graspable features (paper §1.2, §2.1): patches large enough for a fingertip, with curvature that
//! suits a soft fingertip, and a normal that fingertips moving in the aperture plane can meet.

use crate::config::PlannerParams;
use crate::geometry::all_finite;
use crate::hand::HandModel;
use crate::surface::{Shape, Surface, SurfacePatch};

/// Why a patch is or is not a graspable feature.
#[derive(Debug, Clone, PartialEq)]
pub enum FeatureVerdict {
    /// A graspable feature.
    Graspable,
    /// The support plane (the table): never a feature, an obstacle.
    Support,
    /// A wall (an upright support plane): never a feature, an obstacle.
    Wall,
    /// A patch whose data cannot be used, with the reason.
    Invalid(String),
    /// Smaller than a fingertip needs.
    TooSmall {
        /// Its area, m².
        area: f64,
        /// `min_feature_area`, m².
        min: f64,
    },
    /// Too narrow, in some direction of its plane, to hold a contact with its edge margin on
    /// both sides.
    TooNarrow {
        /// Its narrowest width, m.
        width: f64,
        /// Twice `edge_margin + boundary_overshoot`, or `min_feature_width` if wider, m.
        min: f64,
    },
    /// Normal more than `max` from horizontal (e.g. the top face); for a curved patch, every
    /// normal of it.
    TooSteep {
        /// The normal's angle from horizontal, rad.
        tilt: f64,
        /// `max_normal_tilt`, rad.
        max: f64,
    },
    /// A concave quadric: a soft fingertip cannot rest on it.
    Concave,
    /// On an object the selection did not pick (`objects.selection`).
    NotSelected {
        /// The patch's object.
        object: u32,
    },
    /// Too little of it stands above the support to be part of an object.
    OnNoObject,
    /// Curved more tightly than the fingertip.
    TooCurved {
        /// Its radius of curvature, m.
        radius: f64,
        /// The fingertip's radius, m.
        fingertip_radius: f64,
    },
}

impl FeatureVerdict {
    /// Whether the patch is a graspable feature.
    pub fn is_graspable(&self) -> bool {
        matches!(self, FeatureVerdict::Graspable)
    }
}

impl std::fmt::Display for FeatureVerdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FeatureVerdict::Graspable => write!(f, "graspable"),
            FeatureVerdict::Support => write!(f, "the support (table) plane"),
            FeatureVerdict::Wall => write!(f, "a wall: an upright support plane"),
            FeatureVerdict::Invalid(s) => write!(f, "invalid patch: {s}"),
            FeatureVerdict::TooSmall { area, min } => {
                write!(
                    f,
                    "too small for a fingertip ({area:.2e} m² < {min:.2e} m²)"
                )
            }
            FeatureVerdict::TooNarrow { width, min } => write!(
                f,
                "too narrow for a contact with its edge margin on both sides, or min_feature_width ({width:.4} m < {min:.4} m)"
            ),
            FeatureVerdict::TooSteep { tilt, max } => write!(
                f,
                "normal {:.1}° from horizontal (> {:.1}°): not reachable in the aperture plane",
                tilt.to_degrees(),
                max.to_degrees()
            ),
            FeatureVerdict::Concave => write!(f, "concave: a soft fingertip gets no good contact"),
            FeatureVerdict::NotSelected { object } => {
                write!(
                    f,
                    "on object {object}, which objects.selection did not pick"
                )
            }
            FeatureVerdict::OnNoObject => {
                write!(f, "on no object: too little of it stands above the support")
            }
            FeatureVerdict::TooCurved {
                radius,
                fingertip_radius,
            } => write!(
                f,
                "radius {radius:.4} m is below the fingertip radius {fingertip_radius:.4} m"
            ),
        }
    }
}

/// A patch whose data cannot be used, with the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidPatch(pub String);

/// Checks what a patch from outside the core must satisfy before any geometry is done with it.
pub fn validate_patch(p: &SurfacePatch) -> Result<(), InvalidPatch> {
    if p.boundary.len() < 3 {
        return Err(InvalidPatch(format!(
            "boundary has {} vertices",
            p.boundary.len()
        )));
    }
    if let Some(i) = p.boundary.iter().position(|v| !all_finite(v)) {
        return Err(InvalidPatch(format!("boundary vertex {i} is not finite")));
    }
    if !(all_finite(&p.centroid) && p.normal.iter().all(|c| c.is_finite())) {
        return Err(InvalidPatch("centroid or normal is not finite".into()));
    }
    if (p.normal.norm() - 1.0).abs() > 1e-6 {
        return Err(InvalidPatch("normal is not a unit vector".into()));
    }
    if !(p.area.is_finite() && p.area > 0.0) {
        return Err(InvalidPatch(format!("area {} is not positive", p.area)));
    }
    if let Some(plane) = p.plane() {
        if !(plane.offset.is_finite() && plane.normal.iter().all(|c| c.is_finite())) {
            return Err(InvalidPatch("plane parameters are not finite".into()));
        }
        if let Some(i) = p
            .boundary
            .iter()
            .position(|v| plane.signed_distance(v).abs() > crate::surface::PLANARITY_TOLERANCE)
        {
            return Err(InvalidPatch(format!(
                "boundary vertex {i} is off the patch plane"
            )));
        }
    }
    Ok(())
}

/// Classifies one patch.
pub fn classify(p: &SurfacePatch, hand: &HandModel, params: &PlannerParams) -> FeatureVerdict {
    if let Err(InvalidPatch(s)) = validate_patch(p) {
        return FeatureVerdict::Invalid(s);
    }
    if p.support {
        return FeatureVerdict::Support;
    }
    if p.wall {
        return FeatureVerdict::Wall;
    }
    if p.area < params.min_feature_area {
        return FeatureVerdict::TooSmall {
            area: p.area,
            min: params.min_feature_area,
        };
    }
    // A sphere meets a face at a point: the face needs room for that point with the edge
    // margin all round. Whether the fingertip clears the neighbouring faces is the collision
    // checks' question, not a width's.
    let width = narrowest_width(p);
    let min_width = (2.0 * params.contact_margin()).max(params.min_feature_width);
    if width < min_width {
        return FeatureVerdict::TooNarrow {
            width,
            min: min_width,
        };
    }
    if let Surface::Quadric { convex, radius, .. } = p.surface {
        if !convex {
            return FeatureVerdict::Concave;
        }
        if radius < hand.fingertip_radius {
            return FeatureVerdict::TooCurved {
                radius,
                fingertip_radius: hand.fingertip_radius,
            };
        }
    }
    let tilt = match reachable_tilt(p) {
        Ok(t) => t,
        Err(e) => return FeatureVerdict::Invalid(e.to_string()),
    };
    if tilt > params.max_normal_tilt {
        return FeatureVerdict::TooSteep {
            tilt,
            max: params.max_normal_tilt,
        };
    }
    FeatureVerdict::Graspable
}

/// The least angle from horizontal of the patch's normals: a plane's one normal; on a curved
/// patch, the least over its centroid and boundary, since the aperture plane may cut it where
/// its surface is steepest (a sphere's equator, a lying cylinder's side).
pub fn reachable_tilt(p: &SurfacePatch) -> Result<f64, crate::surface::ShapeError> {
    let tilt = |n: &crate::geometry::V3| n.z.clamp(-1.0, 1.0).asin().abs();
    if p.is_planar() {
        return Ok(tilt(&p.normal));
    }
    let shape = Shape::of(p)?;
    Ok(std::iter::once(&p.centroid)
        .chain(&p.boundary)
        .map(|q| tilt(&shape.normal_at(q)))
        .fold(f64::INFINITY, f64::min))
}

/// The patch's smaller extent in its plane, along the horizontal and the up-slope directions.
pub fn narrowest_width(p: &SurfacePatch) -> f64 {
    let (_, poly) = p.boundary_2d();
    let span = |f: fn(&crate::geometry::P2) -> f64| {
        let (lo, hi) = poly
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(f(q)), hi.max(f(q)))
            });
        hi - lo
    };
    span(|q| q.x).min(span(|q| q.y))
}
