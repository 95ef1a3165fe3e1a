//! Local surface derivatives on the range grid, mean and Gaussian curvature, and the eight HK
//! surface types (Besl & Jain).
//!
//! Derivatives come from a least-squares quadratic fit in a w × w window. On a full tensor grid
//! the discrete orthogonal polynomials {1, t, t² − mean} make every coefficient a separable
//! convolution (Savitzky–Golay), so five derivative images cost three row passes and five column
//! passes. A window with any missing pixel gives no derivative.

use super::grid::{DepthGrid, Projection};
use nalgebra::Vector3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfaceType {
    Peak,
    Pit,
    Ridge,
    Valley,
    Flat,
    Minimal,
    SaddleRidge,
    SaddleValley,
}

/// The least-squares quadratic of one complete window: depth z(x, y)'s derivatives at the
/// window's centre (sensor frame, z away from the sensor) and the fit's RMS residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFit {
    pub zx: f64,
    pub zy: f64,
    pub zxx: f64,
    pub zxy: f64,
    pub zyy: f64,
    /// Mean square residual per degree of freedom, m² (large where the window spans a crease
    /// or a step).
    pub mean_square: f64,
}

impl LocalFit {
    /// Mean and Gaussian curvature in Besl & Jain's convention (height h = −z towards the
    /// viewer, so a surface bulging towards the sensor has H < 0).
    pub fn hk(&self) -> (f64, f64) {
        let (hx, hy, hxx, hxy, hyy) = (-self.zx, -self.zy, -self.zxx, -self.zxy, -self.zyy);
        let inv_g = 1.0 / (1.0 + hx * hx + hy * hy);
        let kk = (hxx * hyy - hxy * hxy) * inv_g * inv_g;
        let hh = ((1.0 + hx * hx) * hyy - 2.0 * hx * hy * hxy + (1.0 + hy * hy) * hxx)
            * (0.5 * inv_g * inv_g.sqrt());
        (hh, kk)
    }

    /// The surface normal (unit, towards the sensor) and H, K at pixel coordinates (`a`, `b`)
    /// with measured depth `z`, for a fit over a grid seen through `projection`. Orthographic:
    /// the graph z(x, y) of [`LocalFit::hk`]. Pinhole: the fit is z(s, t) over normalised image
    /// coordinates, the surface r(s, t) = z (s, t, 1), and H, K come from its first and second
    /// fundamental forms, so they are metric, whatever the depth and the pixel's ray.
    pub fn geometry(&self, projection: Projection, a: f64, b: f64, z: f64) -> ([f64; 3], f64, f64) {
        if let Projection::Orthographic { .. } = projection {
            let (hh, kk) = self.hk();
            let n = slope_normal(self.zx, self.zy).unwrap_or([f64::NAN; 3]);
            return (n, hh, kk);
        }
        let (s, t) = (a, b);
        let (zs, zt) = (self.zx, self.zy);
        let rs = Vector3::new(zs * s + z, zs * t, zs);
        let rt = Vector3::new(zt * s, zt * t + z, zt);
        let rss = Vector3::new(self.zxx * s + 2.0 * zs, self.zxx * t, self.zxx);
        let rst = Vector3::new(self.zxy * s + zt, self.zxy * t + zs, self.zxy);
        let rtt = Vector3::new(self.zyy * s, self.zyy * t + 2.0 * zt, self.zyy);
        let cross = rs.cross(&rt);
        let len = cross.norm();
        // Towards the sensor: against the ray (s, t, 1).
        let n = if cross.dot(&Vector3::new(s, t, 1.0)) > 0.0 {
            -cross / len
        } else {
            cross / len
        };
        let (e, f, g) = (rs.dot(&rs), rs.dot(&rt), rt.dot(&rt));
        let (l, m, nn) = (rss.dot(&n), rst.dot(&n), rtt.dot(&n));
        let det = e * g - f * f;
        let kk = (l * nn - m * m) / det;
        let hh = (e * nn - 2.0 * f * m + g * l) / (2.0 * det);
        ([n.x, n.y, n.z], hh, kk)
    }
}

