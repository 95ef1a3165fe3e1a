//! A patch's analytic surface as geometry the planner can query: signed distances, surface
//! points and outward normals, where a fingertip moving along a ray first touches it, and how
//! near a capsule comes. Planes, circular cylinders and spheres exactly; any other quadric by
//! its first-order (Taubin) distance `f / |∇f|`, which is exact on the surface and within a
//! fraction of a millimetre over the few millimetres a fingertip is from it.

use super::{QuadricClass, Surface, SurfacePatch};
use crate::geometry::{Plane, P3, V3};
use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Unit, Vector4};

/// The surface of a patch in the planning frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A plane, normal outward.
    Plane(Plane),
    /// Points at `radius` from the axis through `point` along `axis`; `sense` +1 when the
    /// outward normal points away from the axis (convex), −1 towards it.
    Cylinder {
        /// A point of the axis.
        point: P3,
        /// The axis direction.
        axis: Unit<V3>,
        /// m.
        radius: f64,
        /// +1 convex, −1 concave.
        sense: f64,
    },
    /// Points at `radius` from `centre`; `sense` as for a cylinder.
    Sphere {
        /// The centre.
        centre: P3,
        /// m.
        radius: f64,
        /// +1 convex, −1 concave.
        sense: f64,
    },
    /// `[p 1] Q [p 1]ᵀ = 0`; the outward normal is `sense · ∇f`.
    Quadric {
        /// The symmetric homogeneous matrix.
        q: Matrix4<f64>,
        /// ±1.
        sense: f64,
    },
}

/// A quadric patch whose coefficients do not describe its class.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("patch {id}: {why}")]
pub struct ShapeError {
    /// The patch.
    pub id: u32,
    /// What is wrong.
    pub why: &'static str,
}

fn homogeneous(c: &[f64; 10]) -> Matrix4<f64> {
    let [a, b, cc, d, e, f, g, h, i, j] = *c;
    Matrix4::new(
        a,
        d / 2.0,
        f / 2.0,
        g / 2.0,
        d / 2.0,
        b,
        e / 2.0,
        h / 2.0,
        f / 2.0,
        e / 2.0,
        cc,
        i / 2.0,
        g / 2.0,
        h / 2.0,
        i / 2.0,
        j,
    )
}

/// The ten coefficients `a x² + b y² + c z² + d xy + e yz + f zx + g x + h y + i z + j` of a
/// symmetric homogeneous quadric matrix (`[p 1] Q [p 1]ᵀ`): the inverse of how [`Shape::of`]
/// reads them.
pub fn implicit_coefficients(q: &Matrix4<f64>) -> [f64; 10] {
    [
        q[(0, 0)],
        q[(1, 1)],
        q[(2, 2)],
        2.0 * q[(0, 1)],
        2.0 * q[(1, 2)],
        2.0 * q[(0, 2)],
        2.0 * q[(0, 3)],
        2.0 * q[(1, 3)],
        2.0 * q[(2, 3)],
        q[(3, 3)],
    ]
}

/// A cylinder's point on its axis, its axis and its radius from its homogeneous quadric:
/// the axis is the eigenvector of the least eigenvalue, which must be nought.
fn cylinder_of(q: &Matrix4<f64>) -> Result<(P3, Unit<V3>, f64), &'static str> {
    let a: Matrix3<f64> = q.fixed_view::<3, 3>(0, 0).into_owned();
    let l = q.fixed_view::<3, 1>(0, 3).into_owned();
    let j = q[(3, 3)];
    let eig = SymmetricEigen::new(a);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&x, &y| {
        eig.eigenvalues[x]
            .abs()
            .total_cmp(&eig.eigenvalues[y].abs())
    });
    let s = 0.5 * (eig.eigenvalues[idx[1]] + eig.eigenvalues[idx[2]]);
    if s.abs() <= 1e-12 || eig.eigenvalues[idx[0]].abs() > 1e-6 * s.abs() {
        return Err("cylinder coefficients have no axis");
    }
    let axis = Unit::new_normalize(eig.eigenvectors.column(idx[0]).into_owned());
    // A p0 = −l on the plane normal to the axis: p0 = −(l projected) / s.
    let lp = l - axis.into_inner() * l.dot(&axis);
    let point = P3::from(-lp / s);
    let r2 = (point.coords.dot(&(a * point.coords)) - j) / s;
    if r2.is_nan() || r2 <= 0.0 {
        return Err("cylinder coefficients give no radius");
    }
    Ok((point, axis, r2.sqrt()))
}

