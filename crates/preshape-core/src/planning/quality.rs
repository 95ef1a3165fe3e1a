//! Grasp quality (paper §3): the least friction coefficient for static equilibrium of the contacts
//! in the aperture plane, and a ranking score from it, the distance variance and the deviation of
//! the contact posture from the preshape.

use crate::geometry::{cross2, P2, V2};
use nalgebra::{DMatrix, DVector};

/// A contact in the aperture plane: where, and the unit direction the digit pushes (into the
/// object, i.e. the reversed outward normal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarContact {
    /// The contact point in the aperture plane, m.
    pub point: P2,
    /// The unit direction the digit pushes in (into the object).
    pub push: V2,
}

/// The least Coulomb friction coefficient μ for which forces inside the friction cones of the
/// contacts balance (zero net force and moment, not all zero), or `None` when no μ does.
///
/// Exact, not a search over μ: write each contact force as `c_i·push_i + s_i·tangent_i`; the
/// equilibrium solutions form a k-dimensional cone (k = 2N − 3, so 1 for two contacts and 3 for
/// three). μ(y) = max_i |s_i|/c_i is quasi-convex on it, so at the optimum μ* k of the constraints
/// `±s_i = μ c_i` and `c_i = 0` meet (one more than define a vertex, or the polytope would survive
/// a smaller μ). Each choice of k constraints gives a polynomial of degree ≤ k in μ whose roots are
/// the candidates; the least candidate that is a valid equilibrium is μ*. Handles N = 2 or 3.
pub fn min_friction(contacts: &[PlanarContact]) -> Option<f64> {
    let n = contacts.len();
    if !(2..=3).contains(&n) {
        return None;
    }
    let centre = contacts.iter().fold(V2::zeros(), |s, c| s + c.point.coords) / n as f64;
    let scale = contacts
        .iter()
        .map(|c| (c.point.coords - centre).norm())
        .fold(0.0, f64::max)
        .max(1e-9);
    // Equilibrium matrix: rows fx, fy, moment/scale; columns c_0..c_{n-1}, s_0..s_{n-1}.
    let mut e = DMatrix::<f64>::zeros(3, 2 * n);
    for (i, c) in contacts.iter().enumerate() {
        let p = (c.point.coords - centre) / scale;
        let t = V2::new(-c.push.y, c.push.x);
        for (col, v) in [(i, c.push), (n + i, t)] {
            e[(0, col)] = v.x;
            e[(1, col)] = v.y;
            e[(2, col)] = cross2(&p, &v);
        }
    }
    let null = null_space(&e);
    let k = null.ncols();
    if k == 0 || k > 3 {
        return None;
    }
    if n == 3 && k == 3 {
        return min_friction_3(&null);
    }
    // Rows over y (the null-space coordinates): c_i = b_i·y, s_i = a_i·y.
    let b: Vec<DVector<f64>> = (0..n).map(|i| null.row(i).transpose()).collect();
    let a: Vec<DVector<f64>> = (0..n).map(|i| null.row(n + i).transpose()).collect();
    // Constraint rows as functions of μ: (σ a_i − μ b_i) for σ = ±1, and b_i (c_i = 0).
    let rows: Vec<(DVector<f64>, DVector<f64>)> = (0..n)
        .flat_map(|i| {
            [
                (a[i].clone(), -b[i].clone()),
                (-a[i].clone(), -b[i].clone()),
                (b[i].clone(), DVector::zeros(k)),
            ]
        })
        .collect();
    let eval = |y: &DVector<f64>| -> Option<f64> {
        let mut c: Vec<f64> = b.iter().map(|bi| bi.dot(y)).collect();
        let mut s: Vec<f64> = a.iter().map(|ai| ai.dot(y)).collect();
        let sum: f64 = c.iter().sum();
        if sum.abs() < 1e-12 {
            return None;
        }
        c.iter_mut().for_each(|v| *v /= sum);
        s.iter_mut().for_each(|v| *v /= sum);
        max_ratio(c.iter().copied().zip(s.iter().copied()))
    };
    let mut best: Option<f64> = None;
    let mut consider = |m: Option<f64>| {
        if let Some(m) = m {
            best = Some(best.map_or(m, |b| b.min(m)));
        }
    };
    for combo in combinations(rows.len(), k) {
        let mat = |mu: f64| -> DMatrix<f64> {
            DMatrix::from_fn(k, k, |r, col| {
                let (p, q) = &rows[combo[r]];
                p[col] + mu * q[col]
            })
        };
        for mu in polynomial_roots(|mu| mat(mu).determinant(), k) {
            if mu < -1e-12 {
                continue;
            }
            if let Some(y) = kernel_vector(&mat(mu.max(0.0))) {
                consider(eval(&y));
            }
        }
    }
    best
}