/// Per-pixel first and second derivatives of depth z(x, y) (sensor frame, z away from the
/// sensor); NaN where the window is incomplete. Segmentation keeps only the slopes and the HK
/// type of each window's fit; the full images are for the tests, which check them exactly.
#[cfg(test)]
#[derive(Debug, Clone)]
pub struct Derivatives {
    /// ∂z/∂x and ∂z/∂y (∂z/∂s, ∂z/∂t for a pinhole).
    pub zx: Vec<f64>,
    pub zy: Vec<f64>,
    pub zxx: Vec<f64>,
    pub zxy: Vec<f64>,
    pub zyy: Vec<f64>,
    /// RMS residual of each window's quadratic fit (large where the window spans a crease).
    pub fit_rms: Vec<f64>,
}

/// Each pixel's surface normal from its local fit, unit, towards the sensor: all that region
/// growing needs of the local fits. NaN where there is none.
#[derive(Debug, Clone)]
pub struct Normals {
    n: Vec<[f64; 3]>,
}

impl Normals {
    /// None anywhere, for `len` pixels.
    pub fn none(len: usize) -> Normals {
        Normals {
            n: vec![[f64::NAN; 3]; len],
        }
    }

    pub fn set(&mut self, k: usize, n: [f64; 3]) {
        self.n[k] = n;
    }

    pub fn is_valid(&self, k: usize) -> bool {
        self.n[k][0].is_finite()
    }

    /// The normal, NaN where there is none (every test against it then fails).
    #[inline(always)]
    pub fn raw(&self, k: usize) -> [f64; 3] {
        self.n[k]
    }

    pub fn normal(&self, k: usize) -> Option<[f64; 3]> {
        self.is_valid(k).then_some(self.n[k])
    }
}

/// Each pixel's normal for its patch: its own grid's, or (a decimated view refined to pixels)
/// the normal of the block it took, named by index, so that refining does not copy a normal
/// into each of a camera's 300 k pixels.
pub enum PixelNormals {
    /// The pixels' own.
    Own(Normals),
    /// The blocks' normals, and each pixel's block ([`NO_BLOCK`]: none).
    Blocks {
        /// The coarse grid's normals.
        blocks: Normals,
        /// Each pixel's block.
        of: Vec<u32>,
    },
}

/// A pixel that took no block's normal.
pub const NO_BLOCK: u32 = u32::MAX;

impl PixelNormals {
    /// The pixel's normal, if it has one.
    pub fn normal(&self, k: usize) -> Option<[f64; 3]> {
        match self {
            PixelNormals::Own(n) => n.normal(k),
            PixelNormals::Blocks { blocks, of } => match of[k] {
                NO_BLOCK => None,
                c => blocks.normal(c as usize),
            },
        }
    }

    /// Whether it has one.
    pub fn is_valid(&self, k: usize) -> bool {
        self.normal(k).is_some()
    }
}

fn slope_normal(a: f64, b: f64) -> Option<[f64; 3]> {
    if !a.is_finite() {
        return None;
    }
    let n = (a * a + b * b + 1.0).sqrt();
    Some([a / n, b / n, -1.0 / n])
}

/// Standard deviation of a second-derivative estimate from depth noise σ, per unit σ, for an
/// odd `window` on a grid of `spacing`.
pub fn second_noise_gain(window: usize, spacing: f64) -> f64 {
    let k = (window / 2) as isize;
    let n = window as f64;
    let t: Vec<f64> = (-k..=k).map(|i| i as f64 * spacing).collect();
    let mean_t2 = t.iter().map(|v| v * v).sum::<f64>() / n;
    let sp2: f64 = t.iter().map(|v| (v * v - mean_t2).powi(2)).sum();
    2.0 / (n * sp2).sqrt()
}

