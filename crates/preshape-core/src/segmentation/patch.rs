//! A grown region as a surface patch in the planning frame: its plane or quadric, boundary,
//! area and fit.

use super::derivatives::{Noise, PixelNormals};
use super::fit::{fit_graph, fit_plane_facing, rms, Model, P};
use super::grid::DepthGrid;
use super::grow::{curved_model, prefers_quadric};
use super::{boundary, fit, SegmentationParams, ViewInput};
use crate::geometry::P3;
use crate::surface::{QuadricClass, Surface, SurfacePatch};
use nalgebra::{Matrix4, Vector3};

/// A region's outline on the grid: its boundary pixels traced from the top-most, left-most
/// one, and the corners that simplify it (at least three).
type Outline = (Vec<(isize, isize)>, Vec<usize>);

#[allow(clippy::too_many_arguments)]
pub(super) fn make_patch(
    g: &DepthGrid,
    d: &PixelNormals,
    region: &[u32],
    r: u32,
    pix: &[usize],
    pts: &mut Vec<P>,
    id: u32,
    input: &ViewInput,
    params: &SegmentationParams,
    noise: Noise,
) -> Option<SurfacePatch> {
    let pose = &input.sensor_pose;
    // The caller's buffer, reused from patch to patch.
    pts.clear();
    pts.extend(pix.iter().map(|&k| g.point(k)));
    let pts = &pts[..];
    let plane = fit_plane_facing(pts, g)?;
    let plane_rms = rms(&plane, pts);
    let (contour, keep) = outline(g, region, r, pix, params)?;
    let to_world = |p: P| pose * P3::new(p[0], p[1], p[2]);
    let planar_patch = || {
        let Model::Plane { n, d: off } = plane else {
            return None;
        };
        let boundary: Vec<P3> = keep
            .iter()
            .map(|&i| {
                // Where the boundary pixel's ray meets the plane.
                let (x, y) = contour[i];
                to_world(g.on_plane(x as f64, y as f64, &[n.x, n.y, n.z], off))
            })
            .collect();
        let outward = pose.rotation * n;
        let mut p = SurfacePatch::planar(id, input.view, boundary, outward).ok()?;
        p.point_count = pix.len() as u32;
        p.fit_rms = plane_rms;
        Some(p)
    };
    if is_flat(g, d, pix, pts)? {
        return planar_patch();
    }
    // A quadric patch: cylinder, sphere or a general graph quadric; a plane after all when no
    // curved model beats it.
    match quadric_patch(g, d, pix, pts, &contour, &keep, id, input, params, noise) {
        Curved::Patch(p) => Some(*p),
        Curved::Plane => planar_patch(),
        Curved::NoFit => None,
    }
}

/// What a region that is not flat gives.
enum Curved {
    /// A curved patch.
    Patch(Box<SurfacePatch>),
    /// The graph fitted better, yet no curved model beats the plane: a plane it is.
    Plane,
    /// No graph quadric fits the region's points: no patch.
    NoFit,
}

/// The region as a cylinder, sphere or general graph quadric patch.
#[allow(clippy::too_many_arguments)]
fn quadric_patch(
    g: &DepthGrid,
    d: &PixelNormals,
    pix: &[usize],
    pts: &[P],
    contour: &[(isize, isize)],
    keep: &[usize],
    id: u32,
    input: &ViewInput,
    params: &SegmentationParams,
    noise: Noise,
) -> Curved {
    let pose = &input.sensor_pose;
    let to_world = |p: P| pose * P3::new(p[0], p[1], p[2]);
    let normals: Vec<Vector3<f64>> = pix
        .iter()
        .filter_map(|&k| d.normal(k))
        .map(Vector3::from)
        .collect();
    let centroid_s = fit::centroid(pts);
    let Some(graph) = fit_graph(pts) else {
        return Curved::NoFit;
    };
    let graph_rms = rms(&graph, pts);
    let tau = params.residual_sigmas * noise.sigma(centroid_s.z);
    let n_c = graph.normal(&[centroid_s.x, centroid_s.y, centroid_s.z]);
    let (model, fit_rms) = curved_model(pts, &normals, graph, graph_rms, tau);
    let Some((class, q4, radius, convex)) = quadric_of(model) else {
        return Curved::Plane;
    };
    // pᵀ Q p = 0 in the sensor frame with p = T⁻¹ p_world.
    let t_inv = pose.inverse().to_homogeneous();
    let qw = t_inv.transpose() * q4 * t_inv;
    let w = g.width() as isize;
    let boundary: Vec<P3> = keep
        .iter()
        .map(|&i| {
            let (x, y) = contour[i];
            to_world(g.point((y * w + x) as usize))
        })
        .collect();
    Curved::Patch(Box::new(SurfacePatch {
        id,
        view: input.view,
        surface: Surface::Quadric {
            class,
            coefficients: crate::surface::implicit_coefficients(&qw),
            radius,
            convex,
        },
        boundary,
        normal: nalgebra::Unit::new_normalize(pose.rotation * n_c),
        centroid: pose * P3::from(centroid_s),
        area: area(g, d, pix),
        point_count: pix.len() as u32,
        fit_rms,
        support: false,
        inferred: false,
        piece: false,
        wall: false,
    }))
}

