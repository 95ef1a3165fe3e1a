//! Region growing on a depth grid: local fits → H, K → HK types → seeds → growth, twice, and
//! the edge margins filled by residual.

use super::derivatives::{
    classify, estimate_noise, local_fits, second_noise_gain, Normals, SurfaceType,
};
use super::flying::with_small_holes_filled;
use super::grow::{Grower, Tolerance};
use super::margins::fill_margins;
use super::seeds::seeds;
use super::{derivatives, fit, grid, SegmentationParams};

/// What region growing gives a grid: each pixel's region (0: none), the regions' models (index
/// 0 unused), the pixels' normals, the grid's noise and how many seeds there were.
pub(super) struct Grown {
    pub(super) region: Vec<u32>,
    pub(super) models: Vec<fit::Model>,
    pub(super) normals: Normals,
    pub(super) noise: derivatives::Noise,
    pub(super) seeds: usize,
}

/// Local fits → H, K → HK types → seeds → region growing (twice: the second round seeded by
/// what the first left) → the edge margins filled by residual.
pub(super) fn grow_regions(g: &grid::DepthGrid, params: &SegmentationParams) -> Grown {
    let (w, h) = (g.width(), g.height());
    let noise = estimate_noise(g);
    let (d, types) = normals_and_types(g, params, noise);
    let seeds = seeds(&types, g.lattice(), params);
    let tau = Tolerance {
        sigmas: params.residual_sigmas,
        noise,
    };
    let mut gr = Grower::new(g, &d, tau, params);
    gr.grow_all(&seeds);
    // Curvature near the noise threshold leaves a smooth surface with no same-type interior:
    // the interiors of what is left unclaimed (creases have no derivative, so these stop at
    // creases) seed a second round.
    let leftover: Vec<Option<SurfaceType>> = (0..w * h)
        .map(|k| (gr.region[k] == 0 && d.is_valid(k)).then_some(SurfaceType::Flat))
        .collect();
    if leftover.iter().filter(|t| t.is_some()).count() >= params.min_seed {
        let more = self::seeds(&leftover, g.lattice(), params);
        gr.grow_all(&more);
    }
    let (mut region, models) = (gr.region, gr.models);
    let fill_tau = Tolerance {
        sigmas: 1.5 * params.residual_sigmas,
        noise,
    };
    fill_margins(g, &mut region, &models, fill_tau, 1);
    Grown {
        region,
        models,
        normals: d,
        noise,
        seeds: seeds.len(),
    }
}

/// Each pixel's normal and HK surface type from one pass over the local fits (none where the
/// window spans a crease or a step).
fn normals_and_types(
    g: &grid::DepthGrid,
    params: &SegmentationParams,
    noise: derivatives::Noise,
) -> (Normals, Vec<Option<SurfaceType>>) {
    let (w, h) = (g.width(), g.height());
    // The depth a pinhole's noise and footprint are quoted at (an orthographic grid has one σ
    // and one footprint).
    let z_typical = if g.is_pinhole() { median_depth(g) } else { 0.0 };
    let window = derivative_window(g, noise, z_typical, params.window);
    // The curvature estimate's noise per unit depth σ over the footprint² (∝ 1 / spacing²).
    let gain = second_noise_gain(window, 1.0);
    let projection = g.projection();
    let mut d = Normals::none(w * h);
    let mut types: Vec<Option<SurfaceType>> = vec![None; w * h];
    let lattice = g.lattice();
    // A camera's scattered dropouts would leave few complete windows.
    let filled = g.is_pinhole().then(|| with_small_holes_filled(g)).flatten();
    let fit_grid = filled.as_ref().unwrap_or(g);
    let curvature_sigmas = params.curvature_sigmas;
    let mut keep = |k: usize, n: [f64; 3], hh: f64, kk: f64, sigma_c: f64| {
        let (eps_h, k_sig) = (
            curvature_sigmas * sigma_c / 2f64.sqrt(),
            curvature_sigmas * sigma_c,
        );
        d.set(k, n);
        types[k] = Some(classify(hh, kk, eps_h, k_sig * (2.0 * hh.abs() + sigma_c)));
    };
    if let grid::Projection::Orthographic { spacing, .. } = projection {
        // One σ and one footprint: every threshold is the view's.
        let sigma = noise.sigma(0.0);
        let crease_ms = (2.5 * sigma).powi(2);
        let sigma_c = gain * sigma / (spacing * spacing);
        local_fits(fit_grid, window, |k, f| {
            // Windows a quadratic does not fit span a crease or a step: no curvature, no normal
            // there (the competitive fill assigns those pixels by residual alone).
            if f.mean_square > crease_ms {
                return;
            }
            let (hh, kk) = f.hk();
            let n = (f.zx * f.zx + f.zy * f.zy + 1.0).sqrt();
            keep(k, [f.zx / n, f.zy / n, -1.0 / n], hh, kk, sigma_c);
        });
    } else {
        local_fits(fit_grid, window, |k, f| {
            let z = fit_grid.depth()[k];
            let sigma = noise.sigma(z);
            if f.mean_square > (2.5 * sigma).powi(2) {
                return;
            }
            let [fx, fy] = fit_grid.footprint(k);
            let (col, row) = lattice.xy(k);
            let (a, b) = g.coords(col as f64, row as f64);
            let (n, hh, kk) = f.geometry(projection, a, b, z);
            if n[0].is_finite() && hh.is_finite() && kk.is_finite() {
                keep(k, n, hh, kk, gain * sigma / (fx * fy));
            }
        });
    }
    (d, types)
}

/// Normals from a window's fit should scatter by no more than this (rad): region growing
/// tests them against a 10° tolerance.
const NORMAL_SCATTER: f64 = 0.035;

/// The derivative window for a view: `min` (the parameter), or wider where the depth noise is
/// large against the pixel footprint (a depth camera's 1.5 mm at 0.8 mm pixels) so that the
/// fits' normals scatter by under 2°. A least-squares slope over an N × N window has σ / (f
/// √(N Σt²)) ≈ σ √12 / (f N²) for footprint f; N stays odd and at most 15.
fn derivative_window(g: &grid::DepthGrid, noise: derivatives::Noise, z: f64, min: usize) -> usize {
    let [sx, sy] = g.steps();
    // The footprint: the spacing, or (pinhole) depth over focal length, 1/f being the step.
    let scale = if g.is_pinhole() { z } else { 1.0 };
    let ratio = noise.sigma(z) / (scale * sx.max(sy)).max(1e-9);
    let n = (12f64.sqrt() * ratio / NORMAL_SCATTER).sqrt().ceil() as usize;
    let n = n.clamp(min, 15);
    n | 1
}

/// The median depth of a grid's returns (of every 7th pixel's; 0 without any).
pub(super) fn median_depth(g: &grid::DepthGrid) -> f64 {
    let mut z: Vec<f64> = g
        .depth()
        .iter()
        .step_by(7)
        .copied()
        .filter(|z| z.is_finite())
        .collect();
    if z.is_empty() {
        return 0.0;
    }
    let m = z.len() / 2;
    *z.select_nth_unstable_by(m, f64::total_cmp).1
}