/// Derivatives with an odd window of 3 to 15 pixels (other sizes are refused by the
/// parameters' validation; they fall back to 7), as full images.
#[cfg(test)]
pub fn derivatives(g: &DepthGrid, window: usize) -> Derivatives {
    let len = g.width() * g.height();
    let nan = || vec![f64::NAN; len];
    let (mut zx, mut zy) = (nan(), nan());
    let (mut zxx, mut zxy, mut zyy, mut fit_rms) = (nan(), nan(), nan(), nan());
    local_fits(g, window, |k, f| {
        zx[k] = f.zx;
        zy[k] = f.zy;
        zxx[k] = f.zxx;
        zxy[k] = f.zxy;
        zyy[k] = f.zyy;
        fit_rms[k] = f.mean_square.sqrt();
    });
    Derivatives {
        zx,
        zy,
        zxx,
        zxy,
        zyy,
        fit_rms,
    }
}

/// Calls `visit(k, fit)` for every pixel k whose window is complete, in row-major order: the
/// caller keeps what it needs, so segmentation stores two images rather than six.
pub fn local_fits(g: &DepthGrid, window: usize, visit: impl FnMut(usize, &LocalFit)) {
    match window {
        3 => local_fits_n::<3>(g, visit),
        5 => local_fits_n::<5>(g, visit),
        9 => local_fits_n::<9>(g, visit),
        11 => local_fits_n::<11>(g, visit),
        13 => local_fits_n::<13>(g, visit),
        15 => local_fits_n::<15>(g, visit),
        _ => local_fits_n::<7>(g, visit),
    }
}

/// The window as a const parameter: fixed-size taps let the compiler unroll the inner loops.
// x indexes N ring rows at once: an index loop says that most plainly.
#[allow(clippy::needless_range_loop)]
fn local_fits_n<const N: usize>(g: &DepthGrid, mut visit: impl FnMut(usize, &LocalFit)) {
    let (w, h) = (g.width(), g.height());
    let basis = Basis::<N>::new(g.steps());
    // Windows with a missing pixel give nothing: the valid pixels in each column of the last N
    // rows, summed over N columns, must number N².
    let mut col_valid = vec![0u32; w];
    let mut full = vec![false; w];
    // Depth about a reference, so that Σ z² keeps its precision; missing pixels read 0 (windows
    // through them are never used).
    let zref = g
        .depth()
        .iter()
        .copied()
        .find(|v| v.is_finite())
        .unwrap_or(0.0);
    let ku = N / 2;
    // Row passes (Σ z, Σ t z, Σ P2(t) z, Σ z² over the horizontal window) go into a ring of the
    // last N rows, and each output row's column pass reads them from there: the working set
    // stays in cache instead of four full-size images.
    let mut ring = vec![[0.0f64; 4]; N * w];
    let mut zc = vec![0.0; w];
    for yy in 0..h {
        for (c, v) in zc.iter_mut().zip(&g.depth()[yy * w..(yy + 1) * w]) {
            *c = if v.is_finite() { v - zref } else { 0.0 };
        }
        for (x, count) in col_valid.iter_mut().enumerate() {
            *count += g.depth()[yy * w + x].is_finite() as u32;
            if yy >= N {
                *count -= g.depth()[(yy - N) * w + x].is_finite() as u32;
            }
        }
        let slot = (yy % N) * w;
        basis.row_pass(&zc, &mut ring[slot..slot + w]);
        // Output row y needs rows y − k ..= y + k, all in the ring once yy = y + k.
        if yy < 2 * ku {
            continue;
        }
        let y = yy - ku;
        let rows: [&[[f64; 4]]; N] = std::array::from_fn(|j| {
            let r = ((y + j - ku) % N) * w;
            &ring[r..r + w]
        });
        let mut in_window: u32 = col_valid.iter().take(N.min(w)).sum();
        for x in ku..w.saturating_sub(ku) {
            if x > ku {
                in_window += col_valid[x + ku];
                in_window -= col_valid[x - ku - 1];
            }
            full[x] = in_window == (N * N) as u32;
        }
        for x in ku..w.saturating_sub(ku) {
            if full[x] {
                visit(y * w + x, &basis.column_pass(&rows, x));
            }
        }
    }
}

