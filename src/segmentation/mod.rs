//! Segmentation of one striper view into planar and quadric surface patches (paper §2.1,
//! DESIGN.md §4.2): local derivatives → H, K → the eight HK surface types → seeds from the
//! interiors of large same-type regions → region growing by plane and quadric fits (variable
//! order: a plane first, a graph quadric when the plane does not fit) with residual and normal
//! tests → a residual-only competitive fill of the edge margins the derivative window could not
//! see → patches in the planning frame. The table is found and marked as the support.
//!
//! Input clouds may be organized (width × height, NaN for no return) or not. Organized clouds on a
//! regular x/y grid are used as they are; any other cloud is projected onto a regular grid along
//! the sensor's optical axis (the nearest point per cell), and labels map back to every input
//! point through its cell.

pub mod boundary;
pub mod derivatives;
pub mod fit;
pub mod grid;

use crate::geometry::{P3, V3};
use crate::surface::{QuadricClass, Surface, SurfacePatch};
use derivatives::{classify, local_fits, second_noise_gain, Slopes, SurfaceType};
use fit::{fit_cylinder, fit_graph, fit_plane, fit_sphere, rms, Model, P};
use grid::{DepthGrid, Lattice};
use nalgebra::{Isometry3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BinaryHeap;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationParams {
    /// Derivative window (odd), pixels.
    pub window: usize,
    /// Seeds are same-type pixels whose whole (2e+1)² neighbourhood has their type.
    pub seed_erosion: usize,
    /// Smallest seed, pixels.
    pub min_seed: usize,
    /// Smallest patch kept, pixels.
    pub min_region: usize,
    /// Growth accepts points within this many noise σ of the surface.
    pub residual_sigmas: f64,
    /// Curvature zero thresholds, in noise σ of the curvature estimate.
    pub curvature_sigmas: f64,
    /// Normal agreement for planes / quadrics, rad.
    pub plane_normal_tolerance: f64,
    pub quadric_normal_tolerance: f64,
    /// Grid spacing for unorganized clouds, m.
    pub grid_resolution: f64,
    /// Horizontal planes within this angle of up, at the lowest height, are the support.
    pub support_tilt: f64,
    /// Boundary simplification tolerance, pixels.
    pub boundary_tolerance: f64,
}

impl Default for SegmentationParams {
    fn default() -> Self {
        SegmentationParams {
            window: 7,
            seed_erosion: 3,
            min_seed: 30,
            min_region: 60,
            residual_sigmas: 3.0,
            curvature_sigmas: 3.0,
            plane_normal_tolerance: 10f64.to_radians(),
            quadric_normal_tolerance: 15f64.to_radians(),
            grid_resolution: 0.001,
            support_tilt: 10f64.to_radians(),
            boundary_tolerance: 1.0,
        }
    }
}

/// One view's cloud in its sensor frame.
#[derive(Debug, Clone, Copy)]
pub struct ViewInput<'a> {
    pub view: u32,
    /// 1 for an unorganized cloud.
    pub height: usize,
    pub width: usize,
    pub points: &'a [[f32; 3]],
    /// The sensor frame's pose in the planning frame.
    pub sensor_pose: Isometry3<f64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentationError {
    #[error("view {view}: the cloud is empty")]
    Empty { view: u32 },
    #[error("view {view}: width × height = {width} × {height} does not match {points} points")]
    Dimensions {
        view: u32,
        width: usize,
        height: usize,
        points: usize,
    },
    #[error("view {view}: only {valid} valid points, fewer than one {window} × {window} window")]
    TooFewPoints {
        view: u32,
        valid: usize,
        window: usize,
    },
    #[error(
        "view {view}: the cloud spans {:.3e} × {:.3e} m, {cells:.3e} grid cells at {resolution} m, \
         more than {max} (a stray point far off?)",
        extent[0],
        extent[1]
    )]
    TooLarge {
        view: u32,
        /// x and y extent of the finite points, m.
        extent: [f64; 2],
        cells: f64,
        resolution: f64,
        max: usize,
    },
    #[error("view {view}: the sensor pose is not finite")]
    SensorPose { view: u32 },
    #[error("segmentation parameter {0}")]
    Param(String),
}

/// The result for one view.
#[derive(Debug, Clone)]
pub struct ViewSegmentation {
    pub view: u32,
    pub patches: Vec<SurfacePatch>,
    /// Patch id per input point (0: unlabelled).
    pub labels: Vec<u32>,
    /// Estimated depth noise σ, m.
    pub noise: f64,
    pub seeds: usize,
}

const MAX_CELLS: usize = 4096 * 4096;

