//! Surface fits for region growing: planes (total least squares), graph quadrics
//! z = f(x, y) (the variable-order step up from a plane), cylinders (axis from the normals, then a
//! circle fit) and spheres (algebraic fit).

use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3, Vector6};

pub type P = [f64; 3];

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// n · p = d, |n| = 1, n pointing towards the sensor (n.z < 0).
    Plane { n: Vector3<f64>, d: f64 },
    /// z = c0 + c1 x + c2 y + c3 x² + c4 xy + c5 y², in coordinates centred at `origin`.
    Graph { c: [f64; 6], origin: [f64; 2] },
    /// Distance r from the axis through `point` along unit `axis`; `sense` +1 when the surface
    /// faces away from the axis (convex towards the sensor), −1 when it faces it.
    Cylinder {
        axis: Vector3<f64>,
        point: Vector3<f64>,
        r: f64,
        sense: f64,
    },
    Sphere {
        centre: Vector3<f64>,
        r: f64,
        sense: f64,
    },
}

impl Model {
    /// Distance-like residual: perpendicular for planes, vertical (depth) for graph quadrics.
    pub fn residual(&self, p: &P) -> f64 {
        match self {
            Model::Plane { n, d } => n.x * p[0] + n.y * p[1] + n.z * p[2] - d,
            Model::Graph { c, origin } => {
                let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
                p[2] - (c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y)
            }
            Model::Cylinder { axis, point, r, .. } => {
                let d = Vector3::from(*p) - point;
                (d - axis * d.dot(axis)).norm() - r
            }
            Model::Sphere { centre, r, .. } => (Vector3::from(*p) - centre).norm() - r,
        }
    }

    /// The residual in depth along the sensor's ray through p, where range noise lives: the
    /// geometric residual over |n · ray|, `ray` scaled to unit depth ((0, 0, 1) for an
    /// orthographic grid, (x/z, y/z, 1) for a pinhole). A surface seen nearly edge-on is
    /// thereby not credited with points that lie close to it only because they are displaced
    /// along the ray.
    pub fn depth_residual(&self, p: &P, ray: &P) -> f64 {
        self.depth_residual_and_normal(p, ray).0
    }

    /// The geometric residual at p and the surface normal there, towards the sensor: unit,
    /// except a graph quadric's, which is (fx, fy, −1); with the normal's squared length.
    #[inline(always)]
    fn residual_and_raw_normal(&self, p: &P) -> (f64, Vector3<f64>, f64) {
        match self {
            Model::Plane { n, d } => (n.x * p[0] + n.y * p[1] + n.z * p[2] - d, *n, 1.0),
            Model::Graph { c, origin } => {
                let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
                let fx = c[1] + 2.0 * c[3] * x + c[4] * y;
                let fy = c[2] + c[4] * x + 2.0 * c[5] * y;
                let z = c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y;
                (
                    p[2] - z,
                    Vector3::new(fx, fy, -1.0),
                    fx * fx + fy * fy + 1.0,
                )
            }
            Model::Cylinder {
                axis,
                point,
                r,
                sense,
            } => {
                let d = Vector3::from(*p) - point;
                let radial = d - axis * d.dot(axis);
                let len = radial.norm();
                (len - r, radial * (sense / len), 1.0)
            }
            Model::Sphere { centre, r, sense } => {
                let d = Vector3::from(*p) - centre;
                let len = d.norm();
                (len - r, d * (sense / len), 1.0)
            }
        }
    }

    /// Whether p's depth residual (as [`Model::depth_residual`]) is within `tau`, without the
    /// division.
    #[inline(always)]
    pub fn within(&self, p: &P, ray: &P, tau: f64) -> bool {
        let (r, m, _) = self.residual_and_raw_normal(p);
        let along = (m.x * ray[0] + m.y * ray[1] + m.z * ray[2]).abs();
        match self {
            Model::Graph { .. } => r.abs() <= tau * along,
            _ => r.abs() <= tau * along.max(0.1),
        }
    }

    /// [`Model::depth_residual`] and [`Model::normal`] at p together, sharing their work.
    pub fn depth_residual_and_normal(&self, p: &P, ray: &P) -> (f64, Vector3<f64>) {
        let (r, m, m2) = self.residual_and_raw_normal(p);
        let along = m.x * ray[0] + m.y * ray[1] + m.z * ray[2];
        match self {
            // A graph's residual is in z already, per unit (fx, fy, −1).
            Model::Graph { .. } => (r / along.abs(), m / m2.sqrt()),
            _ => (r / along.abs().max(0.1), m),
        }
    }