/// A sphere's centre and radius from its homogeneous quadric.
fn sphere_of(q: &Matrix4<f64>) -> Result<(P3, f64), &'static str> {
    let a: Matrix3<f64> = q.fixed_view::<3, 3>(0, 0).into_owned();
    let l = q.fixed_view::<3, 1>(0, 3).into_owned();
    let j = q[(3, 3)];
    let s = a.trace() / 3.0;
    if s.abs() <= 1e-12 {
        return Err("sphere coefficients have no centre");
    }
    let centre = P3::from(-l / s);
    let r2 = centre.coords.norm_squared() - j / s;
    if r2.is_nan() || r2 <= 0.0 {
        return Err("sphere coefficients give no radius");
    }
    Ok((centre, r2.sqrt()))
}

impl Shape {
    /// The shape of a patch: its plane, or its quadric rebuilt from the ten coefficients (a
    /// cylinder's axis and a sphere's centre recovered exactly), the outward sense taken from
    /// the patch's normal at its centroid.
    pub fn of(patch: &SurfacePatch) -> Result<Shape, ShapeError> {
        let err = |why: &'static str| ShapeError { id: patch.id, why };
        let (class, coefficients) = match &patch.surface {
            Surface::Plane(_) => {
                return patch
                    .plane()
                    .map(Shape::Plane)
                    .ok_or_else(|| err("no plane"));
            }
            Surface::Quadric {
                class,
                coefficients,
                ..
            } => (*class, coefficients),
        };
        if coefficients.iter().any(|c| !c.is_finite()) {
            return Err(err("quadric coefficients are not finite"));
        }
        let q = homogeneous(coefficients);
        let c = patch.centroid;
        let n = patch.normal.into_inner();
        let sense_of = |outward_guess: V3| {
            if outward_guess.dot(&n) >= 0.0 {
                1.0
            } else {
                -1.0
            }
        };
        match class {
            QuadricClass::Cylinder => {
                let (point, axis, radius) = cylinder_of(&q).map_err(err)?;
                let w = c - point;
                let radial = w - axis.into_inner() * w.dot(&axis);
                Ok(Shape::Cylinder {
                    point,
                    axis,
                    radius,
                    sense: sense_of(radial),
                })
            }
            QuadricClass::Sphere => {
                let (centre, radius) = sphere_of(&q).map_err(err)?;
                Ok(Shape::Sphere {
                    centre,
                    radius,
                    sense: sense_of(c - centre),
                })
            }
            QuadricClass::Other => {
                let g = gradient(&q, &c);
                if g.norm() <= 1e-12 {
                    return Err(err("quadric has no gradient at the centroid"));
                }
                Ok(Shape::Quadric {
                    q,
                    sense: sense_of(g),
                })
            }
        }
    }

    /// Whether it is a plane.
    pub fn is_plane(&self) -> bool {
        matches!(self, Shape::Plane(_))
    }

    /// Signed distance from the surface, positive on the outward side, m (first order for a
    /// general quadric).
    pub fn distance(&self, p: &P3) -> f64 {
        match self {
            Shape::Plane(pl) => pl.signed_distance(p),
            Shape::Cylinder {
                point,
                axis,
                radius,
                sense,
            } => sense * (radial(point, axis, p).norm() - radius),
            Shape::Sphere {
                centre,
                radius,
                sense,
            } => sense * ((p - centre).norm() - radius),
            Shape::Quadric { q, sense } => {
                // The foot of the gradient path (nearly the normal) is within a micrometre of
                // the nearest point this near; f / |∇f| alone is off by 10% at 8 mm from a
                // 32 mm sphere.
                let foot = self.closest(p);
                sense * value(q, p).signum() * (p - foot).norm()
            }
        }
    }