impl SegmentationParams {
    fn validate(&self) -> Result<(), SegmentationError> {
        let bad = |s: &str| Err(SegmentationError::Param(s.into()));
        if self.window < 3 || self.window.is_multiple_of(2) || self.window > 15 {
            return bad("window must be odd, 3..=15");
        }
        if !(self.grid_resolution.is_finite() && self.grid_resolution > 1e-5) {
            return bad("grid_resolution must be > 1e-5 m");
        }
        for (n, v) in [
            ("residual_sigmas", self.residual_sigmas),
            ("curvature_sigmas", self.curvature_sigmas),
            ("plane_normal_tolerance", self.plane_normal_tolerance),
            ("quadric_normal_tolerance", self.quadric_normal_tolerance),
            ("support_tilt", self.support_tilt),
            ("boundary_tolerance", self.boundary_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SegmentationError::Param(format!("{n} must be positive")));
            }
        }
        Ok(())
    }
}

/// Which grid cell each input point fell in.
enum Cells {
    /// Organized on the grid: point i is cell i.
    Identity,
    Projected(Vec<Option<usize>>),
}

/// Builds the depth grid and the map from input points to cells.
fn to_grid(
    input: &ViewInput,
    params: &SegmentationParams,
) -> Result<(DepthGrid, Cells), SegmentationError> {
    let view = input.view;
    let n = input.points.len();
    if n == 0 {
        return Err(SegmentationError::Empty { view });
    }
    let pose = input.sensor_pose.to_homogeneous();
    if pose.iter().any(|c| !c.is_finite()) {
        return Err(SegmentationError::SensorPose { view });
    }
    if input.width.checked_mul(input.height) != Some(n) {
        return Err(SegmentationError::Dimensions {
            view,
            width: input.width,
            height: input.height,
            points: n,
        });
    }
    let finite = |p: &[f32; 3]| p.iter().all(|c| c.is_finite());
    let valid = input.points.iter().filter(|p| finite(p)).count();
    if valid < params.window * params.window {
        return Err(SegmentationError::TooFewPoints {
            view,
            valid,
            window: params.window,
        });
    }
    if input.height > 1 {
        if let Some(g) = organized_grid(input) {
            return Ok((g, Cells::Identity));
        }
    }
    // Project onto a grid along the optical axis.
    let s = params.grid_resolution;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in input.points.iter().filter(|p| finite(p)) {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a] as f64);
            hi[a] = hi[a].max(p[a] as f64);
        }
    }
    // Sized in floating point first: a stray coordinate of 1e30 would overflow a cell count.
    let extent = [hi[0] - lo[0], hi[1] - lo[1]];
    let (wf, hf) = ((extent[0] / s).floor() + 1.0, (extent[1] / s).floor() + 1.0);
    let cells = wf * hf;
    if cells.is_nan() || cells > MAX_CELLS as f64 {
        return Err(SegmentationError::TooLarge {
            view,
            extent,
            cells,
            resolution: s,
            max: MAX_CELLS,
        });
    }
    let (w, h) = (wf as usize, hf as usize);
    let mut depth = vec![f64::NAN; w * h];
    let mut cell = vec![None; n];
    for (i, p) in input.points.iter().enumerate() {
        if !finite(p) {
            continue;
        }
        let cx = ((p[0] as f64 - lo[0]) / s).round().min(w as f64 - 1.0) as usize;
        let cy = ((p[1] as f64 - lo[1]) / s).round().min(h as f64 - 1.0) as usize;
        let k = cy * w + cx;
        // Keep the nearest point per cell (NaN marks an empty cell).
        if depth[k].is_nan() || (p[2] as f64) < depth[k] {
            depth[k] = p[2] as f64;
        }
        cell[i] = Some(k);
    }
    Ok((
        DepthGrid::new(w, h, s, lo[0], lo[1], depth),
        Cells::Projected(cell),
    ))
}

/// An organized cloud whose points sit on a regular grid (within a quarter cell).
fn organized_grid(input: &ViewInput) -> Option<DepthGrid> {
    let (w, h) = (input.width, input.height);
    let pts = input.points;
    let ok = |k: usize| pts[k].iter().all(|c| c.is_finite());
    // Spacing and origin from a sample of the points (medians); every point is then checked.
    let sample = (w * h / 4000).max(1);
    let mut steps: Vec<f64> = (0..w * h)
        .step_by(sample)
        .filter(|&k| k % w + 1 < w && ok(k) && ok(k + 1))
        .map(|k| (pts[k + 1][0] - pts[k][0]) as f64)
        .collect();
    if steps.len() < 10 {
        return None;
    }
    let mid = steps.len() / 2;
    let s = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    if s.is_nan() || s <= 1e-6 {
        return None;
    }
    let mut x0: Vec<f64> = (0..w * h)
        .step_by(sample)
        .filter(|&k| ok(k))
        .map(|k| pts[k][0] as f64 - (k % w) as f64 * s)
        .collect();
    let mut y0: Vec<f64> = (0..w * h)
        .step_by(sample)
        .filter(|&k| ok(k))
        .map(|k| pts[k][1] as f64 - (k / w) as f64 * s)
        .collect();
    let m = x0.len() / 2;
    let x0 = *x0.select_nth_unstable_by(m, f64::total_cmp).1;
    let y0 = *y0.select_nth_unstable_by(m, f64::total_cmp).1;
    let on_grid = (0..h).all(|y| {
        (0..w).all(|x| {
            let p = &pts[y * w + x];
            !ok_point(p)
                || ((p[0] as f64 - x0 - x as f64 * s).abs() < 0.25 * s
                    && (p[1] as f64 - y0 - y as f64 * s).abs() < 0.25 * s)
        })
    });
    on_grid.then(|| {
        let depth = pts
            .iter()
            .map(|p| if ok_point(p) { p[2] as f64 } else { f64::NAN })
            .collect();
        DepthGrid::new(w, h, s, x0, y0, depth)
    })
}

