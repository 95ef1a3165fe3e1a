//! Pieces of measured surface: features where an object's segmented patches give no grasp.
//!
//! A free-form surface (a figurine, a blob of rounded parts, a torus's tube) breaks into
//! fragments smaller than a contact needs, or into none that is a plane or a quadric, yet it is
//! smooth at a fingertip's scale. A piece is a graph quadric `h = f(u, v)` fitted in its own
//! tangent frame to the object's measured points within `objects.piece_radius` of a seed (the
//! seeds a radius apart over the object), kept when it fits them to `objects.piece_max_rms`.
//! It is a feature like any patch (opposition, preshape, fitting by the variance of fingertip
//! travel, verification against the data, μ from its normals), and what the validity checks
//! ask of a contact's data they ask of the points on its surface ([`PieceSurface`]): the
//! contact backed by them, its normal checked against them.
//!
//! [`PieceSurface`]: crate::surface::PieceSurface

use super::{ObjectParams, SceneObject};
use crate::geometry::{P3, V3};
use crate::surface::{implicit_coefficients, QuadricClass, Shape, Surface, SurfacePatch};
use nalgebra::{Matrix4, Matrix6, Unit, Vector6};
use rstar::{primitives::GeomWithData, RTree};
use std::collections::{HashMap, HashSet};

/// A piece needs this many points: a fingertip-sized disc at 1–2 mm sampling holds hundreds.
const MIN_POINTS: usize = 40;

/// A piece may be concave this little (a saddle's gentle direction, a torus's inside): a
/// fingertip of a few millimetres touches such a surface at one point.
const MIN_CONCAVE_RADIUS: f64 = 0.05;

/// Beyond this slope over its tangent plane a disc folds over (it holds two sides of a thin
/// part, or an edge): not one piece.
const MAX_SLOPE: f64 = 1.0;

/// Seeds this many radii apart: neighbouring discs overlap by a fifth of their width, so
/// that a contact anywhere has a disc with room around it, and few discs repeat one another.
const SEED_SPACING: f64 = 0.8;

/// The disc radii tried about each seed, as shares of `piece_radius`, largest first.
const SHRINK: [f64; 3] = [1.0, 0.75, 0.5];

/// At most this many pieces an object: see [`spread`].
const MAX_PIECES: usize = 48;

/// Unlabelled points this far outside the object's box may still be its own.
const BOX_PAD: f64 = 0.003;

/// The pieces of `object`, ids from `first_id`: `points` are everything measured with patch
/// labels (0: in no patch), `patches` every patch (the object's give the points their outward
/// side).
pub fn pieces(
    points: &[(P3, u32)],
    patches: &[SurfacePatch],
    object: &SceneObject,
    params: &ObjectParams,
    first_id: u32,
) -> Vec<SurfacePatch> {
    let r = params.piece_radius;
    if r <= 0.0 {
        return Vec::new();
    }
    let own: HashSet<u32> = object.patches.iter().copied().collect();
    let shapes: HashMap<u32, Shape> = patches
        .iter()
        .filter(|p| own.contains(&p.id) && !p.inferred && !p.piece)
        .filter_map(|p| Shape::of(p).ok().map(|s| (p.id, s)))
        .collect();
    let support = patches.iter().find(|p| p.support).and_then(|p| p.plane());
    let mine: Vec<(P3, u32)> = points
        .iter()
        .filter(|(q, l)| {
            own.contains(l) || (*l == 0 && in_box(object, q) && above(support.as_ref(), q, params))
        })
        .copied()
        .collect();
    if mine.len() < MIN_POINTS {
        return Vec::new();
    }
    let tree = RTree::bulk_load(
        mine.iter()
            .enumerate()
            .map(|(i, (q, _))| GeomWithData::new([q.x, q.y, q.z], i))
            .collect(),
    );
    let mut out = Vec::new();
    for seed in seeds(&mine, SEED_SPACING * r) {
        let id = first_id + out.len() as u32;
        // The largest disc about the seed that one quadric fits: where the surface curves
        // tightly (a torus's tube) only a smaller one does.
        let piece = SHRINK.iter().find_map(|k| {
            let rr = k * r;
            let near: Vec<&(P3, u32)> = tree
                .locate_within_distance([seed.x, seed.y, seed.z], rr * rr)
                .map(|g| &mine[g.data])
                .collect();
            fit_piece(&near, &shapes, object, params, id)
        });
        out.extend(piece);
    }
    let mut kept = spread(out, MAX_PIECES);
    for (i, p) in kept.iter_mut().enumerate() {
        p.id = first_id + i as u32;
    }
    kept
}

