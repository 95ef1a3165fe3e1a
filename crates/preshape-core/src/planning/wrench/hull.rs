//! The distance from the origin to the boundary of the convex hull of a few points in wrench
//! space (6-D), by an incremental (beneath–beyond) hull of simplicial facets.
//!
//! Contact wrenches are far from general position: a contact's cone edges lie on one 2-D
//! ellipse, so every facet through three of them holds the other five, and a hull that decides
//! "beyond or not" within a rounding tolerance then builds facets through points that are
//! coplanar to within it, whose planes are noise. As qhull's `QJ` does, the points are first
//! moved by a deterministic joggle (`JOGGLE` of their spread) far above that tolerance: every
//! point is then clearly beyond a facet or clearly not. The depth is then made exact again on
//! the unjoggled points: the plane through the unjoggled vertices of each of the nearest facets.

/// Wrench space: three force and three (scaled) torque components.
pub const D: usize = 6;
/// A point in wrench space.
pub type W = [f64; D];

/// The joggles tried in turn, relative to the points' largest coordinate.
const JOGGLE: [f64; 2] = [1e-4, 3e-4];
/// Points closer than this (relative) to a facet's plane are not beyond it.
const BEYOND: f64 = 1e-10;
/// Passes that add again the points a pass left beyond a facet.
const REPAIRS: usize = 8;

/// A facet: its vertices (indices into the points) and its outward plane `normal · x = offset`.
struct Facet {
    vertices: [usize; D],
    normal: W,
    offset: f64,
}

/// How far the origin lies inside the convex hull of `points`: the least distance from it to a
/// facet, or 0 when it is outside, on the boundary, within the joggle of it, or the hull has no
/// interior (the points span fewer than six dimensions). `None` when no joggle gives a hull
/// whose every facet supports the points (not seen on a grasp's wrenches).
pub fn origin_depth(points: &[W]) -> Option<f64> {
    if points.len() <= D || points.iter().flatten().any(|v| !v.is_finite()) {
        return Some(0.0);
    }
    let scale = points
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    // No interior: the points span fewer than six dimensions.
    if scale == 0.0 || initial_simplex(points, scale).is_none() {
        return Some(0.0);
    }
    JOGGLE.iter().enumerate().find_map(|(attempt, &joggle)| {
        let pts: Vec<W> = points
            .iter()
            .enumerate()
            .map(|(i, p)| joggled(p, i + attempt * points.len(), scale * joggle))
            .collect();
        let facets = hull(&pts, scale)?;
        let depth = exact_depth(points, &facets, scale * joggle);
        Some(if depth > 4.0 * scale * joggle {
            depth
        } else {
            0.0
        })
    })
}

/// The depth on the unjoggled `points` from the joggled hull's `facets`: each facet's normal
/// bounds it from above by the points' support in that direction, and so does the plane
/// through the unjoggled points of a facet's vertices, which is the true facet's plane when
/// they span it. The joggle splits a true facet into simplices whose volumes sum to its own,
/// so one of them spans it.
fn exact_depth(points: &[W], facets: &[Facet], joggle: f64) -> f64 {
    let bounds: Vec<f64> = facets.iter().map(|f| support(points, &f.normal)).collect();
    let least = bounds.iter().copied().fold(f64::INFINITY, f64::min);
    let band = 8.0 * joggle;
    facets
        .iter()
        .zip(&bounds)
        .filter(|(_, b)| **b <= least + band)
        .filter_map(|(f, _)| plane_through(points, &f.vertices, &f.normal))
        .map(|n| support(points, &n))
        .fold(least, f64::min)
}

/// The unit normal of the hyperplane through `points[v]`, on `towards`' side. Where they
/// barely span one it is any direction, whose support still bounds the depth from above.
fn plane_through(points: &[W], v: &[usize; D], towards: &W) -> Option<W> {
    let o = &points[v[0]];
    let mut rows: [W; D - 1] = std::array::from_fn(|r| sub(&points[v[r + 1]], o));
    let n = null_vector(&mut rows)?;
    let len = dot(&n, &n).sqrt() * dot(&n, towards).signum();
    (len.is_finite() && len != 0.0).then(|| n.map(|x| x / len))
}