fn ok_point(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite())
}

/// Depth noise σ from second differences along rows and columns, where all three depths exist
/// (trimmed of the largest 10%, which straddle edges).
fn estimate_noise(g: &DepthGrid) -> f64 {
    let (w, h) = (g.width(), g.height());
    // Every second row and column is plenty for one number.
    let mut r2: Vec<f64> = Vec::with_capacity(w * h);
    for y in (0..h).step_by(2) {
        for x in 1..w.saturating_sub(1) {
            let k = y * w + x;
            let (a, b, c) = (g.depth()[k - 1], g.depth()[k], g.depth()[k + 1]);
            if a.is_finite() && b.is_finite() && c.is_finite() {
                r2.push((a - 2.0 * b + c).powi(2));
            }
        }
    }
    for y in 1..h.saturating_sub(1) {
        for x in (0..w).step_by(2) {
            let k = y * w + x;
            let (a, b, c) = (g.depth()[k - w], g.depth()[k], g.depth()[k + w]);
            if a.is_finite() && b.is_finite() && c.is_finite() {
                r2.push((a - 2.0 * b + c).powi(2));
            }
        }
    }
    if r2.is_empty() {
        return 1e-4;
    }
    let keep = (r2.len() * 9 / 10).max(1);
    r2.select_nth_unstable_by(keep - 1, f64::total_cmp);
    let mean = r2[..keep].iter().sum::<f64>() / keep as f64;
    // Var(z[i−1] − 2 z[i] + z[i+1]) = 6σ² for independent noise; the trim removes ~0.15 of it.
    (mean / 6.0 * 1.2).sqrt().max(1e-5)
}

/// The pixels of each seed: connected interiors of large same-type regions, largest first.
fn seeds(
    types: &[Option<SurfaceType>],
    lat: Lattice,
    params: &SegmentationParams,
) -> Vec<Vec<usize>> {
    let (w, h) = (lat.width(), lat.height());
    let interior = uniform_boxes(types, w, h, params.seed_erosion);
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for start in 0..w * h {
        if !interior[start] || seen[start] {
            continue;
        }
        let t = types[start];
        let comp = flood(start, lat, &mut seen, |q| interior[q] && types[q] == t);
        if comp.len() >= params.min_seed {
            out.push(comp);
        }
    }
    out.sort_by_key(|c| std::cmp::Reverse(c.len()));
    out
}

/// Pixels whose (2e+1)² box holds one surface type throughout (erosion of every type region at
/// once): a box is uniform when every row through it is uniform over ±e and the column of those
/// rows' types is uniform over ±e, both from run lengths.
fn uniform_boxes(types: &[Option<SurfaceType>], w: usize, h: usize, e: usize) -> Vec<bool> {
    let mut row_ok = vec![false; w * h];
    let mut left = vec![0usize; w];
    for y in 0..h {
        let row = &types[y * w..(y + 1) * w];
        left.iter_mut().for_each(|v| *v = 0);
        for x in 1..w {
            if row[x].is_some() && row[x] == row[x - 1] {
                left[x] = left[x - 1] + 1;
            }
        }
        let mut right = 0usize;
        for x in (0..w).rev() {
            right = if x + 1 < w && row[x].is_some() && row[x] == row[x + 1] {
                right + 1
            } else {
                0
            };
            row_ok[y * w + x] = row[x].is_some() && left[x] >= e && right >= e;
        }
    }
    // The column pass row by row (contiguous), with the upward run lengths kept per pixel.
    let same = |k: usize, q: usize| row_ok[k] && row_ok[q] && types[k] == types[q];
    let mut up = vec![0u32; w * h];
    for y in 1..h {
        for x in 0..w {
            let k = y * w + x;
            if same(k, k - w) {
                up[k] = up[k - w] + 1;
            }
        }
    }
    let mut out = vec![false; w * h];
    let mut down = vec![0u32; w];
    for y in (0..h).rev() {
        for (x, dn) in down.iter_mut().enumerate() {
            let k = y * w + x;
            *dn = if y + 1 < h && same(k, k + w) {
                *dn + 1
            } else {
                0
            };
            out[k] = row_ok[k] && up[k] as usize >= e && *dn as usize >= e;
        }
    }
    out
}

