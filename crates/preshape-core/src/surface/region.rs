//! Where on its surface a patch lies: a chart that flattens the surface near the patch (a plane's
//! own coordinates, a cylinder unrolled, a sphere by azimuthal equidistance, any other quadric
//! projected on its tangent plane at the centroid) and the boundary as a polygon in it. Distances
//! in the chart are distances along the surface for planes and cylinders, and radially for
//! spheres, so edge margins mean what they say on curved patches too.

use super::{Shape, SurfacePatch};
use crate::geometry::{PlaneBasis, Polygon2, P2, P3, V3};
use nalgebra::Unit;

/// A flattening of a patch's surface near the patch.
#[derive(Debug, Clone, Copy)]
pub enum Chart {
    /// Orthographic onto a plane (exact for a plane patch).
    Plane(PlaneBasis),
    /// A cylinder unrolled: u = radius × angle from the centroid's, v along the axis.
    Cylinder {
        /// The axis point from which v is measured.
        point: P3,
        /// The axis.
        axis: V3,
        /// Radial direction of the centroid (angle 0).
        e1: V3,
        /// `axis × e1`.
        e2: V3,
        /// m.
        radius: f64,
    },
    /// Azimuthal equidistant about the centroid's direction from the centre.
    Sphere {
        /// The centre.
        centre: P3,
        /// Unit direction of the centroid.
        c: V3,
        /// Tangent basis at the centroid.
        e1: V3,
        /// Tangent basis at the centroid.
        e2: V3,
        /// m.
        radius: f64,
    },
}

impl Chart {
    /// The chart of `shape` about the patch centroid `centroid` (outward normal `normal`).
    pub fn new(shape: &Shape, centroid: &P3, normal: &Unit<V3>) -> Chart {
        match shape {
            Shape::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let a = axis.into_inner();
                let w = centroid - point;
                let r = w - a * w.dot(&a);
                let e1 = if r.norm() > 1e-12 {
                    r.normalize()
                } else {
                    a.cross(&V3::x()).normalize()
                };
                Chart::Cylinder {
                    point: point + a * w.dot(&a),
                    axis: a,
                    e1,
                    e2: a.cross(&e1),
                    radius: *radius,
                }
            }
            Shape::Sphere { centre, radius, .. } => {
                let w = centroid - centre;
                let c = if w.norm() > 1e-12 {
                    w.normalize()
                } else {
                    normal.into_inner()
                };
                let b = PlaneBasis::new(*centroid, &Unit::new_normalize(c));
                Chart::Sphere {
                    centre: *centre,
                    c,
                    e1: b.u,
                    e2: b.v,
                    radius: *radius,
                }
            }
            Shape::Plane(_) | Shape::Quadric { .. } => {
                Chart::Plane(PlaneBasis::new(*centroid, normal))
            }
        }
    }

    /// `p`'s chart coordinates (of its nearest surface point, for the cylinder and sphere).
    pub fn to_2d(&self, p: &P3) -> P2 {
        match self {
            Chart::Plane(b) => b.to_2d(p),
            Chart::Cylinder {
                point,
                axis,
                e1,
                e2,
                radius,
            } => {
                let w = p - point;
                P2::new(radius * w.dot(e2).atan2(w.dot(e1)), w.dot(axis))
            }
            Chart::Sphere {
                centre,
                c,
                e1,
                e2,
                radius,
            } => {
                let w = p - centre;
                let (x, y, z) = (w.dot(e1), w.dot(e2), w.dot(c));
                let s = x.hypot(y);
                let theta = s.atan2(z);
                if s < 1e-15 {
                    return P2::origin();
                }
                P2::new(radius * theta * x / s, radius * theta * y / s)
            }
        }
    }

    /// The surface point at chart coordinates `q` (for a plane chart of a curved surface, the
    /// point of the tangent plane; project it with [`Shape::closest`]).
    pub fn to_3d(&self, q: &P2) -> P3 {
        match self {
            Chart::Plane(b) => b.to_3d(q),
            Chart::Cylinder {
                point,
                axis,
                e1,
                e2,
                radius,
            } => {
                let a = q.x / radius;
                point + axis * q.y + (e1 * a.cos() + e2 * a.sin()) * *radius
            }
            Chart::Sphere {
                centre,
                c,
                e1,
                e2,
                radius,
            } => {
                let s = q.coords.norm();
                let theta = s / radius;
                let dir = if s < 1e-15 {
                    V3::zeros()
                } else {
                    (e1 * q.x + e2 * q.y) / s
                };
                centre + (c * theta.cos() + dir * theta.sin()) * *radius
            }
        }
    }
}

/// A patch's surface, its chart and its boundary in the chart: what point-in-patch and
/// edge-distance tests need, for planes and curved patches alike.
#[derive(Debug, Clone)]
pub struct SurfaceRegion {
    /// The analytic surface.
    pub shape: Shape,
    /// Its flattening near the patch.
    pub chart: Chart,
    /// The boundary in the chart.
    pub polygon: Polygon2,
}

impl SurfaceRegion {
    /// The region of a patch; `None` when its quadric cannot be rebuilt.
    pub fn of(patch: &SurfacePatch) -> Result<Self, super::ShapeError> {
        let shape = Shape::of(patch)?;
        let chart = Chart::new(&shape, &patch.centroid, &patch.normal);
        let polygon = Polygon2::new(patch.boundary.iter().map(|p| chart.to_2d(p)).collect());
        Ok(SurfaceRegion {
            shape,
            chart,
            polygon,
        })
    }