/// At most `max` of `pieces`, spread over the object: the one with most points first, then
/// each next the farthest from those kept: sets grow as the cube of the pieces, and the
/// planner tries only the best of them (`MAX_PIECE_SETS`) anyway.
fn spread(mut pieces: Vec<SurfacePatch>, max: usize) -> Vec<SurfacePatch> {
    if pieces.len() <= max {
        return pieces;
    }
    let first = (0..pieces.len())
        .max_by_key(|&i| (pieces[i].point_count, std::cmp::Reverse(i)))
        .unwrap_or(0);
    let mut kept = vec![pieces.swap_remove(first)];
    let mut gap: Vec<f64> = pieces
        .iter()
        .map(|p| (p.centroid - kept[0].centroid).norm())
        .collect();
    while kept.len() < max && !pieces.is_empty() {
        let far = (0..pieces.len())
            .max_by(|&a, &b| gap[a].total_cmp(&gap[b]).then(b.cmp(&a)))
            .unwrap_or(0);
        kept.push(pieces.swap_remove(far));
        gap.swap_remove(far);
        let last = kept[kept.len() - 1].centroid;
        for (g, p) in gap.iter_mut().zip(&pieces) {
            *g = g.min((p.centroid - last).norm());
        }
    }
    kept
}

fn in_box(object: &SceneObject, q: &P3) -> bool {
    let b = &object.bounding_box;
    let local = b.pose.inverse_transform_point(q);
    (0..3).all(|i| local[i].abs() <= 0.5 * b.size[i] + BOX_PAD)
}

fn above(support: Option<&crate::geometry::Plane>, q: &P3, params: &ObjectParams) -> bool {
    support.is_none_or(|s| s.signed_distance(q) >= params.min_height)
}

/// One point per occupied cell of side `r`, the one nearest its cell's mean: seeds about `r`
/// apart over the whole surface.
fn seeds(points: &[(P3, u32)], r: f64) -> Vec<P3> {
    let mut cells: HashMap<[i64; 3], Vec<P3>> = HashMap::new();
    for (q, _) in points {
        let key = [0, 1, 2].map(|i| (q[i] / r).floor() as i64);
        cells.entry(key).or_default().push(*q);
    }
    let mut keys: Vec<&[i64; 3]> = cells.keys().collect();
    keys.sort_unstable();
    keys.into_iter()
        .filter_map(|k| {
            let pts = &cells[k];
            let mean = pts.iter().fold(V3::zeros(), |a, q| a + q.coords) / pts.len() as f64;
            pts.iter()
                .min_by(|a, b| {
                    (a.coords - mean)
                        .norm_squared()
                        .total_cmp(&(b.coords - mean).norm_squared())
                })
                .copied()
        })
        .collect()
}

/// The disc's tangent frame: its centroid, the axes of its spread and its normal, outward.
struct Frame {
    c: P3,
    e1: V3,
    e2: V3,
    n: V3,
}

impl Frame {
    fn local(&self, q: &P3) -> (f64, f64, f64) {
        let w = q - self.c;
        (w.dot(&self.e1), w.dot(&self.e2), w.dot(&self.n))
    }

    fn point(&self, u: f64, v: f64, h: f64) -> P3 {
        self.c + self.e1 * u + self.e2 * v + self.n * h
    }
}

/// The frame of a disc of points, its normal turned outward: by the normals of the patches
/// its points are in, or (none labelled) away from the object's centroid.
fn frame(near: &[&(P3, u32)], shapes: &HashMap<u32, Shape>, object: &SceneObject) -> Option<Frame> {
    let (c, [mut n, _, e1]) = crate::geometry::principal_axes(near.iter().map(|(q, _)| q))?;
    let vote: f64 = near
        .iter()
        .step_by((near.len() / 64).max(1))
        .filter_map(|(q, l)| shapes.get(l).map(|s| s.normal_at(q).dot(&n).signum()))
        .sum();
    let side = if vote != 0.0 {
        vote
    } else {
        (c - object.centroid).dot(&n)
    };
    if side == 0.0 {
        return None;
    }
    if side < 0.0 {
        n = -n;
    }
    let e2 = n.cross(&e1);
    Some(Frame { c, e1, e2, n })
}