/// The 4-connected pixels reachable from `start` through pixels `accept` admits, each marked
/// in `seen` (which also keeps them from being visited twice).
fn flood(
    start: usize,
    lat: Lattice,
    seen: &mut [bool],
    accept: impl Fn(usize) -> bool,
) -> Vec<usize> {
    let mut out = vec![start];
    seen[start] = true;
    let mut i = 0;
    while i < out.len() {
        let k = out[i];
        i += 1;
        for q in lat.neighbours4(k) {
            if !seen[q] && accept(q) {
                seen[q] = true;
                out.push(q);
            }
        }
    }
    out
}

struct Grower<'a> {
    g: &'a DepthGrid,
    d: &'a Slopes,
    region: Vec<u32>,
    stamp: Vec<u32>,
    tau: f64,
    params: &'a SegmentationParams,
}

impl Grower<'_> {
    /// Variable order: a plane, unless a graph quadric explains the points clearly better; a
    /// curved region that is a cylinder or a sphere then grows under that surface, whose
    /// geometric residual holds up to the silhouette where a graph quadric's cannot.
    fn fit(&self, pix: &[usize]) -> Option<Model> {
        // Model choice during growth needs no more than a few thousand points; the patch is
        // refitted on all of them at the end.
        let stride = pix.len().div_ceil(3000).max(1);
        let pix: Vec<usize> = pix.iter().copied().step_by(stride).collect();
        let pix = &pix[..];
        let pts: Vec<P> = pix.iter().map(|&k| self.g.point(k)).collect();
        let plane = fit_plane(&pts)?;
        if pts.len() < 50 {
            return Some(plane);
        }
        let Some(quad) = fit_graph(&pts) else {
            return Some(plane);
        };
        let quad_rms = rms(&quad, &pts);
        if !prefers_quadric(rms(&plane, &pts), quad_rms) {
            return Some(plane);
        }
        let normals: Vec<Vector3<f64>> = pix
            .iter()
            .filter_map(|&k| self.d.normal(k))
            .map(Vector3::from)
            .collect();
        let c = fit::centroid(&pts);
        let n_c = quad.normal(&[c.x, c.y, c.z]);
        let limit = (1.5 * quad_rms).max(0.5 * self.tau);
        let cyl = fit_cylinder(&pts, &normals).filter(|cy| cy.rms <= limit);
        let sph = fit_sphere(&pts).filter(|sp| sp.rms <= limit);
        // The better of the two: a strip of a sphere also passes for a cylinder, and vice versa.
        match (cyl, sph) {
            (Some(cy), s) if s.is_none_or(|s| cy.rms <= s.rms) => {
                let foot = cy.point + cy.axis * (c - cy.point).dot(&cy.axis);
                let sense = if (c - foot).dot(&n_c) > 0.0 {
                    1.0
                } else {
                    -1.0
                };
                return Some(Model::Cylinder {
                    axis: cy.axis,
                    point: cy.point,
                    r: cy.radius,
                    sense,
                });
            }
            (_, Some(sp)) => {
                let sense = if (c - sp.centre).dot(&n_c) > 0.0 {
                    1.0
                } else {
                    -1.0
                };
                return Some(Model::Sphere {
                    centre: sp.centre,
                    r: sp.radius,
                    sense,
                });
            }
            _ => {}
        }
        Some(quad)
    }

    /// Grows from `seed` under `model` over unclaimed pixels; returns the region.
    fn grow(&mut self, seed: &[usize], model: &Model, mark: u32) -> Vec<usize> {
        let tol = match model {
            Model::Plane { .. } => self.params.plane_normal_tolerance,
            _ => self.params.quadric_normal_tolerance,
        }
        .cos();
        let lat = self.g.lattice();
        let accepts = |k: usize| -> bool {
            self.region[k] == 0
                && self.g.valid(k)
                && model.admits(
                    &self.g.point(k),
                    self.tau,
                    [self.d.zx[k], self.d.zy[k]],
                    tol,
                )
        };
        let mut out = Vec::new();
        for &k in seed {
            if self.stamp[k] != mark && accepts(k) {
                self.stamp[k] = mark;
                out.push(k);
            }
        }
        let mut i = 0;
        while i < out.len() {
            let k = out[i];
            i += 1;
            for q in lat.neighbours4(k) {
                if self.stamp[q] != mark && accepts(q) {
                    self.stamp[q] = mark;
                    out.push(q);
                }
            }
        }
        out
    }
}

/// Whether a quadric's residual is clearly below a plane's on the same points: on a plane both
/// fit the noise alike; on a curved surface the plane leaves the sagitta.
fn prefers_quadric(plane_rms: f64, quadric_rms: f64) -> bool {
    quadric_rms < 0.9 * plane_rms
}