    /// Signed distance from a surface point to the patch's boundary, along the surface: positive
    /// inside.
    pub fn boundary_distance(&self, p: &P3) -> f64 {
        self.polygon.boundary_distance(&self.chart.to_2d(p))
    }

    /// Whether a surface point lies inside the patch with `margin` to spare.
    pub fn inside_by(&self, p: &P3, margin: f64) -> bool {
        self.polygon.inside_by(&self.chart.to_2d(p), margin)
    }

    /// The surface point at chart coordinates `q`.
    pub fn point_at(&self, q: &P2) -> P3 {
        let p = self.chart.to_3d(q);
        match (&self.chart, &self.shape) {
            (Chart::Plane(_), Shape::Quadric { .. }) => self.shape.closest(&p),
            _ => p,
        }
    }
}

/// A curved patch's iso-parameter lines for drawing: `per_direction` lines of constant chart u
/// and as many of constant v (a cylinder's rulings and circles, a sphere's chart grid), each
/// cut into the runs that lie inside the patch. None for a plane or a surface that cannot be
/// rebuilt.
pub fn iso_lines(patch: &SurfacePatch, per_direction: usize) -> Vec<Vec<P3>> {
    const STEPS: usize = 48;
    if patch.is_planar() || per_direction == 0 {
        return Vec::new();
    }
    let Ok(region) = SurfaceRegion::of(patch) else {
        return Vec::new();
    };
    let vs = &region.polygon.vertices;
    let lo = vs
        .iter()
        .fold(P2::new(f64::INFINITY, f64::INFINITY), |a, q| a.inf(q));
    let hi = vs
        .iter()
        .fold(P2::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, q| {
            a.sup(q)
        });
    if !(lo.x.is_finite() && hi.x.is_finite()) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for axis in 0..2 {
        for k in 1..=per_direction {
            let f = k as f64 / (per_direction + 1) as f64;
            let mut run: Vec<P3> = Vec::new();
            for s in 0..=STEPS {
                let g = s as f64 / STEPS as f64;
                let q = if axis == 0 {
                    P2::new(lo.x + f * (hi.x - lo.x), lo.y + g * (hi.y - lo.y))
                } else {
                    P2::new(lo.x + g * (hi.x - lo.x), lo.y + f * (hi.y - lo.y))
                };
                if region.polygon.contains(&q, 0.0) {
                    run.push(region.point_at(&q));
                } else if run.len() >= 2 {
                    out.push(std::mem::take(&mut run));
                } else {
                    run.clear();
                }
            }
            if run.len() >= 2 {
                out.push(run);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_round_trip_and_measure_along_the_surface() {
        let shapes = [
            Shape::Cylinder {
                point: P3::new(0.1, 0.0, 0.0),
                axis: Unit::new_normalize(V3::new(0.0, 0.3, 1.0)),
                radius: 0.03,
                sense: 1.0,
            },
            Shape::Sphere {
                centre: P3::new(0.0, 0.0, 0.032),
                radius: 0.032,
                sense: 1.0,
            },
        ];
        for s in shapes {
            let centroid = s.closest(&P3::new(0.2, -0.1, 0.05));
            let n = Unit::new_normalize(s.normal_at(&centroid));
            let chart = Chart::new(&s, &centroid, &n);
            assert!(chart.to_2d(&centroid).coords.norm() < 1e-12);
            for q in [
                P2::new(0.01, 0.02),
                P2::new(-0.03, 0.005),
                P2::new(0.0, -0.04),
            ] {
                let p = chart.to_3d(&q);
                assert!(s.distance(&p).abs() < 1e-12, "off the surface");
                assert!((chart.to_2d(&p) - q).norm() < 1e-12, "round trip");
            }
            // Radial chart distance from the centroid is the geodesic distance: a great circle
            // arc (sphere), a helix-free straight line of the unrolled cylinder.
            let p = chart.to_3d(&P2::new(0.02, 0.0));
            let chord = (p - centroid).norm();
            let r = 0.03f64.min(0.032);
            assert!(chord < 0.02 && chord > 0.02 * (1.0 - 0.02 / r));
        }
    }

    #[test]
    fn iso_lines_lie_on_the_surface_inside_the_patch() {
        // A quarter of a vertical cylinder (r 30 mm, 0..80 mm high) as a patch.
        let (r, h) = (0.03, 0.08);
        let arc = |a: f64, z: f64| P3::new(r * a.cos(), r * a.sin(), z);
        let mut boundary: Vec<P3> = (0..=8).map(|k| arc(k as f64 * 0.2, 0.0)).collect();
        boundary.extend((0..=8).rev().map(|k| arc(k as f64 * 0.2, h)));
        let coefficients = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -r * r];
        let centroid = arc(0.8, h / 2.0);
        let patch = SurfacePatch {
            id: 1,
            view: 0,
            surface: crate::surface::Surface::Quadric {
                class: crate::surface::QuadricClass::Cylinder,
                coefficients,
                radius: r,
                convex: true,
            },
            normal: Unit::new_normalize(centroid.coords - V3::new(0.0, 0.0, centroid.z)),
            centroid,
            boundary,
            area: 0.0,
            point_count: 0,
            fit_rms: 0.0,
            support: false,
            inferred: false,
            piece: false,
            wall: false,
        };
        let lines = iso_lines(&patch, 3);
        assert_eq!(lines.len(), 6);
        for p in lines.iter().flatten() {
            assert!((p.x.hypot(p.y) - r).abs() < 1e-9);
            // On the patch: its boundary included.
            let a = p.y.atan2(p.x);
            assert!(
                p.z > -1e-9 && p.z < h + 1e-9 && a > -1e-9 && a < 1.6 + 1e-9,
                "{p:?}"
            );
        }
    }
}