/// The least-squares graph quadric `h = a u² + b uv + c v² + d u + e v + f` of the disc in its
/// frame, and the RMS and largest of its residuals.
fn graph_quadric(local: &[(f64, f64, f64)]) -> Option<(Vector6<f64>, f64, f64)> {
    let row = |u: f64, v: f64| Vector6::new(u * u, u * v, v * v, u, v, 1.0);
    let (ata, atb) = local.iter().fold(
        (Matrix6::zeros(), Vector6::zeros()),
        |(m, b), &(u, v, h)| {
            let x = row(u, v);
            (m + x * x.transpose(), b + x * h)
        },
    );
    let k = ata.cholesky()?.solve(&atb);
    let res: Vec<f64> = local
        .iter()
        .map(|&(u, v, h)| h - row(u, v).dot(&k))
        .collect();
    let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
    let max = res.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    Some((k, rms, max))
}

/// A piece over a disc of points, when one graph quadric fits them and they do not fold.
fn fit_piece(
    near: &[&(P3, u32)],
    shapes: &HashMap<u32, Shape>,
    object: &SceneObject,
    params: &ObjectParams,
    id: u32,
) -> Option<SurfacePatch> {
    if near.len() < MIN_POINTS {
        return None;
    }
    let f = frame(near, shapes, object)?;
    let local: Vec<(f64, f64, f64)> = near.iter().map(|(q, _)| f.local(q)).collect();
    let (k, rms, max) = graph_quadric(&local)?;
    if rms > params.piece_max_rms || max > 4.0 * params.piece_max_rms {
        return None;
    }
    let height =
        |u: f64, v: f64| k[0] * u * u + k[1] * u * v + k[2] * v * v + k[3] * u + k[4] * v + k[5];
    let slope = |u: f64, v: f64| {
        (
            2.0 * k[0] * u + k[1] * v + k[3],
            k[1] * u + 2.0 * k[2] * v + k[4],
        )
    };
    if local.iter().any(|&(u, v, _)| {
        let (a, b) = slope(u, v);
        a.hypot(b) > MAX_SLOPE
    }) {
        return None;
    }
    let mut uv: Vec<[f64; 2]> = local.iter().map(|&(u, v, _)| [u, v]).collect();
    let hull = crate::geometry::convex_hull_2d(&mut uv);
    if hull.len() < 3 {
        return None;
    }
    let (area, mid) = hull_area_centroid(&hull);
    let boundary: Vec<P3> = hull
        .iter()
        .map(|&[u, v]| f.point(u, v, height(u, v)))
        .collect();
    let centroid = f.point(mid[0], mid[1], height(mid[0], mid[1]));
    let (su, sv) = slope(mid[0], mid[1]);
    let normal = Unit::new_normalize(f.n - f.e1 * su - f.e2 * sv);
    // Principal curvatures of h over the tangent plane: bulging outward is h concave.
    let hess = nalgebra::Matrix2::new(2.0 * k[0], k[1], k[1], 2.0 * k[2]);
    let kk = hess.symmetric_eigenvalues();
    let (k_lo, k_hi) = (kk.min(), kk.max());
    let radius = 1.0 / k_lo.abs().max(k_hi.abs()).max(1e-3);
    Some(SurfacePatch {
        id,
        view: 0,
        surface: Surface::Quadric {
            class: QuadricClass::Other,
            coefficients: implicit_coefficients(&homogeneous(&f, &k)),
            radius,
            convex: k_hi <= 1.0 / MIN_CONCAVE_RADIUS,
        },
        boundary,
        normal,
        centroid,
        area,
        point_count: near.len() as u32,
        fit_rms: rms,
        support: false,
        inferred: false,
        piece: true,
        wall: false,
    })
}

/// `h − f(u, v)` as a homogeneous quadric of the planning frame: positive outside.
fn homogeneous(f: &Frame, k: &Vector6<f64>) -> Matrix4<f64> {
    let (a, b, c, d, e, g) = (k[0], k[1], k[2], k[3], k[4], k[5]);
    let m = Matrix4::new(
        -a,
        -b / 2.0,
        0.0,
        -d / 2.0,
        -b / 2.0,
        -c,
        0.0,
        -e / 2.0,
        0.0,
        0.0,
        0.0,
        0.5,
        -d / 2.0,
        -e / 2.0,
        0.5,
        -g,
    );
    let row = |axis: &V3| [axis.x, axis.y, axis.z, -axis.dot(&f.c.coords)];
    let (r1, r2, r3) = (row(&f.e1), row(&f.e2), row(&f.n));
    let t = Matrix4::new(
        r1[0], r1[1], r1[2], r1[3], r2[0], r2[1], r2[2], r2[3], r3[0], r3[1], r3[2], r3[3], 0.0,
        0.0, 0.0, 1.0,
    );
    t.transpose() * m * t
}