/// The same enumeration for three contacts, on fixed-size 3 × 3 matrices (no allocation in the
/// loop over the 84 constraint triples).
fn min_friction_3(null: &DMatrix<f64>) -> Option<f64> {
    use nalgebra::{Matrix3, Vector3};
    let row = |r: usize| Vector3::new(null[(r, 0)], null[(r, 1)], null[(r, 2)]);
    let b = [row(0), row(1), row(2)];
    let a = [row(3), row(4), row(5)];
    // Constraint rows p + μ q: ±s_i − μ c_i = 0, and c_i = 0.
    let mut rows = [(Vector3::zeros(), Vector3::zeros()); 9];
    for i in 0..3 {
        rows[3 * i] = (a[i], -b[i]);
        rows[3 * i + 1] = (-a[i], -b[i]);
        rows[3 * i + 2] = (b[i], Vector3::zeros());
    }
    let eval = |y: &Vector3<f64>| -> Option<f64> {
        let c = [b[0].dot(y), b[1].dot(y), b[2].dot(y)];
        let sum = c[0] + c[1] + c[2];
        if sum.abs() < 1e-12 {
            return None;
        }
        max_ratio((0..3).map(|i| (c[i] / sum, a[i].dot(y) / sum)))
    };
    let mut best: Option<f64> = None;
    for i in 0..9 {
        for j in i + 1..9 {
            for l in j + 1..9 {
                let m = |mu: f64| {
                    Matrix3::from_rows(&[
                        (rows[i].0 + rows[i].1 * mu).transpose(),
                        (rows[j].0 + rows[j].1 * mu).transpose(),
                        (rows[l].0 + rows[l].1 * mu).transpose(),
                    ])
                };
                for mu in polynomial_roots(|mu| m(mu).determinant(), 3) {
                    if mu < -1e-12 {
                        continue;
                    }
                    let mm = m(mu.max(0.0));
                    let y = [(0, 1), (0, 2), (1, 2)]
                        .iter()
                        .map(|&(p, q)| mm.row(p).transpose().cross(&mm.row(q).transpose()))
                        .max_by(|u, v| u.norm().total_cmp(&v.norm()))
                        .filter(|y| y.norm() > 1e-12);
                    if let Some(v) = y.and_then(|y| eval(&y)) {
                        best = Some(best.map_or(v, |b: f64| b.min(v)));
                    }
                }
            }
        }
    }
    best
}

/// μ of a normalised equilibrium (Σc = 1): max |s_i|/c_i, or `None` when a contact would pull
/// (c_i < 0) or carry a tangential force with no normal one.
fn max_ratio(forces: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let mut mu: f64 = 0.0;
    for (ci, si) in forces {
        if ci < -1e-9 {
            return None;
        }
        if ci <= 1e-12 {
            if si.abs() > 1e-9 {
                return None;
            }
        } else {
            mu = mu.max(si.abs() / ci);
        }
    }
    Some(mu)
}