    /// The surface point nearest `p` (for a general quadric, the foot of a few first-order
    /// steps).
    pub fn closest(&self, p: &P3) -> P3 {
        match self {
            Shape::Plane(pl) => pl.project(p),
            Shape::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let w = radial(point, axis, p);
                let len = w.norm();
                if len < 1e-12 {
                    return p + any_normal(axis) * *radius;
                }
                p - w + w * (radius / len)
            }
            Shape::Sphere { centre, radius, .. } => {
                let w = p - centre;
                let len = w.norm();
                if len < 1e-12 {
                    return centre + V3::z() * *radius;
                }
                centre + w * (radius / len)
            }
            Shape::Quadric { q, .. } => {
                let mut x = *p;
                for _ in 0..6 {
                    let g = gradient(q, &x);
                    let gg = g.norm_squared();
                    if gg < 1e-24 {
                        break;
                    }
                    let step = g * (value(q, &x) / gg);
                    x -= step;
                    if step.norm() < 1e-10 {
                        break;
                    }
                }
                x
            }
        }
    }

    /// The outward unit normal at the surface point nearest `p`.
    pub fn normal_at(&self, p: &P3) -> V3 {
        match self {
            Shape::Plane(pl) => pl.normal.into_inner(),
            Shape::Cylinder {
                point, axis, sense, ..
            } => {
                let w = radial(point, axis, p);
                if w.norm() < 1e-12 {
                    return any_normal(axis);
                }
                w.normalize() * *sense
            }
            Shape::Sphere { centre, sense, .. } => {
                let w = p - centre;
                if w.norm() < 1e-12 {
                    return V3::z();
                }
                w.normalize() * *sense
            }
            Shape::Quadric { q, sense } => {
                let g = gradient(q, &self.closest(p));
                if g.norm() < 1e-12 {
                    return V3::z();
                }
                g.normalize() * *sense
            }
        }
    }

    /// Where a sphere of radius `r` whose centre moves from `o` along the unit `dir` first
    /// touches the surface from outside: the `t` at which the centre is `r` from it, which is
    /// negative when the sphere starts overlapping it. `None` when the line never comes within
    /// `r`.
    pub fn offset_hit(&self, o: &P3, dir: &V3, r: f64) -> Option<f64> {
        match self {
            Shape::Plane(pl) => {
                let n = pl.normal.into_inner();
                let den = n.dot(dir);
                if den > -1e-12 {
                    return None;
                }
                Some((pl.offset + r - n.dot(&o.coords)) / den)
            }
            Shape::Cylinder {
                point,
                axis,
                radius,
                sense,
            } => {
                let w = radial(point, axis, o);
                let d = dir - axis.into_inner() * dir.dot(axis);
                entry(&w, &d, radius + sense * r, *sense)
            }
            Shape::Sphere {
                centre,
                radius,
                sense,
            } => entry(&(o - centre), dir, radius + sense * r, *sense),
            Shape::Quadric { .. } => {
                // Newton on h(t) = distance − r from the start, then from just before the
                // nearest approach when the first run leaves the line's approach.
                let h = |t: f64| self.distance(&(o + dir * t)) - r;
                let mut t = 0.0;
                for _ in 0..30 {
                    let (ht, e) = (h(t), 1e-6);
                    let slope = (h(t + e) - h(t - e)) / (2.0 * e);
                    if ht.abs() < 1e-10 {
                        return Some(t);
                    }
                    if slope > -1e-9 {
                        return None;
                    }
                    t -= ht / slope;
                    if !t.is_finite() || t.abs() > 10.0 {
                        return None;
                    }
                }
                (h(t).abs() < 1e-7).then_some(t)
            }
        }
    }

    /// The least clearance of the segment `a`–`b` to the surface, with the point of the segment
    /// where it is least and whether that is `a`'s end (the distal joint's): for a capsule of
    /// radius r, its clearance is this less r.
    pub fn segment_clearance(&self, a: &P3, b: &P3) -> (f64, P3, bool) {
        match self {
            Shape::Plane(pl) => {
                let (da, db) = (pl.signed_distance(a), pl.signed_distance(b));
                if (da - db).abs() < 1e-12 {
                    (db, nalgebra::center(a, b), true)
                } else if da < db {
                    (da, *a, true)
                } else {
                    (db, *b, false)
                }
            }
            Shape::Cylinder {
                point, axis, sense, ..
            } if *sense > 0.0 => {
                // The segment's point nearest the axis line.
                let e = b - a;
                let ep = e - axis.into_inner() * e.dot(axis);
                let w = radial(point, axis, a);
                let t = if ep.norm_squared() < 1e-24 {
                    1.0
                } else {
                    (-w.dot(&ep) / ep.norm_squared()).clamp(0.0, 1.0)
                };
                let p = a + e * t;
                (self.distance(&p), p, t < 0.5)
            }
            Shape::Sphere { centre, sense, .. } if *sense > 0.0 => {
                let e = b - a;
                let t = if e.norm_squared() < 1e-24 {
                    1.0
                } else {
                    ((centre - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
                };
                let p = a + e * t;
                (self.distance(&p), p, t < 0.5)
            }
            _ => {
                // Distance to a convex solid is convex along a segment: golden-section search.
                let f = |t: f64| self.distance(&(a + (b - a) * t));
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let (mut lo, mut hi) = (0.0, 1.0);
                let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
                let (mut f1, mut f2) = (f(x1), f(x2));
                for _ in 0..40 {
                    if f1 < f2 {
                        hi = x2;
                        (x2, f2) = (x1, f1);
                        x1 = hi - g * (hi - lo);
                        f1 = f(x1);
                    } else {
                        lo = x1;
                        (x1, f1) = (x2, f2);
                        x2 = lo + g * (hi - lo);
                        f2 = f(x2);
                    }
                }
                let t = [
                    (0.0, f(0.0)),
                    (1.0, f(1.0)),
                    (0.5 * (lo + hi), f(0.5 * (lo + hi))),
                ]
                .into_iter()
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .expect("three");
                (t.1, a + (b - a) * t.0, t.0 < 0.5)
            }
        }
    }
}

/// Two patches are one surface when their shapes agree within these (the halves of a cylinder
/// or sphere that two views see, a face seen by both): m, and the cosine of the angle.
const SAME_SURFACE_DISTANCE: f64 = 2e-3;
const SAME_SURFACE_COS: f64 = 0.9986; // 3°

impl Shape {
    /// Whether `self` and `other` are the same surface, within segmentation's accuracy: where
    /// a fingertip touches one, touching the other beside it is the same contact.
    pub fn same_surface(&self, other: &Shape) -> bool {
        let d = SAME_SURFACE_DISTANCE;
        match (self, other) {
            (Shape::Plane(a), Shape::Plane(b)) => {
                a.normal.dot(&b.normal) > SAME_SURFACE_COS && (a.offset - b.offset).abs() < d
            }
            (
                Shape::Cylinder {
                    point: p,
                    axis: a,
                    radius: r,
                    sense: s,
                },
                Shape::Cylinder {
                    point: q,
                    axis: b,
                    radius: t,
                    sense: u,
                },
            ) => {
                s == u
                    && a.dot(b).abs() > SAME_SURFACE_COS
                    && (r - t).abs() < d
                    && radial(p, a, q).norm() < d
            }
            (
                Shape::Sphere {
                    centre: p,
                    radius: r,
                    sense: s,
                },
                Shape::Sphere {
                    centre: q,
                    radius: t,
                    sense: u,
                },
            ) => s == u && (p - q).norm() < d && (r - t).abs() < d,
            _ => false,
        }
    }
}

/// The component of `p − point` normal to the axis.
fn radial(point: &P3, axis: &Unit<V3>, p: &P3) -> V3 {
    let w = p - point;
    w - axis.into_inner() * w.dot(axis)
}

fn any_normal(axis: &Unit<V3>) -> V3 {
    let t = if axis.x.abs() < 0.9 { V3::x() } else { V3::y() };
    axis.cross(&t).normalize()
}

/// The entry of the line `w + t d` into the ball (or, for a concave surface, the exit from
/// inside) of radius `rr`: the root of |w + t d|² = rr² on the side the surface faces.
fn entry(w: &V3, d: &V3, rr: f64, sense: f64) -> Option<f64> {
    let a = d.norm_squared();
    if a < 1e-24 || rr <= 0.0 {
        return None;
    }
    let b = w.dot(d);
    let c = w.norm_squared() - rr * rr;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some(if sense > 0.0 {
        (-b - s) / a
    } else {
        (-b + s) / a
    })
}

fn value(q: &Matrix4<f64>, p: &P3) -> f64 {
    let h = Vector4::new(p.x, p.y, p.z, 1.0);
    h.dot(&(q * h))
}

fn gradient(q: &Matrix4<f64>, p: &P3) -> V3 {
    let h = Vector4::new(p.x, p.y, p.z, 1.0);
    let g = q * h;
    V3::new(2.0 * g.x, 2.0 * g.y, 2.0 * g.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quadric_patch(
        class: QuadricClass,
        q: Matrix4<f64>,
        centroid: P3,
        normal: V3,
    ) -> SurfacePatch {
        let coefficients = implicit_coefficients(&q);
        SurfacePatch {
            id: 7,
            view: 0,
            surface: Surface::Quadric {
                class,
                coefficients,
                radius: 0.03,
                convex: true,
            },
            boundary: vec![centroid; 3],
            normal: Unit::new_normalize(normal),
            centroid,
            area: 1e-3,
            point_count: 100,
            fit_rms: 0.0,
            support: false,
            inferred: false,
            piece: false,
            wall: false,
        }
    }

    /// (x − 0.1)² + (y + 0.05)² = 0.03², the axis along z, scaled by 2.5 (coefficients carry
    /// any scale).
    fn cylinder() -> Shape {
        let (cx, cy, r) = (0.1, -0.05, 0.03);
        let mut q = Matrix4::zeros();
        q[(0, 0)] = 1.0;
        q[(1, 1)] = 1.0;
        q[(0, 3)] = -cx;
        q[(3, 0)] = -cx;
        q[(1, 3)] = -cy;
        q[(3, 1)] = -cy;
        q[(3, 3)] = cx * cx + cy * cy - r * r;
        let p = quadric_patch(
            QuadricClass::Cylinder,
            q * 2.5,
            P3::new(0.13, -0.05, 0.02),
            V3::x(),
        );
        Shape::of(&p).unwrap()
    }

    #[test]
    fn a_cylinder_is_rebuilt_from_its_coefficients() {
        let Shape::Cylinder {
            point,
            axis,
            radius,
            sense,
        } = cylinder()
        else {
            panic!("not a cylinder")
        };
        assert!((radius - 0.03).abs() < 1e-12);
        assert!((axis.z.abs() - 1.0).abs() < 1e-12);
        assert!((point.x - 0.1).abs() < 1e-12 && (point.y + 0.05).abs() < 1e-12);
        assert_eq!(sense, 1.0);
    }

    #[test]
    fn distances_normals_and_ray_hits_on_a_cylinder_match_the_circle() {
        let s = cylinder();
        // 10 mm outside, on the +x side.
        let p = P3::new(0.14, -0.05, 0.3);
        assert!((s.distance(&p) - 0.01).abs() < 1e-12);
        assert!((s.closest(&p) - P3::new(0.13, -0.05, 0.3)).norm() < 1e-12);
        assert!((s.normal_at(&p) - V3::x()).norm() < 1e-12);
        // A sphere of 8 mm moving along −x from x = 0.2, 10 mm off the centre line: it touches
        // when its centre is 38 mm from the axis, at x = 0.1 + √(38² − 10²) mm.
        let o = P3::new(0.2, -0.04, 0.0);
        let t = s.offset_hit(&o, &-V3::x(), 0.008).unwrap();
        let x = 0.1 + (0.038f64.powi(2) - 0.01f64.powi(2)).sqrt();
        assert!((0.2 - t - x).abs() < 1e-12);
        // A line 40 mm off the axis never comes within 38 mm.
        assert!(s
            .offset_hit(&P3::new(0.2, -0.01, 0.0), &-V3::x(), 0.008)
            .is_none());
        // A segment crossing past the axis at 35 mm: clearance 5 mm at its nearest point.
        let (c, at, _) = s.segment_clearance(&P3::new(0.135, -0.1, 0.0), &P3::new(0.135, 0.0, 0.0));
        assert!((c - 0.005).abs() < 1e-12 && (at.y + 0.05).abs() < 1e-12);
    }

    #[test]
    fn a_general_quadric_agrees_with_the_sphere_it_describes() {
        // The same sphere as a sphere and as an "other" quadric.
        let (c, r) = (P3::new(0.0, 0.02, 0.032), 0.032);
        let mut q = Matrix4::identity();
        q[(0, 3)] = -c.x;
        q[(3, 0)] = -c.x;
        q[(1, 3)] = -c.y;
        q[(3, 1)] = -c.y;
        q[(2, 3)] = -c.z;
        q[(3, 2)] = -c.z;
        q[(3, 3)] = c.coords.norm_squared() - r * r;
        let on = c + V3::new(1.0, 1.0, 0.5).normalize() * r;
        let n = (on - c).normalize();
        let sphere = Shape::of(&quadric_patch(QuadricClass::Sphere, q, on, n)).unwrap();
        let other = Shape::of(&quadric_patch(QuadricClass::Other, q, on, n)).unwrap();
        for p in [
            on + n * 0.004,
            on + V3::new(0.01, -0.003, 0.002),
            on - n * 0.002,
        ] {
            let (a, b) = (sphere.distance(&p), other.distance(&p));
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            assert!((sphere.closest(&p) - other.closest(&p)).norm() < 1e-9);
            assert!(sphere.normal_at(&p).dot(&other.normal_at(&p)) > 0.999);
        }
        let o = on + n * 0.05 + V3::new(0.0, 0.0, 0.003);
        let t1 = sphere.offset_hit(&o, &-n, 0.008).unwrap();
        let t2 = other.offset_hit(&o, &-n, 0.008).unwrap();
        assert!((t1 - t2).abs() < 1e-7, "{t1} vs {t2}");
        let (a, b) = (o, o - n * 0.06);
        let (c1, _, _) = sphere.segment_clearance(&a, &b);
        let (c2, _, _) = other.segment_clearance(&a, &b);
        assert!(c1 < 0.0 && c2 < 0.0);
    }
}