/// Segments one view. Patch ids start at `first_id`.
pub fn segment_view(
    input: &ViewInput,
    first_id: u32,
    params: &SegmentationParams,
) -> Result<ViewSegmentation, SegmentationError> {
    params.validate()?;
    let (g, cells) = to_grid(input, params)?;
    let (w, h) = (g.width(), g.height());
    let sigma = estimate_noise(&g);
    let sigma_c = second_noise_gain(params.window, g.spacing) * sigma;
    let (eps_h, k_sig) = (
        params.curvature_sigmas * sigma_c / 2f64.sqrt(),
        params.curvature_sigmas * sigma_c,
    );
    // One pass over the local fits keeps the normal and the HK type of each pixel.
    let mut d = Slopes::none(w * h);
    let mut types: Vec<Option<SurfaceType>> = vec![None; w * h];
    let crease_ms = (2.5 * sigma).powi(2);
    local_fits(&g, params.window, |k, f| {
        // Windows a quadratic does not fit span a crease or a step: no curvature, no normal
        // there (the competitive fill assigns those pixels by residual alone).
        if f.mean_square > crease_ms {
            return;
        }
        d.zx[k] = f.zx;
        d.zy[k] = f.zy;
        let (hh, kk) = f.hk();
        types[k] = Some(classify(hh, kk, eps_h, k_sig * (2.0 * hh.abs() + sigma_c)));
    });
    let seeds = seeds(&types, g.lattice(), params);
    let tau = params.residual_sigmas * sigma;
    let mut gr = Grower {
        g: &g,
        d: &d,
        region: vec![0; w * h],
        stamp: vec![0; w * h],
        tau,
        params,
    };
    let mut models: Vec<Model> = vec![Model::Plane {
        n: Vector3::z(),
        d: 0.0,
    }]; // index 0 unused
    let mut mark = 0u32;
    let mut grow_all = |gr: &mut Grower, models: &mut Vec<Model>, seeds: &[Vec<usize>]| {
        for seed in seeds {
            let free: Vec<usize> = seed
                .iter()
                .copied()
                .filter(|&k| gr.region[k] == 0)
                .collect();
            if free.len() * 2 < seed.len() || free.len() < params.min_seed {
                continue;
            }
            let Some(mut model) = gr.fit(&free) else {
                continue;
            };
            let mut reg = Vec::new();
            for _ in 0..5 {
                mark += 1;
                let next = gr.grow(&free, &model, mark);
                if next.len() < params.min_seed {
                    break;
                }
                let changed = next.len().abs_diff(reg.len()) * 50 > next.len();
                reg = next;
                let Some(m) = gr.fit(&reg) else {
                    break;
                };
                // A refit that moves the surface by under a tenth of the tolerance anywhere on
                // the region would grow the same region again.
                let step = reg.len().div_ceil(200).max(1);
                let moved = reg.iter().step_by(step).any(|&k| {
                    let p = gr.g.point(k);
                    (m.depth_residual(&p) - model.depth_residual(&p)).abs() > 0.1 * tau
                });
                model = m;
                if !changed || !moved {
                    break;
                }
            }
            if reg.len() < params.min_seed {
                continue;
            }
            let id = models.len() as u32;
            for &k in &reg {
                gr.region[k] = id;
            }
            models.push(model);
        }
    };
    grow_all(&mut gr, &mut models, &seeds);
    // Curvature near the noise threshold leaves a smooth surface with no same-type interior:
    // the interiors of what is left unclaimed (creases have no derivative, so these stop at
    // creases) seed a second round.
    let leftover: Vec<Option<SurfaceType>> = (0..w * h)
        .map(|k| (gr.region[k] == 0 && d.is_valid(k)).then_some(SurfaceType::Flat))
        .collect();
    if leftover.iter().filter(|t| t.is_some()).count() >= params.min_seed {
        let more = self::seeds(&leftover, g.lattice(), params);
        grow_all(&mut gr, &mut models, &more);
    }
    // Faces seen nearly edge-on can be narrower in the image than any derivative window: what
    // is still unclaimed gets a RANSAC plane per connected piece.
    fill_margins(&g, &mut gr.region, &models, 1.5 * tau, 1);
    let before = models.len();
    leftover_planes(&g, &mut gr.region, &mut models, tau, params);
    if models.len() > before {
        fill_margins(&g, &mut gr.region, &models, 1.5 * tau, before as u32);
    }

    // Patches, in the planning frame.
    // Each region's pixels in ascending order, all in one buffer (a counting sort).
    let mut start = vec![0usize; models.len() + 1];
    for &r in &gr.region {
        start[r as usize + 1] += 1;
    }
    for r in 1..start.len() {
        start[r] += start[r - 1];
    }
    let mut next = start.clone();
    let mut members = vec![0usize; w * h];
    for (k, &r) in gr.region.iter().enumerate() {
        members[next[r as usize]] = k;
        next[r as usize] += 1;
    }
    let mut patches = Vec::new();
    let mut relabel = vec![0u32; models.len()];
    let mut pts = Vec::new();
    for r in 1..models.len() {
        let pix = &members[start[r]..start[r + 1]];
        if pix.len() < params.min_region {
            continue;
        }
        let id = first_id + patches.len() as u32;
        let made = make_patch(
            &g, &d, &gr.region, r as u32, pix, &mut pts, id, input, params, sigma,
        );
        if let Some(p) = made {
            relabel[r] = id;
            patches.push(p);
        }
    }
    mark_support(&mut patches, params.support_tilt);
    let labels = match cells {
        Cells::Identity => gr.region.iter().map(|r| relabel[*r as usize]).collect(),
        Cells::Projected(cells) => cells
            .iter()
            .enumerate()
            .map(|(i, c)| match c {
                // An unorganized point shares its cell's label if it lies on that surface.
                Some(k) => {
                    let r = relabel[gr.region[*k] as usize];
                    let near = (input.points[i][2] as f64 - g.depth()[*k]).abs()
                        <= 2.0 * tau.max(g.spacing);
                    if r != 0 && near {
                        r
                    } else {
                        0
                    }
                }
                None => 0,
            })
            .collect(),
    };
    Ok(ViewSegmentation {
        view: input.view,
        patches,
        labels,
        noise: sigma,
        seeds: seeds.len(),
    })
}

