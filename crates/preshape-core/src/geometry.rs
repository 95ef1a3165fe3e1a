//! Small typed geometry shared by every stage: planes, planar polygons, horizontal projections.
//!
//! The planning frame has `z` up (REP 103); "horizontal" always means the world x/y plane, which is
//! the aperture plane's orientation (DESIGN.md §1).

use nalgebra::{Point2, Point3, Unit, Vector2, Vector3};

/// A point in 3-D, m.
pub type P3 = Point3<f64>;
/// A vector in 3-D.
pub type V3 = Vector3<f64>;
/// A point in a plane's 2-D coordinates, m.
pub type P2 = Point2<f64>;
/// A vector in 2-D.
pub type V2 = Vector2<f64>;

/// World up.
pub fn up() -> V3 {
    V3::z()
}

/// A plane `normal · p = offset`, with a unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Unit<V3>,
    /// `normal · p` for every point p on the plane, m.
    pub offset: f64,
}

impl Plane {
    /// The plane through `point` with `normal`.
    pub fn through(point: &P3, normal: Unit<V3>) -> Self {
        Plane {
            offset: normal.dot(&point.coords),
            normal,
        }
    }

    /// Signed distance, positive on the side the normal points to.
    pub fn signed_distance(&self, p: &P3) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// The foot of `p` on the plane.
    pub fn project(&self, p: &P3) -> P3 {
        p - self.normal.into_inner() * self.signed_distance(p)
    }

    /// The plane moved by `d` along its normal.
    pub fn offset_by(&self, d: f64) -> Plane {
        Plane {
            normal: self.normal,
            offset: self.offset + d,
        }
    }
}

/// An orthonormal basis of a plane: `u` horizontal (along the plane's trace in any horizontal
/// plane) when the plane is not horizontal, `v = n × u` (up the slope).
#[derive(Debug, Clone, Copy)]
pub struct PlaneBasis {
    /// A point of the plane: the 2-D origin.
    pub origin: P3,
    /// First in-plane axis.
    pub u: V3,
    /// Second in-plane axis, `n × u`.
    pub v: V3,
    /// The plane's unit normal.
    pub n: V3,
}

impl PlaneBasis {
    /// A basis at `origin` for the plane with `normal` (u horizontal where the plane is not).
    pub fn new(origin: P3, normal: &Unit<V3>) -> Self {
        let n = normal.into_inner();
        let h = up().cross(&n);
        let u = if h.norm() > 1e-9 {
            h.normalize()
        } else {
            // A horizontal plane: any horizontal u will do.
            V3::x()
        };
        let v = n.cross(&u);
        PlaneBasis { origin, u, v, n }
    }

    /// `p`'s in-plane coordinates (its projection onto the plane).
    pub fn to_2d(&self, p: &P3) -> P2 {
        let d = p - self.origin;
        P2::new(d.dot(&self.u), d.dot(&self.v))
    }

    /// The 3-D point at in-plane coordinates `q`.
    pub fn to_3d(&self, q: &P2) -> P3 {
        self.origin + self.u * q.x + self.v * q.y
    }
}

/// Newell's method: the area-weighted normal of a (possibly slightly non-planar) polygon; its
/// length is twice the area.
pub fn newell_normal(poly: &[P3]) -> V3 {
    let mut n = V3::zeros();
    for (i, a) in poly.iter().enumerate() {
        let b = &poly[(i + 1) % poly.len()];
        n.x += (a.y - b.y) * (a.z + b.z);
        n.y += (a.z - b.z) * (a.x + b.x);
        n.z += (a.x - b.x) * (a.y + b.y);
    }
    n
}

/// Signed area and centroid of a 2-D polygon (shoelace).
pub fn polygon_area_centroid_2d(poly: &[P2]) -> (f64, P2) {
    let mut a2 = 0.0;
    let mut c = V2::zeros();
    for (i, p) in poly.iter().enumerate() {
        let q = &poly[(i + 1) % poly.len()];
        let cross = p.x * q.y - q.x * p.y;
        a2 += cross;
        c += (p.coords + q.coords) * cross;
    }
    if a2.abs() < 1e-300 {
        let mean = poly.iter().fold(V2::zeros(), |s, p| s + p.coords) / poly.len().max(1) as f64;
        return (0.0, P2::from(mean));
    }
    (a2 / 2.0, P2::from(c / (3.0 * a2)))
}