/// The region's boundary pixels, traced from the top-most, left-most one, and the corners of
/// its simplified outline; `None` for fewer than three.
fn outline(
    g: &DepthGrid,
    region: &[u32],
    r: u32,
    pix: &[usize],
    params: &SegmentationParams,
) -> Option<Outline> {
    let (w, h) = (g.width() as isize, g.height() as isize);
    let inside = |x: isize, y: isize| {
        x >= 0 && y >= 0 && x < w && y < h && region[(y * w + x) as usize] == r
    };
    let start = pix.iter().min()?;
    let contour = boundary::trace(
        &inside,
        ((*start as isize) % w, (*start as isize) / w),
        4 * pix.len() + 8,
    );
    let c2: Vec<(f64, f64)> = contour.iter().map(|&(x, y)| (x as f64, y as f64)).collect();
    let keep = boundary::simplify_closed(&c2, params.boundary_tolerance);
    if keep.len() < 3 {
        return None;
    }
    Some((contour, keep))
}

/// Plane or quadric, decided on a sample (a large table need not be fitted twice in full):
/// flat when few pixels have a normal, no graph quadric fits, or the quadric does not fit
/// enough better.
fn is_flat(g: &DepthGrid, d: &PixelNormals, pix: &[usize], pts: &[P]) -> Option<bool> {
    let with_normal = pix.iter().filter(|&&k| d.is_valid(k)).count();
    let stride = pts.len().div_ceil(5000).max(1);
    let sample: Vec<P> = pts.iter().copied().step_by(stride).collect();
    let sample_plane = fit_plane_facing(&sample, g)?;
    let graph = fit_graph(&sample);
    Some(
        with_normal < 10
            || graph
                .as_ref()
                .is_none_or(|q| !prefers_quadric(rms(&sample_plane, &sample), rms(q, &sample))),
    )
}

/// A curved model's class, its quadric in the sensor frame, its radius (of the largest
/// curvature, for a general quadric) and whether it is convex; `None` for a plane.
fn quadric_of(model: Model) -> Option<(QuadricClass, Matrix4<f64>, f64, bool)> {
    Some(match model {
        Model::Cylinder {
            axis,
            point,
            r,
            sense,
        } => (
            QuadricClass::Cylinder,
            cylinder_q(&point, &axis, r),
            r,
            sense > 0.0,
        ),
        Model::Sphere { centre, r, sense } => {
            (QuadricClass::Sphere, sphere_q(&centre, r), r, sense > 0.0)
        }
        Model::Graph { c, origin } => {
            let (hh, kk) = graph_hk(&c);
            let kmax = hh.abs() + (hh * hh - kk).max(0.0).sqrt();
            (
                QuadricClass::Other,
                graph_q(&c, origin),
                1.0 / kmax.max(1e-9),
                hh < 0.0,
            )
        }
        Model::Plane { .. } => return None,
    })
}

/// The region's area: each pixel's footprint over the cosine of its incidence (n · ray, the
/// ray at unit depth: a pinhole pixel's solid angle times its range² comes to the same).
fn area(g: &DepthGrid, d: &PixelNormals, pix: &[usize]) -> f64 {
    pix.iter()
        .map(|&k| {
            let [fx, fy] = g.footprint(k);
            match d.normal(k) {
                Some(n) => {
                    let r = g.ray(&g.point(k));
                    fx * fy / (n[0] * r[0] + n[1] * r[1] + n[2] * r[2]).abs().max(0.1)
                }
                None => fx * fy,
            }
        })
        .sum()
}

/// H and K of a graph quadric at its origin (Besl & Jain's height convention).
pub(super) fn graph_hk(c: &[f64; 6]) -> (f64, f64) {
    let (hx, hy, hxx, hxy, hyy) = (-c[1], -c[2], -2.0 * c[3], -c[4], -2.0 * c[5]);
    let g = 1.0 + hx * hx + hy * hy;
    let k = (hxx * hyy - hxy * hxy) / (g * g);
    let h = ((1.0 + hx * hx) * hyy - 2.0 * hx * hy * hxy + (1.0 + hy * hy) * hxx)
        / (2.0 * g * g.sqrt());
    (h, k)
}

/// Homogeneous quadric matrices (pᵀ Q p = 0 with p = (x, y, z, 1)).
pub(super) fn cylinder_q(point: &Vector3<f64>, axis: &Vector3<f64>, r: f64) -> Matrix4<f64> {
    let m = nalgebra::Matrix3::identity() - axis * axis.transpose();
    let mc = m * point;
    let mut q = Matrix4::zeros();
    q.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
    q.fixed_view_mut::<3, 1>(0, 3).copy_from(&(-mc));
    q.fixed_view_mut::<1, 3>(3, 0).copy_from(&(-mc).transpose());
    q[(3, 3)] = point.dot(&mc) - r * r;
    q
}

pub(super) fn sphere_q(c: &Vector3<f64>, r: f64) -> Matrix4<f64> {
    cylinder_q(c, &Vector3::zeros(), r)
}

pub(super) fn graph_q(c: &[f64; 6], o: [f64; 2]) -> Matrix4<f64> {
    // z − f(x − ox, y − oy) = 0, written in x, y directly.
    let (ox, oy) = (o[0], o[1]);
    // f = c0 + c1 X + c2 Y + c3 X² + c4 XY + c5 Y², X = x − ox, Y = y − oy.
    let a = -c[3];
    let b = -c[5];
    let dxy = -c[4];
    let gx = -(c[1] - 2.0 * c[3] * ox - c[4] * oy);
    let gy = -(c[2] - 2.0 * c[5] * oy - c[4] * ox);
    let j = -(c[0] - c[1] * ox - c[2] * oy + c[3] * ox * ox + c[4] * ox * oy + c[5] * oy * oy);
    Matrix4::new(
        a,
        dxy / 2.0,
        0.0,
        gx / 2.0, //
        dxy / 2.0,
        b,
        0.0,
        gy / 2.0, //
        0.0,
        0.0,
        0.0,
        0.5, //
        gx / 2.0,
        gy / 2.0,
        0.5,
        j,
    )
}