/// Gives each unclaimed pixel next to a region to the region whose surface it lies closest to
/// (within `tau`), cheapest first: the edge margins the derivative window could not classify.
/// Connected unclaimed pieces of at least `min_region` pixels: the plane with most inliers
/// (within τ) of 64 deterministic RANSAC draws, refitted; its connected inliers form a region
/// when it holds at least `min_region` pixels and fits within the noise.
fn leftover_planes(
    g: &DepthGrid,
    region: &mut [u32],
    models: &mut Vec<Model>,
    tau: f64,
    params: &SegmentationParams,
) {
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
            let Some(m) = fit_plane(&tri) else { continue };
            let count = pts
                .iter()
                .filter(|p| m.depth_residual(p).abs() <= tau)
                .count();
            if best.as_ref().is_none_or(|(c, _)| count > *c) {
                best = Some((count, m));
            }
        }
        let Some((_, m)) = best else { continue };
        let inliers: Vec<P> = pts
            .iter()
            .copied()
            .filter(|p| m.depth_residual(p).abs() <= tau)
            .collect();
        let Some(m) = fit_plane(&inliers) else {
            continue;
        };
        // The largest connected set of inliers.
        let is_in = |k: usize| m.depth_residual(&g.point(k)).abs() <= tau;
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
        if best_set.len() >= params.min_region && rms(&m, &set_pts) <= 0.6 * tau {
            let id = models.len() as u32;
            for &k in &best_set {
                region[k] = id;
            }
            models.push(m);
        }
    }
}

/// cos 35°: 3 × 3 central-difference normals on quantised depth scatter by about 10°.
const FILL_NORMAL_COS: f64 = 0.819_152;

/// Depth slopes (∂z/∂x, ∂z/∂y) from central differences over a pixel's 3 × 3 neighbourhood.
fn local_slopes(g: &DepthGrid, k: usize) -> Option<[f64; 2]> {
    let (w, h) = (g.width(), g.height());
    let (x, y) = g.lattice().xy(k);
    if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
        return None;
    }
    let (l, r, u, d) = (
        g.depth()[k - 1],
        g.depth()[k + 1],
        g.depth()[k - w],
        g.depth()[k + w],
    );
    if !(l.is_finite() && r.is_finite() && u.is_finite() && d.is_finite()) {
        return None;
    }
    let s = 2.0 * g.spacing;
    Some([(r - l) / s, (d - u) / s])
}