/// An N × N window's orthogonal polynomial basis: taps t along rows (x, columns) and along
/// columns (y, rows), P2(t) = t² − mean(t²), and the projections' normalisations as factors
/// (a division per pixel and coefficient would cost more than the sums). A pinhole's steps
/// differ when fx ≠ fy.
struct Basis<const N: usize> {
    t: [f64; N],
    p2: [f64; N],
    ty: [f64; N],
    p2y: [f64; N],
    inv_n2: f64,
    inv_nst2: f64,
    inv_nsp2: f64,
    inv_nst2y: f64,
    inv_nsp2y: f64,
    inv_st2st2: f64,
    inv_dof: f64,
}

impl<const N: usize> Basis<N> {
    fn new([dx, dy]: [f64; 2]) -> Self {
        let k = (N / 2) as isize;
        let n = N as f64;
        let taps = |d: f64| {
            let t: [f64; N] = std::array::from_fn(|i| (i as isize - k) as f64 * d);
            let st2: f64 = t.iter().map(|v| v * v).sum();
            let mean_t2 = st2 / n;
            let p2: [f64; N] = t.map(|v| v * v - mean_t2);
            let sp2: f64 = p2.iter().map(|v| v * v).sum();
            (t, p2, st2, sp2)
        };
        let (t, p2, st2, sp2) = taps(dx);
        let (ty, p2y, st2y, sp2y) = taps(dy);
        Basis {
            t,
            p2,
            ty,
            p2y,
            inv_n2: 1.0 / (n * n),
            inv_nst2: 1.0 / (n * st2),
            inv_nsp2: 1.0 / (n * sp2),
            inv_nst2y: 1.0 / (n * st2y),
            inv_nsp2y: 1.0 / (n * sp2y),
            inv_st2st2: 1.0 / (st2 * st2y),
            inv_dof: 1.0 / (n * n - 6.0),
        }
    }

    /// One row's horizontal sums at each window centre: Σ z, Σ t z, Σ P2(t) z, Σ z². The taps
    /// are indexed with the window: one loop over both keeps the sums in registers.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn row_pass(&self, zc: &[f64], ring_row: &mut [[f64; 4]]) {
        let ku = N / 2;
        for (x0, win) in zc.windows(N).enumerate() {
            let win: &[f64; N] = win.try_into().expect("N taps");
            let (mut a, mut b, mut c, mut e) = (0.0, 0.0, 0.0, 0.0);
            for j in 0..N {
                let v = win[j];
                a += v;
                b += self.t[j] * v;
                c += self.p2[j] * v;
                e += v * v;
            }
            ring_row[x0 + ku] = [a, b, c, e];
        }
    }

    /// The fit at column x of the window whose rows' sums are `rows`.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn column_pass(&self, rows: &[&[[f64; 4]]; N], x: usize) -> LocalFit {
        let (mut s1, mut sy0, mut s2, mut sp0, mut sy1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut s0, mut szz) = (0.0, 0.0);
        for j in 0..N {
            let [q0, q1, q2, q3] = rows[j][x];
            s1 += q1;
            sy0 += self.ty[j] * q0;
            s2 += q2;
            sp0 += self.p2y[j] * q0;
            sy1 += self.ty[j] * q1;
            s0 += q0;
            szz += q3;
        }
        // Residual sum of squares: Σz² less the energy in the six orthogonal basis functions.
        let explained = s0 * s0 * self.inv_n2
            + s1 * s1 * self.inv_nst2
            + sy0 * sy0 * self.inv_nst2y
            + s2 * s2 * self.inv_nsp2
            + sp0 * sp0 * self.inv_nsp2y
            + sy1 * sy1 * self.inv_st2st2;
        LocalFit {
            zx: s1 * self.inv_nst2,
            zy: sy0 * self.inv_nst2y,
            zxx: 2.0 * s2 * self.inv_nsp2,
            zyy: 2.0 * sp0 * self.inv_nsp2y,
            zxy: sy1 * self.inv_st2st2,
            mean_square: (szz - explained).max(0.0) * self.inv_dof,
        }
    }
}

