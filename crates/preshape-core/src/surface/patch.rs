//! A surface patch: its plane or quadric, boundary, area and fit, as segmentation gives it and
//! the planner takes it; and a plane patch's boundary for repeated point-in-polygon tests.

use crate::geometry::{
    all_finite, newell_normal, polygon_area_centroid_2d, Plane, PlaneBasis, Polygon2, P2, P3, V3,
};
use nalgebra::Unit;
use serde::{Deserialize, Serialize};

/// The class of a quadric patch (Besl & Jain's surface types that a grasp can use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum QuadricClass {
    /// A circular cylinder.
    Cylinder,
    /// A sphere.
    Sphere,
    /// Any other quadric (a graph quadric z = f(x, y) in the sensor frame).
    Other,
}

/// The analytic surface a patch was fitted with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Surface {
    /// A plane.
    Plane(PlaneParams),
    /// A quadric patch. `coefficients` are those of
    /// `a x² + b y² + c z² + d xy + e yz + f zx + g x + h y + i z + j = 0` in the planning frame;
    /// `radius` is the principal radius that matters for a fingertip (cylinder or sphere radius),
    /// `convex` whether the patch bulges towards the outward normal.
    Quadric {
        /// Cylinder, sphere or other.
        class: QuadricClass,
        /// The implicit coefficients, planning frame.
        coefficients: [f64; 10],
        /// The radius that matters for a fingertip, m.
        radius: f64,
        /// Whether it bulges towards the outward normal.
        convex: bool,
    },
}

/// A plane patch's plane, planning frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneParams {
    /// Unit normal, outward (out of the object, towards the sensor).
    pub normal: [f64; 3],
    /// `normal · p = offset`.
    pub offset: f64,
}

/// One segmented surface patch.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfacePatch {
    /// Unique within a plan; ids run on across views.
    pub id: u32,
    /// Which striper view it came from.
    pub view: u32,
    /// Plane or quadric, with its parameters.
    pub surface: Surface,
    /// Ordered boundary polygon in the planning frame (for a plane: on the plane).
    pub boundary: Vec<P3>,
    /// Outward unit normal (for a quadric: at the centroid).
    pub normal: Unit<V3>,
    /// The patch's centroid, planning frame, m.
    pub centroid: P3,
    /// m².
    pub area: f64,
    /// Range points in the patch.
    pub point_count: u32,
    /// RMS residual of the surface fit, m.
    pub fit_rms: f64,
    /// The support (table) plane: never a graspable feature.
    pub support: bool,
    /// Not measured: a side of a box-like object that no view saw, inferred from what was
    /// (`objects.hidden_faces`); it has no points.
    pub inferred: bool,
    /// A piece of measured surface (`objects/pieces.rs`): a quadric fitted over a
    /// fingertip-sized disc of an object's points where its segmented patches gave no grasp.
    /// It overlaps the patches those points are in, so its contacts are backed by the points
    /// on its surface there, whatever their label.
    pub piece: bool,
    /// A wall: an upright plane standing on the support, larger than an object's face
    /// (`segmentation.wall_min_width`, `wall_min_height`). Like the support it is never a
    /// feature but a plane no part of the hand may pass through.
    pub wall: bool,
}

/// A patch that cannot be built from what was given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatchError {
    /// A boundary with fewer than three vertices.
    #[error("patch {id}: boundary has {n} vertices, a polygon needs at least 3")]
    TooFewVertices {
        /// The patch.
        id: u32,
        /// Its vertex count.
        n: usize,
    },
    /// A boundary vertex with a non-finite coordinate.
    #[error("patch {id}: boundary vertex {index} is not finite ({x}, {y}, {z})")]
    NotFinite {
        /// The patch.
        id: u32,
        /// The vertex.
        index: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
        /// Its z.
        z: f64,
    },
    /// A degenerate boundary.
    #[error("patch {id}: zero area (degenerate polygon)")]
    ZeroArea {
        /// The patch.
        id: u32,
    },
    /// A boundary that is not planar.
    #[error("patch {id}: polygon is not planar (vertex {index} is {distance:.4} m off its plane, tolerance {tolerance} m)")]
    NotPlanar {
        /// The patch.
        id: u32,
        /// A vertex off the plane.
        index: usize,
        /// How far off, m.
        distance: f64,
        /// How far is allowed, m.
        tolerance: f64,
    },
    /// An outward hint that is zero or not finite.
    #[error("patch {id}: outward hint is not finite or is zero")]
    BadHint {
        /// The patch.
        id: u32,
    },
}

/// Vertices may sit this far off the fitted plane (segmentation noise is well under it).
pub const PLANARITY_TOLERANCE: f64 = 1e-3;

