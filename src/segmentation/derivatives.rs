//! Local surface derivatives on the range grid, mean and Gaussian curvature, and the eight HK
//! surface types (Besl & Jain).
//!
//! Derivatives come from a least-squares quadratic fit in a w × w window. On a full tensor grid
//! the discrete orthogonal polynomials {1, t, t² − mean} make every coefficient a separable
//! convolution (Savitzky–Golay), so five derivative images cost three row passes and five column
//! passes. A window with any missing pixel gives no derivative.

use super::grid::DepthGrid;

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

/// Per-pixel first and second derivatives of depth z(x, y) (sensor frame, z away from the
/// sensor); NaN where the window is incomplete.
#[derive(Debug, Clone)]
pub struct Derivatives {
    pub zx: Vec<f64>,
    pub zy: Vec<f64>,
    pub zxx: Vec<f64>,
    pub zxy: Vec<f64>,
    pub zyy: Vec<f64>,
    /// RMS residual of each window's quadratic fit (large where the window spans a crease).
    pub fit_rms: Vec<f64>,
    /// Standard deviation of a second-derivative estimate from depth noise σ, per unit σ.
    pub second_noise_gain: f64,
}

impl Derivatives {
    pub fn is_valid(&self, k: usize) -> bool {
        self.zx[k].is_finite()
    }

    /// Unit normal towards the sensor (negative z), from the first derivatives.
    pub fn normal(&self, k: usize) -> Option<[f64; 3]> {
        let (a, b) = (self.zx[k], self.zy[k]);
        if !a.is_finite() {
            return None;
        }
        let n = (a * a + b * b + 1.0).sqrt();
        Some([a / n, b / n, -1.0 / n])
    }
}

/// Derivatives with an odd window of 3 to 15 pixels (other sizes are refused by the
/// parameters' validation; they fall back to 7).
pub fn derivatives(g: &DepthGrid, window: usize) -> Derivatives {
    match window {
        3 => derivatives_n::<3>(g),
        5 => derivatives_n::<5>(g),
        9 => derivatives_n::<9>(g),
        11 => derivatives_n::<11>(g),
        13 => derivatives_n::<13>(g),
        15 => derivatives_n::<15>(g),
        _ => derivatives_n::<7>(g),
    }
}