/// Even-odd point-in-polygon test in 2-D (boundary points count as inside within `tol`).
pub fn point_in_polygon_2d(p: &P2, poly: &[P2], tol: f64) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let a = &poly[i];
        let b = &poly[(i + 1) % n];
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
        || (tol > 0.0
            && (0..n).any(|i| distance_to_segment_2d(p, &poly[i], &poly[(i + 1) % n]) <= tol))
}

/// The convex hull of `pts` (Andrew's monotone chain), counter-clockwise, without collinear
/// points; `pts` is sorted on the way.
pub fn convex_hull_2d(pts: &mut [[f64; 2]]) -> Vec<[f64; 2]> {
    pts.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A 2-D polygon prepared for many containment tests: convex polygons get their edges'
/// half-planes (a handful of multiply-adds per test), others the even-odd test.
#[derive(Debug, Clone)]
pub struct Polygon2 {
    /// The vertices, in order.
    pub vertices: Vec<P2>,
    half_planes: Option<Vec<(V2, f64)>>,
}

impl Polygon2 {
    /// A polygon with these vertices (either winding).
    pub fn new(vertices: Vec<P2>) -> Self {
        let n = vertices.len();
        let turn = |i: usize| {
            let (a, b, c) = (vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]);
            cross2(&(b - a), &(c - b))
        };
        let (mut pos, mut neg) = (false, false);
        for i in 0..n {
            let t = turn(i);
            pos |= t > 1e-15;
            neg |= t < -1e-15;
        }
        let half_planes = (n >= 3 && !(pos && neg)).then(|| {
            let sign = if neg { -1.0 } else { 1.0 };
            (0..n)
                .filter_map(|i| {
                    let e = vertices[(i + 1) % n] - vertices[i];
                    let len = e.norm();
                    // Outward normal of a counter-clockwise edge is (e.y, −e.x).
                    (len > 1e-15).then(|| {
                        let nrm = V2::new(e.y, -e.x) * (sign / len);
                        (nrm, nrm.dot(&vertices[i].coords))
                    })
                })
                .collect()
        });
        Polygon2 {
            vertices,
            half_planes,
        }
    }

    /// The x-intervals where the horizontal line at `y` lies inside the polygon (even-odd), in
    /// increasing order.
    pub fn row_spans(&self, y: f64) -> Vec<(f64, f64)> {
        let n = self.vertices.len();
        let mut xs: Vec<f64> = (0..n)
            .filter_map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                ((a.y > y) != (b.y > y)).then(|| a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x))
            })
            .collect();
        xs.sort_by(f64::total_cmp);
        xs.chunks_exact(2).map(|c| (c[0], c[1])).collect()
    }

    /// The x-intervals of the horizontal line at `y` where [`inside_by`] holds with `margin`:
    /// [`row_spans`] less, for each edge, where the line passes within `margin` of it (a capsule
    /// cuts a line in one interval). A row of samples costs one pass over the edges, not one a
    /// sample.
    ///
    /// [`inside_by`]: Polygon2::inside_by
    /// [`row_spans`]: Polygon2::row_spans
    pub fn row_spans_inside_by(&self, y: f64, margin: f64) -> Vec<(f64, f64)> {
        let spans = self.row_spans(y);
        if margin <= 0.0 || spans.is_empty() {
            return spans;
        }
        let n = self.vertices.len();
        let mut near: Vec<(f64, f64)> = (0..n)
            .filter_map(|i| {
                capsule_on_row(&self.vertices[i], &self.vertices[(i + 1) % n], y, margin)
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out = Vec::with_capacity(spans.len());
        for (mut lo, hi) in spans {
            for &(a, b) in &near {
                if a >= hi {
                    break;
                }
                if b <= lo {
                    continue;
                }
                if a > lo {
                    out.push((lo, a));
                }
                lo = lo.max(b);
                if lo >= hi {
                    break;
                }
            }
            if lo < hi {
                out.push((lo, hi));
            }
        }
        out
    }

    /// Signed distance from `p` to the boundary: positive inside, negative outside.
    pub fn boundary_distance(&self, p: &P2) -> f64 {
        if let Some(hp) = &self.half_planes {
            // Convex: inside, the nearest edge line is the nearest edge.
            let inner = hp
                .iter()
                .map(|(n, h)| h - (n.x * p.x + n.y * p.y))
                .fold(f64::INFINITY, f64::min);
            if inner >= 0.0 {
                return inner;
            }
        }
        let n = self.vertices.len();
        let d = (0..n)
            .map(|i| distance_to_segment_2d(p, &self.vertices[i], &self.vertices[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min);
        if self.contains(p, 0.0) {
            d
        } else {
            -d
        }
    }

    /// Whether `p` lies inside with no edge nearer than `margin` (≥ 0): [`boundary_distance`]
    /// ≥ `margin`, without measuring the edges that are clearly farther.
    ///
    /// [`boundary_distance`]: Polygon2::boundary_distance
    pub fn inside_by(&self, p: &P2, margin: f64) -> bool {
        if let Some(hp) = &self.half_planes {
            return hp.iter().all(|(n, h)| n.x * p.x + n.y * p.y <= h - margin);
        }
        if !self.contains(p, 0.0) {
            return false;
        }
        let n = self.vertices.len();
        (0..n).all(|i| {
            let (a, b) = (&self.vertices[i], &self.vertices[(i + 1) % n]);
            // An edge whose box is farther than the margin cannot be nearer.
            p.x < a.x.min(b.x) - margin
                || p.x > a.x.max(b.x) + margin
                || p.y < a.y.min(b.y) - margin
                || p.y > a.y.max(b.y) + margin
                || distance_to_segment_2d(p, a, b) >= margin
        })
    }

    /// Inside or within `tol` of the boundary.
    pub fn contains(&self, p: &P2, tol: f64) -> bool {
        match &self.half_planes {
            Some(hp) => hp.iter().all(|(n, h)| n.x * p.x + n.y * p.y <= h + tol),
            None => point_in_polygon_2d(p, &self.vertices, tol),
        }
    }
}

/// Where the horizontal line at `y` passes within `r` of the segment `a`–`b`: the interval of x
/// inside the segment's capsule (its two end discs and the band between them), if any.
fn capsule_on_row(a: &P2, b: &P2, y: f64, r: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for c in [a, b] {
        let dy = y - c.y;
        if dy.abs() < r {
            let h = (r * r - dy * dy).sqrt();
            lo = lo.min(c.x - h);
            hi = hi.max(c.x + h);
        }
    }
    let e = b - a;
    let len = e.norm();
    if len > 1e-15 {
        let t = e / len;
        // Along the edge 0 ≤ (p − a)·t ≤ len and across it |(p − a)·n| < r, with p = (x, y):
        // each linear in x.
        let (mut blo, mut bhi) = (f64::NEG_INFINITY, f64::INFINITY);
        let dy = y - a.y;
        for (k, c, lo_v, hi_v) in [(t.x, dy * t.y, 0.0, len), (-t.y, dy * t.x, -r, r)] {
            // lo_v ≤ k (x − a.x) + c ≤ hi_v
            if k.abs() < 1e-15 {
                if c < lo_v || c > hi_v {
                    blo = f64::INFINITY;
                }
            } else {
                let (p, q) = ((lo_v - c) / k + a.x, (hi_v - c) / k + a.x);
                blo = blo.max(p.min(q));
                bhi = bhi.min(p.max(q));
            }
        }
        if blo < bhi {
            lo = lo.min(blo);
            hi = hi.max(bhi);
        }
    }
    (lo < hi).then_some((lo, hi))
}

/// Distance from `p` to the segment `a`–`b`.
pub fn distance_to_segment_2d(p: &P2, a: &P2, b: &P2) -> f64 {
    segment_distance(p, a, b)
}

/// Distance from `p` to the segment `a`–`b`, in any dimension.
pub fn segment_distance<const D: usize>(
    p: &nalgebra::Point<f64, D>,
    a: &nalgebra::Point<f64, D>,
    b: &nalgebra::Point<f64, D>,
) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// How steeply values over a surface rise across it at `origin`: the least-squares fit
/// r = a + b·u + c·v of `(point, r)` pairs, (u, v) the points' coordinates in the plane through
/// `origin` normal to `normal`, gives the gradient's length √(b² + c²) and its standard error
/// from the fit's residual scatter. `None` for fewer than six points or points along a line.
pub fn residual_slope(origin: &P3, normal: &V3, values: &[(P3, f64)]) -> Option<(f64, f64)> {
    if values.len() < 6 {
        return None;
    }
    let n = normal.normalize();
    let u = n
        .cross(&(if n.x.abs() < 0.9 { V3::x() } else { V3::y() }))
        .normalize();
    let v = n.cross(&u);
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    let rows: Vec<(nalgebra::Vector3<f64>, f64)> = values
        .iter()
        .map(|(p, r)| {
            let d = p - origin;
            (nalgebra::Vector3::new(1.0, d.dot(&u), d.dot(&v)), *r)
        })
        .collect();
    for (x, r) in &rows {
        ata += x * x.transpose();
        atb += x * *r;
    }
    let inv = ata.try_inverse()?;
    let beta = inv * atb;
    let dof = (rows.len() - 3) as f64;
    let scatter = rows
        .iter()
        .map(|(x, r)| (r - x.dot(&beta)).powi(2))
        .sum::<f64>()
        / dof;
    let slope = beta[1].hypot(beta[2]);
    // The gradient's error along its own direction.
    let (gb, gc) = if slope > 0.0 {
        (beta[1] / slope, beta[2] / slope)
    } else {
        (1.0, 0.0)
    };
    let var =
        scatter * (gb * gb * inv[(1, 1)] + 2.0 * gb * gc * inv[(1, 2)] + gc * gc * inv[(2, 2)]);
    (var.is_finite() && slope.is_finite()).then(|| (slope, var.max(0.0).sqrt()))
}

/// The horizontal part of a vector, normalised; `None` when it is (nearly) vertical.
pub fn horizontal_direction(v: &V3) -> Option<V3> {
    let h = V3::new(v.x, v.y, 0.0);
    let n = h.norm();
    (n > 1e-9).then(|| h / n)
}

/// The centroid of `pts` and the axes of their spread, least first: the first is the normal of
/// their least-squares plane. `None` for fewer than three points.
pub fn principal_axes<'a>(pts: impl Iterator<Item = &'a P3> + Clone) -> Option<(P3, [V3; 3])> {
    let k = pts.clone().count();
    if k < 3 {
        return None;
    }
    let c = P3::from(pts.clone().fold(V3::zeros(), |a, q| a + q.coords) / k as f64);
    let cov = pts.fold(nalgebra::Matrix3::zeros(), |a, q| {
        let w = q - c;
        a + w * w.transpose()
    });
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    Some((c, idx.map(|i| eig.eigenvectors.column(i).into_owned())))
}

/// 2-D cross product (z of the 3-D one).
pub fn cross2(a: &V2, b: &V2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Whether every coordinate of `p` is finite.
pub fn all_finite(p: &P3) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_axes_of_a_flat_oblong_grid() {
        // A 5 × 3 grid in z = 1, 2 mm apart along x and 1 mm along y: centroid (0, 0, 1);
        // least spread along z (the plane's normal), then y, then x.
        let pts: Vec<P3> = (-2..=2)
            .flat_map(|i| (-1..=1).map(move |j| P3::new(i as f64 * 2e-3, j as f64 * 1e-3, 1.0)))
            .collect();
        let (c, [n, mid, long]) = principal_axes(pts.iter()).unwrap();
        assert!((c - P3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        assert!(n.z.abs() > 1.0 - 1e-12 && mid.y.abs() > 1.0 - 1e-12 && long.x.abs() > 1.0 - 1e-12);
        assert!(principal_axes(pts[..2].iter()).is_none());
    }

    #[test]
    fn row_spans_inside_by_by_hand_and_against_the_definition() {
        // An L: the square [0, 10]² less [5, 10] × [5, 10].
        let l = Polygon2::new(
            [
                (0., 0.),
                (10., 0.),
                (10., 5.),
                (5., 5.),
                (5., 10.),
                (0., 10.),
            ]
            .map(|(x, y)| P2::new(x, y))
            .to_vec(),
        );
        let close = |a: &[(f64, f64)], b: &[(f64, f64)]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(p, q)| (p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12)
        };
        // By hand: at y = 2 the lower arm, 1 in from x = 0 and x = 10.
        assert!(close(&l.row_spans_inside_by(2.0, 1.0), &[(1.0, 9.0)]));
        // At y = 4.5 the inner corner (5, 5) is 0.5 below: its disc takes x ∈ 5 ± √0.75, and
        // the edge y = 5 (x ≥ 5) everything right of that.
        let h = 0.75f64.sqrt();
        assert!(close(&l.row_spans_inside_by(4.5, 1.0), &[(1.0, 5.0 - h)]));
        // At y = 7 the upper arm; at y = 0.5 nothing.
        assert!(close(&l.row_spans_inside_by(7.0, 1.0), &[(1.0, 4.0)]));
        assert!(l.row_spans_inside_by(0.5, 1.0).is_empty());
        // Against the definition (inside, no edge nearer than the margin) on a grid.
        let n = l.vertices.len();
        for j in 0..=40 {
            let y = j as f64 * 0.25 + 0.01;
            let spans = l.row_spans_inside_by(y, 1.3);
            for i in 0..=40 {
                let p = P2::new(i as f64 * 0.25 + 0.003, y);
                let d = (0..n)
                    .map(|k| distance_to_segment_2d(&p, &l.vertices[k], &l.vertices[(k + 1) % n]))
                    .fold(f64::INFINITY, f64::min);
                let want = point_in_polygon_2d(&p, &l.vertices, 0.0) && d >= 1.3;
                let got = spans.iter().any(|&(a, b)| p.x >= a && p.x <= b);
                assert_eq!(got, want, "at {p}");
            }
        }
    }

    #[test]
    fn newell_normal_of_unit_square_is_twice_its_area_along_z() {
        let sq = [
            P3::new(0., 0., 0.),
            P3::new(1., 0., 0.),
            P3::new(1., 1., 0.),
            P3::new(0., 1., 0.),
        ];
        let n = newell_normal(&sq);
        assert!((n - V3::new(0., 0., 2.)).norm() < 1e-12);
    }

    #[test]
    fn point_in_polygon_handles_inside_outside_and_edges() {
        let sq = [
            P2::new(0., 0.),
            P2::new(2., 0.),
            P2::new(2., 1.),
            P2::new(0., 1.),
        ];
        assert!(point_in_polygon_2d(&P2::new(1., 0.5), &sq, 0.0));
        assert!(!point_in_polygon_2d(&P2::new(2.5, 0.5), &sq, 0.0));
        assert!(point_in_polygon_2d(&P2::new(2.0, 0.5), &sq, 1e-9));
        let (a, c) = polygon_area_centroid_2d(&sq);
        assert!((a - 2.0).abs() < 1e-12 && (c - P2::new(1., 0.5)).norm() < 1e-12);
    }

    #[test]
    fn convex_and_concave_polygons_agree_with_the_even_odd_test() {
        let sq = Polygon2::new(vec![
            P2::new(0., 0.),
            P2::new(2., 0.),
            P2::new(2., 1.),
            P2::new(0., 1.),
        ]);
        let cw = Polygon2::new(sq.vertices.iter().rev().cloned().collect());
        let ell = Polygon2::new(vec![
            P2::new(0., 0.),
            P2::new(2., 0.),
            P2::new(2., 1.),
            P2::new(1., 1.),
            P2::new(1., 2.),
            P2::new(0., 2.),
        ]);
        for (x, y) in [(1.0, 0.5), (2.5, 0.5), (1.5, 1.5), (0.5, 1.5), (-0.1, 0.0)] {
            let p = P2::new(x, y);
            assert_eq!(
                sq.contains(&p, 0.0),
                point_in_polygon_2d(&p, &sq.vertices, 0.0)
            );
            assert_eq!(cw.contains(&p, 0.0), sq.contains(&p, 0.0));
            assert_eq!(
                ell.contains(&p, 0.0),
                point_in_polygon_2d(&p, &ell.vertices, 0.0)
            );
        }
        assert!(!ell.contains(&P2::new(1.5, 1.5), 0.0));
        assert!(sq.contains(&P2::new(2.05, 0.5), 0.1));
    }

    #[test]
    fn plane_basis_u_is_horizontal_for_a_vertical_plane() {
        let b = PlaneBasis::new(P3::origin(), &Unit::new_normalize(V3::new(1., 1., 0.)));
        assert!(b.u.z.abs() < 1e-12);
        assert!((b.v - V3::z()).norm() < 1e-12);
    }
}