    /// Region growing's test of one point: its depth residual (as [`Model::depth_residual`])
    /// within `tau`, and the unit `normal` of the point's local fit within acos(`cos_tol`) of
    /// the surface's (as [`Model::normal`]). The same test, with the divisions and square roots
    /// the two would repeat left out; a NaN normal fails.
    #[inline(always)]
    pub fn admits(&self, p: &P, ray: &P, tau: f64, normal: [f64; 3], cos_tol: f64) -> bool {
        let (r, m, m2) = self.residual_and_raw_normal(p);
        let along = (m.x * ray[0] + m.y * ray[1] + m.z * ray[2]).abs();
        let limit = match self {
            Model::Graph { .. } => tau * along,
            _ => tau * along.max(0.1),
        };
        if r.abs() > limit {
            return false;
        }
        let dot = normal[0] * m.x + normal[1] * m.y + normal[2] * m.z;
        if cos_tol >= 0.0 {
            dot >= 0.0 && dot * dot >= cos_tol * cos_tol * m2
        } else {
            dot >= cos_tol * m2.sqrt()
        }
    }

    /// Unit normal towards the sensor at (the projection of) p.
    pub fn normal(&self, p: &P) -> Vector3<f64> {
        match self {
            Model::Plane { n, .. } => *n,
            Model::Graph { c, origin } => {
                let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
                let fx = c[1] + 2.0 * c[3] * x + c[4] * y;
                let fy = c[2] + c[4] * x + 2.0 * c[5] * y;
                Vector3::new(fx, fy, -1.0).normalize()
            }
            Model::Cylinder {
                axis, point, sense, ..
            } => {
                let d = Vector3::from(*p) - point;
                (d - axis * d.dot(axis)).normalize() * *sense
            }
            Model::Sphere { centre, sense, .. } => {
                (Vector3::from(*p) - centre).normalize() * *sense
            }
        }
    }
}

pub fn centroid(pts: &[P]) -> Vector3<f64> {
    pts.iter()
        .fold(Vector3::zeros(), |s, p| s + Vector3::from(*p))
        / pts.len().max(1) as f64
}

/// Total-least-squares plane, normal towards an orthographic sensor (−z).
#[cfg(test)]
pub fn fit_plane(pts: &[P]) -> Option<Model> {
    fit_plane_toward(pts, |_| [0.0, 0.0, 1.0])
}

/// [`fit_plane`] with the normal towards the sensor along the ray to the points' centroid: for
/// a pinhole that is not always −z (a face near the image's edge, nearly along the optical
/// axis, can face the camera with n.z > 0).
pub fn fit_plane_facing(pts: &[P], g: &super::grid::DepthGrid) -> Option<Model> {
    fit_plane_toward(pts, |c| g.ray(c))
}

/// The total-least-squares plane, its normal against `ray_to(centroid)`.
fn fit_plane_toward(pts: &[P], ray_to: impl Fn(&P) -> P) -> Option<Model> {
    if pts.len() < 3 {
        return None;
    }
    let c = centroid(pts);
    let mut m = Matrix3::zeros();
    for p in pts {
        let d = Vector3::from(*p) - c;
        m += d * d.transpose();
    }
    let e = SymmetricEigen::new(m);
    let i = e.eigenvalues.imin();
    let mut n: Vector3<f64> = e.eigenvectors.column(i).into_owned();
    if !n.iter().all(|v| v.is_finite()) || n.norm() < 0.5 {
        return None;
    }
    if n.dot(&Vector3::from(ray_to(&[c.x, c.y, c.z]))) > 0.0 {
        n = -n;
    }
    Some(Model::Plane { n, d: n.dot(&c) })
}

/// Least-squares graph quadric.
pub fn fit_graph(pts: &[P]) -> Option<Model> {
    if pts.len() < 6 {
        return None;
    }
    let c = centroid(pts);
    let origin = [c.x, c.y];
    let mut ata = Matrix6::zeros();
    let mut atb = Vector6::zeros();
    for p in pts {
        let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
        let row = Vector6::new(1.0, x, y, x * x, x * y, y * y);
        ata += row * row.transpose();
        atb += row * p[2];
    }
    let sol = ata.cholesky()?.solve(&atb);
    sol.iter().all(|v| v.is_finite()).then(|| Model::Graph {
        c: [sol[0], sol[1], sol[2], sol[3], sol[4], sol[5]],
        origin,
    })
}

