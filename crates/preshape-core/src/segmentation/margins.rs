//! What growth leaves unclaimed: the edge margins the derivative window could not classify,
//! filled by residual, and faces seen nearly edge-on, each given a RANSAC plane.

use super::fit::{fit_plane_facing, rms, Model, P};
use super::grid::DepthGrid;
use super::grow::Tolerance;
use super::seeds::flood;
use super::SegmentationParams;
use std::collections::BinaryHeap;

/// Connected unclaimed pieces of at least `min_region` pixels: the plane with most inliers
/// (within τ) of 64 deterministic RANSAC draws, refitted; its connected inliers form a region
/// when it holds at least `min_region` pixels and fits within the noise.
pub(super) fn leftover_planes(
    g: &DepthGrid,
    region: &mut [u32],
    models: &mut Vec<Model>,
    tau: Tolerance,
    params: &SegmentationParams,
) {
    // A point is an inlier within τ at its depth, along its ray.
    let inlier = |m: &Model, p: &P| m.depth_residual(p, &g.ray(p)).abs() <= tau.at(p[2]);
    use rand::{rngs::StdRng, Rng, SeedableRng};
    let (w, h, lat) = (g.width(), g.height(), g.lattice());
    let mut seen = vec![false; w * h];
    let mut taken = vec![false; w * h];
    let mut rng = StdRng::seed_from_u64(7);
    for start in 0..w * h {
        if seen[start] || region[start] != 0 || !g.valid(start) {
            continue;
        }
        let comp = flood(start, lat, &mut seen, |q| region[q] == 0 && g.valid(q));
        if comp.len() < params.min_region {
            continue;
        }
        let pts: Vec<P> = comp.iter().map(|&k| g.point(k)).collect();
        let mut best: Option<(usize, Model)> = None;
        for _ in 0..64 {
            let tri = [0, 1, 2].map(|_| pts[rng.random_range(0..pts.len())]);
            let Some(m) = fit_plane_facing(&tri, g) else {
                continue;
            };
            let count = pts.iter().filter(|p| inlier(&m, p)).count();
            if best.as_ref().is_none_or(|(c, _)| count > *c) {
                best = Some((count, m));
            }
        }
        let Some((_, m)) = best else { continue };
        let inliers: Vec<P> = pts.iter().copied().filter(|p| inlier(&m, p)).collect();
        let Some(m) = fit_plane_facing(&inliers, g) else {
            continue;
        };
        // The largest connected set of inliers.
        let is_in = |k: usize| inlier(&m, &g.point(k));
        // Within this piece (its pixels are exactly the unclaimed valid ones connected to it).
        let mut best_set: Vec<usize> = Vec::new();
        for &k0 in &comp {
            if taken[k0] || !is_in(k0) {
                continue;
            }
            let set = flood(k0, lat, &mut taken, |q| {
                region[q] == 0 && g.valid(q) && is_in(q)
            });
            if set.len() > best_set.len() {
                best_set = set;
            }
        }
        let set_pts: Vec<P> = best_set.iter().map(|&k| g.point(k)).collect();
        let z = super::fit::centroid(&set_pts).z;
        if best_set.len() >= params.min_region && rms(&m, &set_pts) <= 0.6 * tau.at(z) {
            let id = models.len() as u32;
            for &k in &best_set {
                region[k] = id;
            }
            models.push(m);
        }
    }
}

/// cos 35°: 3 × 3 central-difference normals on quantised depth scatter by about 10°.
pub(super) const FILL_NORMAL_COS: f64 = 0.819_152;
/// Depth noise over the pixel footprint below which those normals are worth testing (a
/// striper's 0.3 mm at 1 mm pixels).
const RELIABLE_NOISE: f64 = 0.5;

/// Depth slopes (∂z/∂x, ∂z/∂y) from central differences over a pixel's 3 × 3 neighbourhood,
/// on an orthographic grid.
pub(super) fn local_slopes(g: &DepthGrid, k: usize) -> Option<[f64; 2]> {
    let (w, h) = (g.width(), g.height());
    let (x, y) = g.lattice().xy(k);
    if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
        return None;
    }
    let z = g.depth();
    let (l, r, u, d) = (z[k - 1], z[k + 1], z[k - w], z[k + w]);
    if !(l.is_finite() && r.is_finite() && u.is_finite() && d.is_finite()) {
        return None;
    }
    let s = 2.0 * g.steps()[0];
    Some([(r - l) / s, (d - u) / s])
}