/// The window as a const parameter: fixed-size taps let the compiler unroll the inner loops.
// x indexes N ring rows and six output rows at once: an index loop says that most plainly.
#[allow(clippy::needless_range_loop)]
fn derivatives_n<const N: usize>(g: &DepthGrid) -> Derivatives {
    let (w, h) = (g.width, g.height);
    let k = (N / 2) as isize;
    let n = N as f64;
    let dx = g.spacing;
    let t: [f64; N] = std::array::from_fn(|i| (i as isize - k) as f64 * dx);
    let st2: f64 = t.iter().map(|v| v * v).sum();
    let mean_t2 = st2 / n;
    let p2: [f64; N] = t.map(|v| v * v - mean_t2);
    let sp2: f64 = p2.iter().map(|v| v * v).sum();

    // Windows with a missing pixel: a summed-area table of invalid pixels.
    let invalid = g.invalid_sat();
    let full = |x: usize, y: usize| -> bool {
        let (xi, yi) = (x as isize, y as isize);
        if xi < k || yi < k || xi + k >= w as isize || yi + k >= h as isize {
            return false;
        }
        invalid.sum(xi - k, yi - k, xi + k, yi + k) == 0
    };
    // Depth about a reference, so that Σ z² keeps its precision; missing pixels read 0 (windows
    // through them are never used).
    let zref = g
        .depth
        .iter()
        .copied()
        .find(|v| v.is_finite())
        .unwrap_or(0.0);
    let ku = k as usize;
    let nan = || vec![f64::NAN; w * h];
    let (mut zx, mut zy, mut zxx, mut zxy, mut zyy) = (nan(), nan(), nan(), nan(), nan());
    let mut fit_rms = nan();
    // Row passes (Σ z, Σ t z, Σ P2(t) z, Σ z² over the horizontal window) go into a ring of the
    // last N rows, and each output row's column pass reads them from there: the working set
    // stays in cache instead of four full-size images.
    let mut ring = vec![[0.0f64; 4]; N * w];
    let mut zc = vec![0.0; w];
    for yy in 0..h {
        for (c, v) in zc.iter_mut().zip(&g.depth[yy * w..(yy + 1) * w]) {
            *c = if v.is_finite() { v - zref } else { 0.0 };
        }
        let slot = (yy % N) * w;
        let ring_row = &mut ring[slot..slot + w];
        for (x0, win) in zc.windows(N).enumerate() {
            let win: &[f64; N] = win.try_into().expect("N taps");
            let (mut a, mut b, mut c, mut e) = (0.0, 0.0, 0.0, 0.0);
            for j in 0..N {
                let v = win[j];
                a += v;
                b += t[j] * v;
                c += p2[j] * v;
                e += v * v;
            }
            ring_row[x0 + ku] = [a, b, c, e];
        }
        // Output row y needs rows y − k ..= y + k, all in the ring once yy = y + k.
        if yy < 2 * ku {
            continue;
        }
        let y = yy - ku;
        let rows: [&[[f64; 4]]; N] = std::array::from_fn(|j| {
            let r = ((y + j - ku) % N) * w;
            &ring[r..r + w]
        });
        let out = y * w..(y + 1) * w;
        let (zx, zy, zxx) = (
            &mut zx[out.clone()],
            &mut zy[out.clone()],
            &mut zxx[out.clone()],
        );
        let (zxy, zyy, fit_rms) = (
            &mut zxy[out.clone()],
            &mut zyy[out.clone()],
            &mut fit_rms[out],
        );
        for x in ku..w.saturating_sub(ku) {
            if !full(x, y) {
                continue;
            }
            let (mut s1, mut sy0, mut s2, mut sp0, mut sy1) = (0.0, 0.0, 0.0, 0.0, 0.0);
            let (mut s0, mut szz) = (0.0, 0.0);
            for j in 0..N {
                let [q0, q1, q2, q3] = rows[j][x];
                s1 += q1;
                sy0 += t[j] * q0;
                s2 += q2;
                sp0 += p2[j] * q0;
                sy1 += t[j] * q1;
                s0 += q0;
                szz += q3;
            }
            let i = x;
            zx[i] = s1 / (n * st2);
            zy[i] = sy0 / (n * st2);
            zxx[i] = 2.0 * s2 / (n * sp2);
            zyy[i] = 2.0 * sp0 / (n * sp2);
            zxy[i] = sy1 / (st2 * st2);
            // Residual sum of squares: Σz² less the energy in the six orthogonal basis functions.
            let explained = s0 * s0 / (n * n)
                + (s1 * s1 + sy0 * sy0) / (n * st2)
                + (s2 * s2 + sp0 * sp0) / (n * sp2)
                + sy1 * sy1 / (st2 * st2);
            fit_rms[i] = ((szz - explained).max(0.0) / (n * n - 6.0)).sqrt();
        }
    }
    Derivatives {
        zx,
        zy,
        zxx,
        zxy,
        zyy,
        fit_rms,
        second_noise_gain: 2.0 / (n * sp2).sqrt(),
    }
}

/// Mean and Gaussian curvature in Besl & Jain's convention (height h = −z towards the viewer,
/// so a surface bulging towards the sensor has H < 0).
pub fn hk(d: &Derivatives, k: usize) -> Option<(f64, f64)> {
    if !d.is_valid(k) {
        return None;
    }
    let (hx, hy, hxx, hxy, hyy) = (-d.zx[k], -d.zy[k], -d.zxx[k], -d.zxy[k], -d.zyy[k]);
    let g = 1.0 + hx * hx + hy * hy;
    let kk = (hxx * hyy - hxy * hxy) / (g * g);
    let hh = ((1.0 + hx * hx) * hyy - 2.0 * hx * hy * hxy + (1.0 + hy * hy) * hxx)
        / (2.0 * g * g.sqrt());
    Some((hh, kk))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(f: impl Fn(f64, f64) -> f64) -> DepthGrid {
        let (w, h, s) = (31, 31, 0.001);
        let depth = (0..w * h)
            .map(|i| f((i % w) as f64 * s - 0.015, (i / w) as f64 * s - 0.015))
            .collect();
        DepthGrid {
            width: w,
            height: h,
            spacing: s,
            x0: -0.015,
            y0: -0.015,
            depth,
        }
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
}