pub fn rms(model: &Model, pts: &[P]) -> f64 {
    (pts.iter().map(|p| model.residual(p).powi(2)).sum::<f64>() / pts.len().max(1) as f64).sqrt()
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    pub axis: Vector3<f64>,
    /// A point on the axis.
    pub point: Vector3<f64>,
    pub radius: f64,
    pub rms: f64,
}

/// A cylinder through `pts` whose surface normals are `normals`: the axis is the direction all
/// normals are perpendicular to (the least eigenvector of Σ n nᵀ), then a circle fit in the plane
/// normal to it (algebraic, refined by Gauss–Newton on the geometric distance).
pub fn fit_cylinder(pts: &[P], normals: &[Vector3<f64>]) -> Option<Cylinder> {
    if pts.len() < 10 || normals.len() < 10 {
        return None;
    }
    let mut m = Matrix3::zeros();
    for n in normals {
        m += n * n.transpose();
    }
    let e = SymmetricEigen::new(m);
    let axis: Vector3<f64> = e
        .eigenvectors
        .column(e.eigenvalues.imin())
        .into_owned()
        .normalize();
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    let c = centroid(pts);
    let q: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| {
            let d = Vector3::from(*p) - c;
            (d.dot(&u), d.dot(&v))
        })
        .collect();
    // Kåsa: x² + y² + D x + E y + F = 0.
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (x, y) in &q {
        let row = Vector3::new(*x, *y, 1.0);
        ata += row * row.transpose();
        atb -= row * (x * x + y * y);
    }
    let s = ata.cholesky()?.solve(&atb);
    let (mut a, mut b) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = a * a + b * b - s[2];
    // NaN-safe: a non-positive or undefined radius² is no circle.
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    let mut r = r2.sqrt();
    for _ in 0..10 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for (x, y) in &q {
            let (dx, dy) = (x - a, y - b);
            let dist = (dx * dx + dy * dy).sqrt().max(1e-12);
            let res = dist - r;
            let j = Vector3::new(-dx / dist, -dy / dist, -1.0);
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let step = jtj.cholesky()?.solve(&(-jtr));
        a += step[0];
        b += step[1];
        r += step[2];
        if step.norm() < 1e-10 {
            break;
        }
    }
    let rms = (q
        .iter()
        .map(|(x, y)| (((x - a).powi(2) + (y - b).powi(2)).sqrt() - r).powi(2))
        .sum::<f64>()
        / q.len() as f64)
        .sqrt();
    (r.is_finite() && r > 0.0).then(|| Cylinder {
        axis,
        point: c + u * a + v * b,
        radius: r,
        rms,
    })
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub centre: Vector3<f64>,
    pub radius: f64,
    pub rms: f64,
}