/// Mean and Gaussian curvature at pixel k (see [`LocalFit::hk`]); None without derivatives.
#[cfg(test)]
pub fn hk(d: &Derivatives, k: usize) -> Option<(f64, f64)> {
    if !d.zx[k].is_finite() {
        return None;
    }
    let f = LocalFit {
        zx: d.zx[k],
        zy: d.zy[k],
        zxx: d.zxx[k],
        zxy: d.zxy[k],
        zyy: d.zyy[k],
        mean_square: d.fit_rms[k] * d.fit_rms[k],
    };
    Some(f.hk())
}

/// The HK surface type with zero thresholds `eps_h` for H and `eps_k` for K.
pub fn classify(h: f64, k: f64, eps_h: f64, eps_k: f64) -> SurfaceType {
    use SurfaceType::*;
    let hs = if h < -eps_h {
        -1
    } else if h > eps_h {
        1
    } else {
        0
    };
    if k > eps_k {
        if hs <= 0 {
            Peak
        } else {
            Pit
        }
    } else if k < -eps_k {
        match hs {
            -1 => SaddleRidge,
            1 => SaddleValley,
            _ => Minimal,
        }
    } else {
        match hs {
            -1 => Ridge,
            1 => Valley,
            _ => Flat,
        }
    }
}

/// The smallest depth noise σ any model gives, m.
const MIN_SIGMA: f64 = 1e-5;

/// Depth noise σ as a function of depth, estimated per view. A striper's (and a projected
/// cloud's) is one σ: its range noise does not grow over a 0.2 m depth range. A depth camera's
/// grows as z²: stereo and structured light measure disparity, and σ_z = z² σ_d / (f b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// σ (constant), or c in σ = c z² (m⁻¹).
    scale: f64,
    quadratic: bool,
}

impl Noise {
    /// One σ at every depth.
    pub fn constant(sigma: f64) -> Noise {
        Noise {
            scale: sigma.max(MIN_SIGMA),
            quadratic: false,
        }
    }

    /// σ = c z².
    pub fn quadratic(c: f64) -> Noise {
        Noise {
            scale: c,
            quadratic: true,
        }
    }

    /// σ at depth z, m.
    #[inline(always)]
    pub fn sigma(&self, z: f64) -> f64 {
        if self.quadratic {
            (self.scale * z * z).max(MIN_SIGMA)
        } else {
            self.scale
        }
    }
}