/// Grows the regions numbered `first` and up into unclaimed neighbours by residual, best first.
/// Regions below `first` have already been filled against the same unclaimed pixels, and their
/// tests are deterministic, so they would claim nothing more.
fn fill_margins(g: &DepthGrid, region: &mut [u32], models: &[Model], tau: f64, first: u32) {
    let (w, h, lat) = (g.width(), g.height(), g.lattice());
    let mut heap = BinaryHeap::new();
    // The region that last offered each pixel: the same offer again would be the same entry.
    let mut offered = vec![0u32; w * h];
    let mut push =
        |heap: &mut BinaryHeap<(std::cmp::Reverse<u64>, usize, u32)>, region: &[u32], k: usize| {
            let r = region[k];
            for q in lat.neighbours4(k) {
                if region[q] != 0 || offered[q] == r || !g.valid(q) {
                    continue;
                }
                offered[q] = r;
                let p = g.point(q);
                let (res, n) = models[r as usize].depth_residual_and_normal(&p);
                let res = res.abs();
                // Where the pixel's own small-scale normal exists, it must roughly agree: this
                // stops the fill at sharp creases (the angle test without the square root).
                let agrees = || {
                    local_slopes(g, q).is_none_or(|[a, b]| {
                        let dot = a * n.x + b * n.y - n.z;
                        dot >= 0.0 && dot * dot >= FILL_NORMAL_COS.powi(2) * (1.0 + a * a + b * b)
                    })
                };
                if res <= tau && agrees() {
                    heap.push((std::cmp::Reverse(res.to_bits()), q, r));
                }
            }
        };
    for k in 0..w * h {
        if region[k] >= first.max(1) {
            push(&mut heap, region, k);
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

#[allow(clippy::too_many_arguments)]
fn make_patch(
    g: &DepthGrid,
    d: &Slopes,
    region: &[u32],
    r: u32,
    pix: &[usize],
    pts: &mut Vec<P>,
    id: u32,
    input: &ViewInput,
    params: &SegmentationParams,
    sigma: f64,
) -> Option<SurfacePatch> {
    let pose = &input.sensor_pose;
    // The caller's buffer, reused from patch to patch.
    pts.clear();
    pts.extend(pix.iter().map(|&k| g.point(k)));
    let pts = &pts[..];
    let plane = fit_plane(pts)?;
    let plane_rms = rms(&plane, pts);
    // Boundary pixels, traced from the top-most, left-most one.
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
    let xy = |(x, y): (isize, isize)| (g.x0 + x as f64 * g.spacing, g.y0 + y as f64 * g.spacing);
    let to_world = |p: P| pose * P3::new(p[0], p[1], p[2]);
    let with_normal = pix.iter().filter(|&&k| d.is_valid(k)).count();
    // Plane or quadric is decided on a sample (a large table need not be fitted twice in full).
    let stride = pts.len().div_ceil(5000).max(1);
    let sample: Vec<P> = pts.iter().copied().step_by(stride).collect();
    let sample_plane = fit_plane(&sample)?;
    let graph = fit_graph(&sample);
    let flat = with_normal < 10
        || graph
            .as_ref()
            .is_none_or(|q| !prefers_quadric(rms(&sample_plane, &sample), rms(q, &sample)));
    if flat {
        let Model::Plane { n, d: off } = plane else {
            return None;
        };
        let boundary: Vec<P3> = keep
            .iter()
            .map(|&i| {
                let (x, y) = xy(contour[i]);
                to_world([x, y, (off - n.x * x - n.y * y) / n.z])
            })
            .collect();
        let outward = pose.rotation * n;
        let mut p = SurfacePatch::planar(id, input.view, boundary, outward).ok()?;
        p.point_count = pix.len() as u32;
        p.fit_rms = plane_rms;
        return Some(p);
    }
    // A quadric patch: cylinder, sphere or a general graph quadric.
    let normals: Vec<Vector3<f64>> = pix
        .iter()
        .filter_map(|&k| d.normal(k))
        .map(Vector3::from)
        .collect();
    let centroid_s = fit::centroid(pts);
    let graph = fit_graph(pts)?;
    let graph_rms = rms(&graph, pts);
    let cyl = fit_cylinder(pts, &normals);
    let sph = fit_sphere(pts);
    let tau = params.residual_sigmas * sigma;
    let n_c = graph.normal(&[centroid_s.x, centroid_s.y, centroid_s.z]);
    let (class, q4, radius, convex, fit_rms) = match (cyl, sph) {
        (Some(c), s) if c.rms <= tau.max(graph_rms) && s.is_none_or(|s| c.rms <= s.rms) => {
            let a = c.axis;
            let foot = c.point + a * (centroid_s - c.point).dot(&a);
            let convex = (centroid_s - foot).dot(&n_c) > 0.0;
            (
                QuadricClass::Cylinder,
                cylinder_q(&c.point, &a, c.radius),
                c.radius,
                convex,
                c.rms,
            )
        }
        (_, Some(s)) if s.rms <= tau.max(graph_rms) => {
            let convex = (centroid_s - s.centre).dot(&n_c) > 0.0;
            (
                QuadricClass::Sphere,
                sphere_q(&s.centre, s.radius),
                s.radius,
                convex,
                s.rms,
            )
        }
        _ => {
            let Model::Graph { c, origin } = graph else {
                return None;
            };
            let (hh, kk) = graph_hk(&c);
            let kmax = hh.abs() + (hh * hh - kk).max(0.0).sqrt();
            (
                QuadricClass::Other,
                graph_q(&c, origin),
                1.0 / kmax.max(1e-9),
                hh < 0.0,
                graph_rms,
            )
        }
    };
    // pᵀ Q p = 0 in the sensor frame with p = T⁻¹ p_world.
    let t_inv = pose.inverse().to_homogeneous();
    let qw = t_inv.transpose() * q4 * t_inv;
    let boundary: Vec<P3> = keep
        .iter()
        .map(|&i| {
            let (x, y) = contour[i];
            to_world(g.point((y * w + x) as usize))
        })
        .collect();
    let area = pix
        .iter()
        .map(|&k| match d.normal(k) {
            Some(n) => g.spacing * g.spacing / n[2].abs().max(0.1),
            None => g.spacing * g.spacing,
        })
        .sum();
    Some(SurfacePatch {
        id,
        view: input.view,
        surface: Surface::Quadric {
            class,
            coefficients: implicit_coefficients(&qw),
            radius,
            convex,
        },
        boundary,
        normal: nalgebra::Unit::new_normalize(pose.rotation * n_c),
        centroid: pose * P3::from(centroid_s),
        area,
        point_count: pix.len() as u32,
        fit_rms,
        support: false,
    })
}

/// H and K of a graph quadric at its origin (Besl & Jain's height convention).
fn graph_hk(c: &[f64; 6]) -> (f64, f64) {
    let (hx, hy, hxx, hxy, hyy) = (-c[1], -c[2], -2.0 * c[3], -c[4], -2.0 * c[5]);
    let g = 1.0 + hx * hx + hy * hy;
    let k = (hxx * hyy - hxy * hxy) / (g * g);
    let h = ((1.0 + hx * hx) * hyy - 2.0 * hx * hy * hxy + (1.0 + hy * hy) * hxx)
        / (2.0 * g * g.sqrt());
    (h, k)
}

/// Homogeneous quadric matrices (pᵀ Q p = 0 with p = (x, y, z, 1)).
fn cylinder_q(point: &Vector3<f64>, axis: &Vector3<f64>, r: f64) -> Matrix4<f64> {
    let m = nalgebra::Matrix3::identity() - axis * axis.transpose();
    let mc = m * point;
    let mut q = Matrix4::zeros();
    q.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
    q.fixed_view_mut::<3, 1>(0, 3).copy_from(&(-mc));
    q.fixed_view_mut::<1, 3>(3, 0).copy_from(&(-mc).transpose());
    q[(3, 3)] = point.dot(&mc) - r * r;
    q
}

fn sphere_q(c: &Vector3<f64>, r: f64) -> Matrix4<f64> {
    cylinder_q(c, &Vector3::zeros(), r)
}

fn graph_q(c: &[f64; 6], o: [f64; 2]) -> Matrix4<f64> {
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

/// The ten coefficients a x² + b y² + c z² + d xy + e yz + f zx + g x + h y + i z + j.
fn implicit_coefficients(q: &Matrix4<f64>) -> [f64; 10] {
    [
        q[(0, 0)],
        q[(1, 1)],
        q[(2, 2)],
        2.0 * q[(0, 1)],
        2.0 * q[(1, 2)],
        2.0 * q[(0, 2)],
        2.0 * q[(0, 3)],
        2.0 * q[(1, 3)],
        2.0 * q[(2, 3)],
        q[(3, 3)],
    ]
}

/// Marks the support: planes facing up within `tilt`, at the lowest such height (within 5 mm),
/// whose total area is the largest of the horizontal planes' (the table, seen in pieces).
fn mark_support(patches: &mut [SurfacePatch], tilt: f64) {
    let up = V3::z();
    let horizontal: Vec<usize> = (0..patches.len())
        .filter(|&i| patches[i].is_planar() && patches[i].normal.dot(&up) >= tilt.cos())
        .collect();
    let Some(&lowest) = horizontal
        .iter()
        .min_by(|&&a, &&b| patches[a].centroid.z.total_cmp(&patches[b].centroid.z))
    else {
        return;
    };
    let z0 = patches[lowest].centroid.z;
    let at_table: Vec<usize> = horizontal
        .iter()
        .copied()
        .filter(|&i| (patches[i].centroid.z - z0).abs() <= 0.005)
        .collect();
    let table_area: f64 = at_table.iter().map(|&i| patches[i].area).sum();
    let other_max = horizontal
        .iter()
        .filter(|i| !at_table.contains(i))
        .map(|&i| patches[i].area)
        .fold(0.0, f64::max);
    if table_area >= other_max {
        for i in at_table {
            patches[i].support = true;
        }
    }
}

/// Segments several views; patch ids run on across views from 1. The views are independent, so
/// with more than one core each gets its own thread (a pair then takes about one view's time);
/// the result is the same as segmenting them one after another.
pub fn segment_views(
    views: &[ViewInput],
    params: &SegmentationParams,
) -> Result<Vec<ViewSegmentation>, SegmentationError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let each: Vec<Result<ViewSegmentation, SegmentationError>> = if views.len() > 1 && cores > 1 {
        std::thread::scope(|scope| {
            let running: Vec<_> = views
                .iter()
                .map(|v| scope.spawn(move || segment_view(v, 1, params)))
                .collect();
            running
                .into_iter()
                .map(|t| t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        })
    } else {
        views.iter().map(|v| segment_view(v, 1, params)).collect()
    };
    let mut next = 1;
    let mut out = Vec::with_capacity(views.len());
    for s in each {
        let mut s = s?;
        renumber(&mut s, next - 1);
        next += s.patches.len() as u32;
        out.push(s);
    }
    Ok(out)
}

/// Shifts a view's patch ids (and its labels with them) by `offset`.
fn renumber(s: &mut ViewSegmentation, offset: u32) {
    if offset == 0 {
        return;
    }
    for p in &mut s.patches {
        p.id += offset;
    }
    for l in s.labels.iter_mut().filter(|l| **l != 0) {
        *l += offset;
    }
}