/// Orthonormal basis of the null space of `e` (columns).
fn null_space(e: &DMatrix<f64>) -> DMatrix<f64> {
    let ete = e.transpose() * e;
    let eig = nalgebra::SymmetricEigen::new(ete);
    let max = eig
        .eigenvalues
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .max(1e-300);
    let cols: Vec<DVector<f64>> = (0..eig.eigenvalues.len())
        .filter(|&i| eig.eigenvalues[i] < 1e-10 * max)
        .map(|i| eig.eigenvectors.column(i).into_owned())
        .collect();
    if cols.is_empty() {
        return DMatrix::zeros(e.ncols(), 0);
    }
    DMatrix::from_columns(&cols)
}

/// A non-zero vector with `m·y = 0` for a k×k matrix of rank k − 1 (k ≤ 3).
fn kernel_vector(m: &DMatrix<f64>) -> Option<DVector<f64>> {
    let k = m.nrows();
    match k {
        1 => Some(DVector::from_element(1, 1.0)),
        2 => {
            let r = if m.row(0).norm() >= m.row(1).norm() {
                0
            } else {
                1
            };
            let (x, y) = (m[(r, 0)], m[(r, 1)]);
            (x.hypot(y) > 1e-12).then(|| DVector::from_vec(vec![-y, x]))
        }
        3 => {
            let row = |i: usize| nalgebra::Vector3::new(m[(i, 0)], m[(i, 1)], m[(i, 2)]);
            let best = [(0, 1), (0, 2), (1, 2)]
                .iter()
                .map(|&(i, j)| row(i).cross(&row(j)))
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
            (best.norm() > 1e-12).then(|| DVector::from_vec(vec![best.x, best.y, best.z]))
        }
        _ => None,
    }
}

/// Real roots of a polynomial of degree ≤ `deg` (≤ 3) given as a function, via exact
/// interpolation at deg + 1 points. An identically zero polynomial has no isolated roots.
fn polynomial_roots(f: impl Fn(f64) -> f64, deg: usize) -> Vec<f64> {
    // Coefficients c0 + c1 x + c2 x² + c3 x³ from values at 0, ±1, 2 (exact for degree ≤ 3;
    // a lower degree simply gives zero leading coefficients).
    let _ = deg;
    let (f0, f1, fm, f2) = (f(0.0), f(1.0), f(-1.0), f(2.0));
    let c2 = 0.5 * (f1 + fm) - f0;
    let c3 = (f2 - 2.0 * f1 + f0 - 2.0 * c2) / 6.0;
    let c1 = 0.5 * (f1 - fm) - c3;
    let mut c = [f0, c1, c2, c3];
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale < 1e-14 {
        return vec![];
    }
    c.iter_mut().for_each(|v| {
        *v /= scale;
        if v.abs() < 1e-12 {
            *v = 0.0;
        }
    });
    roots::find_roots_cubic(c[3], c[2], c[1], c[0])
        .as_ref()
        .to_vec()
}

/// All k-element index combinations of 0..n in lexicographic order.
fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::with_capacity(k);
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    rec(0, n, k, &mut cur, &mut out);
    out
}

/// Reference scales of the ranking score: each term is its quantity over its scale.
pub const MU_SCALE: f64 = 0.5;
/// σ of the projected distances that weighs as much as μ = `MU_SCALE`, m.
pub const SPREAD_SCALE: f64 = 0.005;
/// RMS closure angle that weighs as much, rad.
pub const DEVIATION_SCALE: f64 = 0.5;

/// Ranking score in (0, 1], 1 for a frictionless, perfectly even grasp that closes from the
/// preshape without moving: 1 / (1 + μ/0.5 + σ/5 mm + deviation/0.5 rad), σ the standard deviation
/// of the projected distances and deviation the RMS closure angle of the digits.
pub fn score(mu: f64, distance_variance: f64, deviation: f64) -> f64 {
    1.0 / (1.0
        + mu / MU_SCALE
        + distance_variance.max(0.0).sqrt() / SPREAD_SCALE
        + deviation / DEVIATION_SCALE)
}