impl SurfacePatch {
    /// A planar patch from its boundary polygon. `outward` picks the normal's sense (any vector
    /// with a positive component along the true outward normal).
    pub fn planar(id: u32, view: u32, boundary: Vec<P3>, outward: V3) -> Result<Self, PatchError> {
        if boundary.len() < 3 {
            return Err(PatchError::TooFewVertices {
                id,
                n: boundary.len(),
            });
        }
        for (index, p) in boundary.iter().enumerate() {
            if !all_finite(p) {
                return Err(PatchError::NotFinite {
                    id,
                    index,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                });
            }
        }
        if !(outward.iter().all(|c| c.is_finite()) && outward.norm() > 0.0) {
            return Err(PatchError::BadHint { id });
        }
        let nw = newell_normal(&boundary);
        let scale = boundary
            .iter()
            .map(|p| (p - boundary[0]).norm())
            .fold(0.0, f64::max);
        if nw.norm() <= 1e-12 * scale.max(1e-12).powi(2) || nw.norm() < 1e-14 {
            return Err(PatchError::ZeroArea { id });
        }
        let mut normal = Unit::new_normalize(nw);
        if normal.dot(&outward) < 0.0 {
            normal = -normal;
        }
        let mean = boundary.iter().fold(V3::zeros(), |s, p| s + p.coords) / boundary.len() as f64;
        let plane = Plane::through(&P3::from(mean), normal);
        for (index, p) in boundary.iter().enumerate() {
            let distance = plane.signed_distance(p).abs();
            if distance > PLANARITY_TOLERANCE {
                return Err(PatchError::NotPlanar {
                    id,
                    index,
                    distance,
                    tolerance: PLANARITY_TOLERANCE,
                });
            }
        }
        let basis = PlaneBasis::new(P3::from(mean), &normal);
        let poly2: Vec<P2> = boundary.iter().map(|p| basis.to_2d(p)).collect();
        let (area, c2) = polygon_area_centroid_2d(&poly2);
        if area.abs() < 1e-10 {
            return Err(PatchError::ZeroArea { id });
        }
        Ok(SurfacePatch {
            id,
            view,
            surface: Surface::Plane(PlaneParams {
                normal: [normal.x, normal.y, normal.z],
                offset: plane.offset,
            }),
            boundary,
            normal,
            centroid: basis.to_3d(&c2),
            area: area.abs(),
            point_count: 0,
            fit_rms: 0.0,
            support: false,
            inferred: false,
            piece: false,
            wall: false,
        })
    }

    /// The patch marked as the support (the table).
    pub fn as_support(mut self) -> Self {
        self.support = true;
        self
    }

    /// The patch's plane, for a planar patch.
    pub fn plane(&self) -> Option<Plane> {
        match &self.surface {
            Surface::Plane(p) => Some(Plane {
                normal: Unit::new_normalize(V3::from(p.normal)),
                offset: p.offset,
            }),
            Surface::Quadric { .. } => None,
        }
    }

    /// Whether it is a plane patch.
    pub fn is_planar(&self) -> bool {
        matches!(self.surface, Surface::Plane(_))
    }

    /// The boundary in the patch plane's 2-D coordinates, with that basis.
    pub fn boundary_2d(&self) -> (PlaneBasis, Vec<P2>) {
        let basis = PlaneBasis::new(self.centroid, &self.normal);
        let poly = self.boundary.iter().map(|p| basis.to_2d(p)).collect();
        (basis, poly)
    }

    /// Lowest and highest boundary point (m, planning-frame z).
    pub fn z_range(&self) -> (f64, f64) {
        self.boundary
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.z), hi.max(p.z))
            })
    }

    /// Range of `p · dir` over the boundary.
    pub fn extent_along(&self, dir: &V3) -> (f64, f64) {
        self.boundary
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let s = p.coords.dot(dir);
                (lo.min(s), hi.max(s))
            })
    }
}

/// A patch's boundary ready for repeated point-in-polygon tests.
#[derive(Debug, Clone)]
pub struct PatchRegion {
    /// The face plane's 2-D basis.
    pub basis: PlaneBasis,
    /// The boundary in that basis.
    pub polygon: Polygon2,
}

impl PatchRegion {
    /// The region of a plane patch (its boundary in its own plane).
    pub fn of(patch: &SurfacePatch) -> Self {
        let (basis, polygon) = patch.boundary_2d();
        PatchRegion {
            basis,
            polygon: Polygon2::new(polygon),
        }
    }

    /// Signed distance from a point on (or near) the patch plane to the boundary, in the plane:
    /// positive inside.
    pub fn boundary_distance(&self, p: &P3) -> f64 {
        self.polygon.boundary_distance(&self.basis.to_2d(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64) -> Vec<P3> {
        vec![
            P3::new(0., 0., z),
            P3::new(0.1, 0., z),
            P3::new(0.1, 0.1, z),
            P3::new(0., 0.1, z),
        ]
    }

    #[test]
    fn planar_patch_has_area_centroid_and_outward_normal() {
        let p = SurfacePatch::planar(1, 0, square(0.2), V3::new(0., 0., -1.)).unwrap();
        assert!((p.area - 0.01).abs() < 1e-12);
        assert!((p.centroid - P3::new(0.05, 0.05, 0.2)).norm() < 1e-12);
        assert!((p.normal.into_inner() - V3::new(0., 0., -1.)).norm() < 1e-12);
        let plane = p.plane().unwrap();
        assert!(plane.signed_distance(&P3::new(0.3, 0.3, 0.1)) > 0.0);
    }

    #[test]
    fn degenerate_patches_are_rejected_with_reasons() {
        let z = V3::z();
        let e = SurfacePatch::planar(3, 0, square(0.)[..2].to_vec(), z).unwrap_err();
        assert!(matches!(e, PatchError::TooFewVertices { n: 2, .. }));
        let line = vec![
            P3::new(0., 0., 0.),
            P3::new(1., 0., 0.),
            P3::new(2., 0., 0.),
        ];
        assert!(matches!(
            SurfacePatch::planar(4, 0, line, z).unwrap_err(),
            PatchError::ZeroArea { .. }
        ));
        let mut bent = square(0.);
        bent[2].z = 0.05;
        let e = SurfacePatch::planar(5, 0, bent, z).unwrap_err();
        assert!(matches!(e, PatchError::NotPlanar { id: 5, .. }), "{e}");
        let mut nan = square(0.);
        nan[1].y = f64::NAN;
        let e = SurfacePatch::planar(6, 0, nan, z).unwrap_err();
        assert!(e.to_string().contains("vertex 1 is not finite"), "{e}");
    }
}