/// A pixel's normal (unit, towards the sensor) from central differences of its 4-neighbours'
/// points.
pub(super) fn local_normal(g: &DepthGrid, k: usize) -> Option<[f64; 3]> {
    let (w, h) = (g.width(), g.height());
    let (x, y) = g.lattice().xy(k);
    if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
        return None;
    }
    let ok = [k - 1, k + 1, k - w, k + w].iter().all(|&q| g.valid(q));
    if !ok {
        return None;
    }
    let v = |a: usize, b: usize| {
        let (p, q) = (g.point(a), g.point(b));
        nalgebra::Vector3::new(q[0] - p[0], q[1] - p[1], q[2] - p[2])
    };
    let c = v(k - 1, k + 1).cross(&v(k - w, k + w));
    let ray = nalgebra::Vector3::from(g.ray(&g.point(k)));
    let n = c.try_normalize(0.0)?;
    let n = if n.dot(&ray) > 0.0 { -n } else { n };
    Some([n.x, n.y, n.z])
}

/// Grows the regions numbered `first` and up into unclaimed neighbours by residual, best first.
/// Regions below `first` have already been filled against the same unclaimed pixels, and their
/// tests are deterministic, so they would claim nothing more.
pub(super) fn fill_margins(
    g: &DepthGrid,
    region: &mut [u32],
    models: &[Model],
    tau: Tolerance,
    first: u32,
) {
    let (w, h, lat) = (g.width(), g.height(), g.lattice());
    let mut heap = BinaryHeap::new();
    // The region that last offered each pixel: the same offer again would be the same entry.
    let mut offered = vec![0u32; w * h];
    let mut push = |heap: &mut BinaryHeap<(std::cmp::Reverse<u64>, usize, u32)>,
                    region: &[u32],
                    k: usize| {
        let r = region[k];
        for q in lat.neighbours4(k) {
            if region[q] != 0 || offered[q] == r || !g.valid(q) {
                continue;
            }
            offered[q] = r;
            let p = g.point(q);
            let (res, n) = models[r as usize].depth_residual_and_normal(&p, &g.ray(&p));
            let res = res.abs();
            // Where the pixel's own small-scale normal exists and means something (depth
            // noise well under the pixel's footprint: a striper's, not a depth camera's,
            // whose 3 × 3 normals scatter by tens of degrees), it must roughly agree: this
            // stops the fill at sharp creases. Elsewhere the fill's best-first order does.
            let agrees = || {
                if !g.is_pinhole() {
                    // The same test on the depth slopes, without a square root.
                    return local_slopes(g, q).is_none_or(|[a, b]| {
                        let dot = a * n.x + b * n.y - n.z;
                        dot >= 0.0 && dot * dot >= FILL_NORMAL_COS.powi(2) * (1.0 + a * a + b * b)
                    });
                }
                let [fx, fy] = g.footprint(q);
                tau.noise.sigma(p[2]) > RELIABLE_NOISE * fx.min(fy)
                    || local_normal(g, q)
                        .is_none_or(|[a, b, c]| a * n.x + b * n.y + c * n.z >= FILL_NORMAL_COS)
            };
            if res <= tau.at(p[2]) && agrees() {
                heap.push((std::cmp::Reverse(res.to_bits()), q, r));
            }
        }
    };
    // Offers come from region pixels with an unclaimed neighbour: most have none, and this
    // test is cheaper than the offer's.
    let first = first.max(1);
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if region[k] < first {
                continue;
            }
            let open = |q: usize| region[q] == 0 && g.valid(q);
            if (x > 0 && open(k - 1))
                || (x + 1 < w && open(k + 1))
                || (y > 0 && open(k - w))
                || (y + 1 < h && open(k + w))
            {
                push(&mut heap, region, k);
            }
        }
    }
    while let Some((_, q, r)) = heap.pop() {
        if region[q] != 0 {
            continue;
        }
        region[q] = r;
        push(&mut heap, region, q);
    }
}