/// Algebraic sphere fit |p|² + D·p + F = 0 (centred for conditioning).
pub fn fit_sphere(pts: &[P]) -> Option<Sphere> {
    if pts.len() < 10 {
        return None;
    }
    let c = centroid(pts);
    let mut ata = nalgebra::Matrix4::zeros();
    let mut atb = nalgebra::Vector4::zeros();
    for p in pts {
        let d = Vector3::from(*p) - c;
        let row = nalgebra::Vector4::new(d.x, d.y, d.z, 1.0);
        ata += row * row.transpose();
        atb -= row * d.norm_squared();
    }
    let s = ata.cholesky()?.solve(&atb);
    let centre = Vector3::new(-s[0] / 2.0, -s[1] / 2.0, -s[2] / 2.0);
    let r2 = centre.norm_squared() - s[3];
    // NaN-safe: a non-positive or undefined radius² is no circle.
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    let radius = r2.sqrt();
    let rms = (pts
        .iter()
        .map(|p| ((Vector3::from(*p) - c - centre).norm() - radius).powi(2))
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    Some(Sphere {
        centre: centre + c,
        radius,
        rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_recover_known_surfaces() {
        // Points on the plane x + 2y − 2z = −0.9 (unit normal (1, 2, −2)/3).
        let pts: Vec<P> = (0..100)
            .map(|i| {
                let (x, y) = ((i % 10) as f64 * 0.01, (i / 10) as f64 * 0.01);
                [x, y, (x + 2.0 * y + 0.9) / 2.0]
            })
            .collect();
        let Some(Model::Plane { n, d }) = fit_plane(&pts) else {
            panic!()
        };
        assert!(
            (n - Vector3::new(1.0, 2.0, -2.0) / 3.0).norm() < 1e-9,
            "{n:?}"
        );
        assert!((d + 0.3).abs() < 1e-9);
        // A cylinder of radius 25 mm along y, seen from −z.
        let mut cp = vec![];
        let mut cn = vec![];
        for i in 0..20 {
            for j in 0..20 {
                let a = -1.0 + i as f64 * 0.1;
                let p = Vector3::new(0.025 * a.sin(), j as f64 * 0.002, 0.4 - 0.025 * a.cos());
                cp.push([p.x, p.y, p.z]);
                cn.push(Vector3::new(a.sin(), 0.0, -a.cos()));
            }
        }
        let cyl = fit_cylinder(&cp, &cn).unwrap();
        assert!((cyl.radius - 0.025).abs() < 1e-9, "{}", cyl.radius);
        assert!(cyl.axis.y.abs() > 1.0 - 1e-9);
        let s = fit_sphere(
            &cp.iter()
                .map(|p| [p[0] * 0.0 + 0.02 * (p[1] * 50.0).cos(), p[1], p[2]])
                .collect::<Vec<_>>(),
        );
        let _ = s; // a non-sphere: any answer, no panic
    }

    #[test]
    fn admits_is_the_residual_test_and_the_angle_test() {
        use rand::{rngs::StdRng, Rng, SeedableRng};
        let models = [
            Model::Plane {
                n: Vector3::new(0.3, -0.2, -0.9).normalize(),
                d: -0.25,
            },
            Model::Graph {
                c: [0.3, 0.1, -0.2, 4.0, 1.0, -3.0],
                origin: [0.01, -0.02],
            },
            Model::Cylinder {
                axis: Vector3::new(0.0, 1.0, 0.1).normalize(),
                point: Vector3::new(0.0, 0.0, 0.35),
                r: 0.03,
                sense: 1.0,
            },
            Model::Sphere {
                centre: Vector3::new(0.01, 0.0, 0.33),
                r: 0.04,
                sense: -1.0,
            },
        ];
        let mut rng = StdRng::seed_from_u64(1);
        let (mut seen_yes, mut seen_no) = (0, 0);
        for m in &models {
            for _ in 0..4000 {
                let p = [
                    rng.random_range(-0.03..0.03),
                    rng.random_range(-0.03..0.03),
                    rng.random_range(0.27..0.33),
                ];
                // Pixel normals near the model's, so that both verdicts occur.
                let n = m.normal(&p);
                let slopes = [
                    -n.x / n.z + rng.random_range(-0.4..0.4),
                    -n.y / n.z + rng.random_range(-0.4..0.4),
                ];
                let (tau, cos_tol) = (0.02, 15f64.to_radians().cos());
                let pixel = Vector3::new(slopes[0], slopes[1], -1.0).normalize();
                // An orthographic grid's ray and a pinhole's.
                for ray in [[0.0, 0.0, 1.0], [p[0] / p[2], p[1] / p[2], 1.0]] {
                    // The plain definition: the residual in depth along the ray (a graph's
                    // is in z, per unit (fx, fy, −1); the others' is geometric, along a unit
                    // normal, the normal's component along the ray kept from 0), and the angle
                    // between unit normals.
                    let r = Vector3::from(ray);
                    let res = match m {
                        Model::Graph { .. } => {
                            let raw = n / -n.z;
                            m.residual(&p).abs() / raw.dot(&r).abs()
                        }
                        _ => m.residual(&p).abs() / n.dot(&r).abs().max(0.1),
                    };
                    let cos = pixel.dot(&n);
                    if (res - tau).abs() < 1e-9 || (cos - cos_tol).abs() < 1e-9 {
                        continue; // a knife edge: rounding may fall either way
                    }
                    let want = res <= tau && cos >= cos_tol;
                    let px = [pixel.x, pixel.y, pixel.z];
                    assert_eq!(m.admits(&p, &ray, tau, px, cos_tol), want, "{m:?} at {p:?}");
                    // An obtuse tolerance takes the other branch.
                    let wide = (100f64).to_radians().cos();
                    assert_eq!(m.admits(&p, &ray, tau, px, wide), res <= tau && cos >= wide);
                    let (r2, n2) = m.depth_residual_and_normal(&p, &ray);
                    assert!((r2.abs() - res).abs() < 1e-9 && (n2 - n).norm() < 1e-12);
                    if want {
                        seen_yes += 1;
                    } else {
                        seen_no += 1;
                    }
                }
            }
        }
        assert!(seen_yes > 1000 && seen_no > 1000, "{seen_yes} / {seen_no}");
        // No normal (a pixel without a local fit) never passes.
        let ray = [0.0, 0.0, 1.0];
        assert!(!models[0].admits(&[0.0, 0.0, 0.27], &ray, 1.0, [f64::NAN; 3], 0.5));
    }
}