/// The farthest any of `pts` reaches along `n`.
fn support(pts: &[W], n: &W) -> f64 {
    pts.iter()
        .map(|p| dot(n, p))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Whether every point lies within `tol` of the inner side of every facet.
fn within(facets: &[Facet], pts: &[W], tol: f64) -> bool {
    facets
        .iter()
        .all(|f| pts.iter().all(|p| dot(&f.normal, p) - f.offset <= tol))
}

/// `p` moved by a fixed pseudo-random amount below `size` in each coordinate (the same for the
/// same index, so every call gives the same result).
fn joggled(p: &W, index: usize, size: f64) -> W {
    let mut out = *p;
    let mut s = (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    for v in &mut out {
        // xorshift64*: enough to break ties, not a statistical source.
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        let u = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        *v += size * (2.0 * u - 1.0);
    }
    out
}

/// The hull's facets, oriented away from an interior point, grown from an initial simplex by
/// adding the other points, far ones first; `None` when a facet's normal cannot be found or
/// the hull still cuts through its points.
fn hull(pts: &[W], scale: f64) -> Option<Vec<Facet>> {
    let simplex = &initial_simplex(pts, scale)?;
    let inside = centroid(pts, simplex);
    let mut facets = Vec::with_capacity(64);
    for skip in 0..=D {
        let mut v = [0; D];
        let mut k = 0;
        for (j, &s) in simplex.iter().enumerate() {
            if j != skip {
                v[k] = s;
                k += 1;
            }
        }
        facets.push(facet(pts, v, &inside)?);
    }
    // Far points first: they swallow the rest, which then cost one scan each.
    let mut order: Vec<usize> = (0..pts.len()).filter(|i| !simplex.contains(i)).collect();
    let far = |i: &usize| -dist2(&pts[*i], &inside);
    order.sort_by(|a, b| far(a).total_cmp(&far(b)));
    let tol = BEYOND * scale;
    for &i in &order {
        add_point(pts, i, &inside, tol, &mut facets)?;
    }
    // A point nearly on a facet that it does not see, beside one it does, leaves a slightly
    // concave ridge, and a point that lay just beneath the old facet can be beyond the new
    // one: add such points again until none is.
    for _ in 0..REPAIRS {
        let beyond: Vec<usize> = (0..pts.len())
            .filter(|&i| {
                facets
                    .iter()
                    .any(|f| dot(&f.normal, &pts[i]) - f.offset > tol)
            })
            .collect();
        if beyond.is_empty() {
            return Some(facets);
        }
        for i in beyond {
            add_point(pts, i, &inside, tol, &mut facets)?;
        }
    }
    within(&facets, pts, 10.0 * tol).then_some(facets)
}

/// Adds point `i` to the hull: the facets it sees are replaced by the cone from it to their
/// horizon (the ridges they share with facets it does not see).
fn add_point(pts: &[W], i: usize, inside: &W, tol: f64, facets: &mut Vec<Facet>) -> Option<()> {
    let p = &pts[i];
    let visible: Vec<bool> = facets
        .iter()
        .map(|f| dot(&f.normal, p) - f.offset > tol)
        .collect();
    if !visible.contains(&true) {
        return Some(());
    }
    // A ridge of a simplicial hull lies on two facets: on the horizon when one of them is
    // visible, so it appears once among the visible facets' ridges.
    let mut ridges: Vec<[usize; D - 1]> = Vec::new();
    for (f, _) in facets.iter().zip(&visible).filter(|(_, v)| **v) {
        for skip in 0..D {
            ridges.push(ridge(&f.vertices, skip));
        }
    }
    ridges.sort_unstable();
    let mut kept = Vec::with_capacity(facets.len());
    for (f, v) in facets.drain(..).zip(visible) {
        if !v {
            kept.push(f);
        }
    }
    *facets = kept;
    let mut k = 0;
    while k < ridges.len() {
        let same = ridges[k..].iter().take_while(|r| **r == ridges[k]).count();
        if same == 1 {
            let mut v = [i; D];
            v[..D - 1].copy_from_slice(&ridges[k]);
            facets.push(facet(pts, v, inside)?);
        }
        k += same;
    }
    Some(())
}

/// Facet `v` without its vertex `skip`, sorted (the vertices are kept sorted).
fn ridge(v: &[usize; D], skip: usize) -> [usize; D - 1] {
    let mut r = [0; D - 1];
    let mut k = 0;
    for (j, &x) in v.iter().enumerate() {
        if j != skip {
            r[k] = x;
            k += 1;
        }
    }
    r.sort_unstable();
    r
}

/// The facet through the six points `v`, its normal pointing away from `inside`.
fn facet(pts: &[W], mut v: [usize; D], inside: &W) -> Option<Facet> {
    v.sort_unstable();
    let o = &pts[v[0]];
    let mut rows = [[0.0; D]; D - 1];
    for (r, row) in rows.iter_mut().enumerate() {
        *row = sub(&pts[v[r + 1]], o);
    }
    let mut normal = null_vector(&mut rows)?;
    let len = dot(&normal, &normal).sqrt();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    normal.iter_mut().for_each(|x| *x /= len);
    let mut offset = dot(&normal, o);
    if dot(&normal, inside) > offset {
        normal.iter_mut().for_each(|x| *x = -*x);
        offset = -offset;
    }
    Some(Facet {
        vertices: v,
        normal,
        offset,
    })
}

/// A vector normal to the five `rows`, by Gauss–Jordan elimination with full pivoting: the
/// column left without a pivot is free. `None` when the rows span fewer than five dimensions.
fn null_vector(rows: &mut [[f64; D]; D - 1]) -> Option<W> {
    let mut pivot_col = [0; D - 1];
    let mut used = [false; D];
    for r in 0..D - 1 {
        let (mut br, mut bc, mut bv) = (r, 0, 0.0);
        for (i, row) in rows.iter().enumerate().skip(r) {
            for (c, x) in row.iter().enumerate() {
                if !used[c] && x.abs() > bv {
                    (br, bc, bv) = (i, c, x.abs());
                }
            }
        }
        if bv == 0.0 {
            return None;
        }
        rows.swap(r, br);
        used[bc] = true;
        pivot_col[r] = bc;
        let pivot = rows[r];
        for (i, row) in rows.iter_mut().enumerate() {
            let f = row[bc] / pivot[bc];
            if i != r && f != 0.0 {
                row.iter_mut().zip(&pivot).for_each(|(x, p)| *x -= f * p);
            }
        }
    }
    let free = (0..D).find(|c| !used[*c])?;
    let mut n = [0.0; D];
    n[free] = 1.0;
    for (r, &c) in pivot_col.iter().enumerate() {
        n[c] = -rows[r][free] / rows[r][c];
    }
    Some(n)
}

/// Seven points spanning wrench space, chosen greedily (each the farthest from the affine hull
/// of those before), or `None` when no seventh point stands off the others' hyperplane.
fn initial_simplex(pts: &[W], scale: f64) -> Option<[usize; D + 1]> {
    let first = (0..pts.len())
        .max_by(|a, b| dist2(&pts[*a], &[0.0; D]).total_cmp(&dist2(&pts[*b], &[0.0; D])))?;
    let mut chosen = vec![first];
    // An orthonormal basis of the chosen points' directions from the first.
    let mut basis: Vec<W> = Vec::new();
    while chosen.len() <= D {
        let residual = |i: usize| {
            let mut r = sub(&pts[i], &pts[first]);
            for b in &basis {
                let d = dot(&r, b);
                r.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            r
        };
        let (best, r) = (0..pts.len())
            .filter(|i| !chosen.contains(i))
            .map(|i| (i, residual(i)))
            .max_by(|a, b| dot(&a.1, &a.1).total_cmp(&dot(&b.1, &b.1)))?;
        let len = dot(&r, &r).sqrt();
        if len <= 1e-7 * scale {
            return None;
        }
        basis.push(r.map(|x| x / len));
        chosen.push(best);
    }
    let mut out = [0; D + 1];
    out.copy_from_slice(&chosen);
    Some(out)
}

fn centroid(pts: &[W], idx: &[usize]) -> W {
    let mut c = [0.0; D];
    for &i in idx {
        c.iter_mut().zip(&pts[i]).for_each(|(s, x)| *s += x);
    }
    c.map(|x| x / idx.len() as f64)
}

fn dot(a: &W, b: &W) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: &W, b: &W) -> W {
    let mut r = *a;
    r.iter_mut().zip(b).for_each(|(x, y)| *x -= y);
    r
}

fn dist2(a: &W, b: &W) -> f64 {
    let d = sub(a, b);
    dot(&d, &d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cross-polytope ±e_k: every facet is at distance 1/√6 from the origin.
    #[test]
    fn the_cross_polytope_is_one_over_root_six_deep() {
        let mut pts = Vec::new();
        for k in 0..D {
            for s in [-1.0, 1.0] {
                let mut p = [0.0; D];
                p[k] = s;
                pts.push(p);
            }
        }
        let d = origin_depth(&pts).unwrap();
        assert!((d - 1.0 / 6f64.sqrt()).abs() < 1e-8, "{d}");
    }

    #[test]
    fn the_cube_is_one_deep_and_a_shifted_one_excludes_the_origin() {
        let mut cube = Vec::new();
        for m in 0..(1 << D) {
            cube.push(std::array::from_fn(|k| {
                if m >> k & 1 == 1 {
                    1.0
                } else {
                    -1.0
                }
            }));
        }
        assert!((origin_depth(&cube).unwrap() - 1.0).abs() < 1e-8);
        let shifted: Vec<W> = cube
            .iter()
            .map(|p| {
                let mut q = *p;
                q[2] += 1.5;
                q
            })
            .collect();
        assert_eq!(origin_depth(&shifted), Some(0.0));
    }

    #[test]
    fn points_in_a_hyperplane_have_no_interior() {
        let flat: Vec<W> = (0..20)
            .map(|i| {
                let t = i as f64;
                [
                    t.sin(),
                    t.cos(),
                    (2.0 * t).sin(),
                    (3.0 * t).cos(),
                    (5.0 * t).sin(),
                    0.0,
                ]
            })
            .collect();
        assert_eq!(origin_depth(&flat), Some(0.0));
        assert_eq!(origin_depth(&[]), Some(0.0));
        assert_eq!(origin_depth(&[[f64::NAN; D]; 8]), Some(0.0));
    }

    /// Points on ellipses in wrench space, eight to each as a contact's cone edges are: every
    /// facet through three of an ellipse's points holds the other five, which an unjoggled
    /// hull turned into facets that cut through its own points.
    #[test]
    fn points_eight_to_an_ellipse_give_a_hull() {
        let mut s = 12345u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for contacts in [3usize, 4] {
            for _ in 0..20 {
                let mut pts = Vec::new();
                for _ in 0..contacts {
                    let c: W = std::array::from_fn(|_| next());
                    let a: W = std::array::from_fn(|_| next() * 0.5);
                    let b: W = std::array::from_fn(|_| next() * 0.5);
                    for j in 0..8 {
                        let phi = std::f64::consts::TAU * j as f64 / 8.0;
                        pts.push(std::array::from_fn(|k| {
                            c[k] + phi.cos() * a[k] + phi.sin() * b[k]
                        }));
                    }
                }
                assert!(origin_depth(&pts).is_some(), "{contacts} ellipses");
            }
        }
    }
}