fn hull_area_centroid(hull: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..hull.len() {
        let (p, q) = (hull[i], hull[(i + 1) % hull.len()]);
        let w = p[0] * q[1] - q[0] * p[1];
        a += w;
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    let a = 0.5 * a;
    (a.abs(), [cx / (6.0 * a), cy / (6.0 * a)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::OrientedBox;
    use nalgebra::Isometry3;

    fn object(centroid: P3) -> SceneObject {
        SceneObject {
            id: 1,
            patches: vec![],
            centroid,
            bounding_box: OrientedBox {
                pose: Isometry3::translation(centroid.x, centroid.y, centroid.z),
                size: V3::new(1.0, 1.0, 1.0),
            },
            point_count: 0,
        }
    }

    /// Points of a sphere of radius `r` about the origin, 1 mm apart near `towards`.
    fn sphere_points(r: f64) -> Vec<(P3, u32)> {
        let mut v = Vec::new();
        let n = (std::f64::consts::PI * r / 0.001) as i64;
        for i in 1..n {
            let theta = std::f64::consts::PI * i as f64 / n as f64;
            let m = ((2.0 * std::f64::consts::PI * r * theta.sin()) / 0.001).ceil() as i64;
            for j in 0..m {
                let phi = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
                v.push((
                    P3::new(
                        r * theta.sin() * phi.cos(),
                        r * theta.sin() * phi.sin(),
                        r * theta.cos(),
                    ),
                    0,
                ));
            }
        }
        v
    }

    #[test]
    fn a_piece_of_a_sphere_is_its_sphere_near_the_disc() {
        // Worked by hand: on a sphere of radius 40 mm every piece's surface passes within the
        // fit's error of the sphere, its outward normal is radial (away from the centre, which
        // is the object's centroid: no labels), and it bulges outward with radius ≈ 40 mm.
        let r = 0.04;
        let pts = sphere_points(r);
        let params = ObjectParams {
            piece_radius: 0.012,
            ..ObjectParams::default()
        };
        let ps = pieces(&pts, &[], &object(P3::origin()), &params, 100);
        assert!(ps.len() > 20, "{}", ps.len());
        for p in &ps {
            assert!(p.piece && p.id >= 100);
            let shape = Shape::of(p).unwrap();
            for q in p.boundary.iter().chain([&p.centroid]) {
                assert!((q.coords.norm() - r).abs() < 2e-4, "{}", q.coords.norm());
                let radial = q.coords.normalize();
                assert!(shape.normal_at(q).dot(&radial) > 0.999);
            }
            let outside = P3::from(p.centroid.coords * 1.05);
            assert!(shape.distance(&outside) > 0.0);
            let Surface::Quadric { radius, convex, .. } = p.surface else {
                panic!()
            };
            assert!(convex && (radius - r).abs() < 0.006, "{radius}");
            assert!(p.area > 2e-4, "{}", p.area);
        }
    }

    #[test]
    fn no_piece_straddles_an_edge() {
        // Two faces of a box meeting at a right angle: no graph quadric fits both within
        // half a millimetre.
        let mut pts = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                let (a, b) = (i as f64 * 0.001, j as f64 * 0.001);
                pts.push((P3::new(a, b, 0.0), 0));
                pts.push((P3::new(0.0, b, -a - 0.001), 0));
            }
        }
        let params = ObjectParams {
            piece_radius: 0.012,
            ..ObjectParams::default()
        };
        let ps = pieces(
            &pts,
            &[],
            &object(P3::new(0.015, 0.015, -0.015)),
            &params,
            1,
        );
        assert!(!ps.is_empty());
        for p in &ps {
            // A piece lies on one face, or mostly on one and bends over the edge onto the
            // other by less than the contact margin (3 mm; where contacts may not be), as a
            // disc of 0.5 mm RMS can: nothing straddles the edge.
            let on_top = |q: &P3| q.z.abs() < 1e-3;
            let on_side = |q: &P3| q.x.abs() < 1e-3;
            assert!(
                p.boundary.iter().all(|q| on_top(q) || on_side(q)),
                "{:?}",
                p.boundary
            );
            let over_top = p
                .boundary
                .iter()
                .filter(|q| !on_side(q))
                .map(|q| q.x)
                .fold(0.0, f64::max);
            let over_side = p
                .boundary
                .iter()
                .filter(|q| !on_top(q))
                .map(|q| -q.z)
                .fold(0.0, f64::max);
            assert!(
                over_top.min(over_side) < 2e-3,
                "{over_top} {over_side} {:?}",
                p.boundary
            );
        }
    }
}