/// Depth noise from second differences along rows and columns, where all three depths exist
/// (trimmed of the largest 10%, which straddle edges): one σ on an orthographic grid, σ = c z²
/// for a pinhole's, c from the differences scaled by 1/z².
pub fn estimate_noise(g: &DepthGrid) -> Noise {
    let pinhole = g.is_pinhole();
    // A second difference of z over z² is c's; along a pinhole's rows a plane's z is not linear,
    // but its second difference is microns at a metre.
    let scaled = |d2: f64, z: f64| if pinhole { d2 / (z * z * z * z) } else { d2 };
    let (w, h) = (g.width(), g.height());
    // Every second row and column is plenty for one number; on a camera's 300 k pixels, rows
    // and columns far enough apart for some 40 k differences (a trimmed mean of that many is
    // within 1% of σ).
    let every = if w * h > 1 << 17 {
        (w * h / 20_000).max(4)
    } else {
        2
    };
    let mut r2: Vec<f64> = Vec::with_capacity(w * h / every);
    for y in (0..h).step_by(every) {
        for x in 1..w.saturating_sub(1) {
            let k = y * w + x;
            let (a, b, c) = (g.depth()[k - 1], g.depth()[k], g.depth()[k + 1]);
            if a.is_finite() && b.is_finite() && c.is_finite() {
                r2.push(scaled((a - 2.0 * b + c).powi(2), b));
            }
        }
    }
    for y in 1..h.saturating_sub(1) {
        for x in (0..w).step_by(every) {
            let k = y * w + x;
            let (a, b, c) = (g.depth()[k - w], g.depth()[k], g.depth()[k + w]);
            if a.is_finite() && b.is_finite() && c.is_finite() {
                r2.push(scaled((a - 2.0 * b + c).powi(2), b));
            }
        }
    }
    if r2.is_empty() {
        return if pinhole {
            Noise::quadratic(4e-4)
        } else {
            Noise::constant(1e-4)
        };
    }
    let keep = (r2.len() * 9 / 10).max(1);
    r2.select_nth_unstable_by(keep - 1, f64::total_cmp);
    let mean = r2[..keep].iter().sum::<f64>() / keep as f64;
    // Var(z[i−1] − 2 z[i] + z[i+1]) = 6σ² for independent noise; the trim removes ~0.15 of it.
    let scale = (mean / 6.0 * 1.2).sqrt();
    if pinhole {
        Noise::quadratic(scale)
    } else {
        Noise::constant(scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(f: impl Fn(f64, f64) -> f64) -> DepthGrid {
        let (w, h, s) = (31, 31, 0.001);
        let depth = (0..w * h)
            .map(|i| f((i % w) as f64 * s - 0.015, (i / w) as f64 * s - 0.015))
            .collect();
        DepthGrid::new(w, h, s, -0.015, -0.015, depth)
    }

    #[test]
    fn quadratic_surfaces_give_exact_derivatives() {
        // z = 0.3 + 0.2x − 0.1y + 4x² + 3xy − 2y²: exact for a quadratic fit.
        let g = grid(|x, y| 0.3 + 0.2 * x - 0.1 * y + 4.0 * x * x + 3.0 * x * y - 2.0 * y * y);
        let d = derivatives(&g, 7);
        let c = 15 * 31 + 15; // the origin
        assert!((d.zx[c] - 0.2).abs() < 1e-9 && (d.zy[c] + 0.1).abs() < 1e-9);
        assert!(
            (d.zxx[c] - 8.0).abs() < 1e-6
                && (d.zyy[c] + 4.0).abs() < 1e-6
                && (d.zxy[c] - 3.0).abs() < 1e-6
        );
        assert!(
            d.fit_rms[c] < 1e-9,
            "a quadratic fits exactly: {}",
            d.fit_rms[c]
        );
        // A crease z = 0.3 + 0.5|x| does not: RMS of the best quadratic over the 7 × 7 window.
        let crease = derivatives(&grid(|x, _| 0.3 + 0.5 * x.abs()), 7);
        assert!(crease.fit_rms[c] > 1e-4, "{}", crease.fit_rms[c]);
    }

    #[test]
    fn a_cylinder_seen_from_outside_is_a_ridge_with_h_of_half_its_curvature() {
        // A horizontal cylinder of radius 30 mm bulging towards the sensor: z = 0.3 − sqrt(r² − x²).
        let r = 0.03;
        let g = grid(|x, _| 0.3 - (r * r - x * x).sqrt());
        let d = derivatives(&g, 7);
        let c = 15 * 31 + 15;
        let (h, k) = hk(&d, c).unwrap();
        assert!(
            (h + 1.0 / (2.0 * r)).abs() < 0.2,
            "H = {h}, want −{}",
            1.0 / (2.0 * r)
        );
        assert!(k.abs() < 1.0);
        assert_eq!(classify(h, k, 2.0, 50.0), SurfaceType::Ridge);
        assert_eq!(classify(0.1, 0.0, 2.0, 50.0), SurfaceType::Flat);
        assert_eq!(classify(-20.0, 400.0, 2.0, 50.0), SurfaceType::Peak);
    }

    /// A pinhole grid of `w` × `h` pixels (f = 600 px, centred) with depth z(s, t).
    fn pinhole(w: usize, h: usize, z: impl Fn(f64, f64) -> f64) -> DepthGrid {
        let (f, cx, cy) = (600.0, (w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
        let depth = (0..w * h)
            .map(|k| z(((k % w) as f64 - cx) / f, ((k / w) as f64 - cy) / f))
            .collect();
        let p = Projection::Pinhole {
            fx: f,
            fy: f,
            cx,
            cy,
        };
        DepthGrid::with_projection(w, h, p, depth)
    }

    /// The fit's normal, H and K at pixel (x, y) of a pinhole grid.
    fn pinhole_geometry(g: &DepthGrid, x: usize, y: usize) -> ([f64; 3], f64, f64) {
        let k = y * g.width() + x;
        let mut out = None;
        local_fits(g, 7, |q, f| {
            if q == k {
                let (a, b) = g.coords(x as f64, y as f64);
                out = Some(f.geometry(g.projection(), a, b, g.depth()[k]));
            }
        });
        out.unwrap()
    }

    #[test]
    fn a_pinhole_sees_a_tilted_plane_flat_and_a_sphere_with_its_curvature() {
        // The plane n · p = d with n = (0.3, −0.5, −0.81) (towards the camera), d = −0.4: along
        // the ray (s, t, 1), z = d / (n · (s, t, 1)). Off-centre pixels, where the ray is 20°
        // off the axis.
        let n = Vector3::new(0.3, -0.5, -0.81).normalize();
        let d = -0.4;
        let g = pinhole(301, 201, |s, t| d / n.dot(&Vector3::new(s, t, 1.0)));
        for (x, y) in [(150, 100), (40, 30), (260, 170)] {
            let (m, hh, kk) = pinhole_geometry(&g, x, y);
            let err = Vector3::from(m).angle(&n).to_degrees();
            assert!(err < 0.01, "normal off by {err}° at ({x}, {y})");
            assert!(hh.abs() < 0.05 && kk.abs() < 0.05, "H {hh} K {kk}");
        }
        // A sphere of radius 40 mm, centre 0.45 m along a ray 10° off the axis: its front
        // (towards the camera) has H = −1/r (convex towards the sensor) and K = 1/r².
        let (r, c) = (0.04, Vector3::new(0.08, 0.0, 0.45));
        let g = pinhole(301, 201, |s, t| {
            // The nearer root of |z (s, t, 1) − c| = r.
            let v = Vector3::new(s, t, 1.0);
            let (a, b, cc) = (v.dot(&v), -2.0 * v.dot(&c), c.dot(&c) - r * r);
            let disc = b * b - 4.0 * a * cc;
            if disc < 0.0 {
                f64::NAN
            } else {
                (-b - disc.sqrt()) / (2.0 * a)
            }
        });
        // The pixel of the sphere's point nearest the camera.
        let near = c - c.normalize() * r;
        let (x, y) = (
            (600.0 * near.x / near.z + 150.0).round() as usize,
            (600.0 * near.y / near.z + 100.0).round() as usize,
        );
        let (m, hh, kk) = pinhole_geometry(&g, x, y);
        let p = Vector3::new((x as f64 - 150.0) / 600.0, (y as f64 - 100.0) / 600.0, 1.0)
            * g.depth()[y * 301 + x];
        let outward = (p - c).normalize();
        assert!(Vector3::from(m).angle(&outward).to_degrees() < 0.5);
        assert!(
            (hh + 1.0 / r).abs() < 0.02 / r,
            "H = {hh}, want {}",
            -1.0 / r
        );
        assert!(
            (kk - 1.0 / (r * r)).abs() < 0.04 / (r * r),
            "K = {kk}, want {}",
            1.0 / (r * r)
        );
    }
}
