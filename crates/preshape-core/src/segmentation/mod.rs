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

mod boundary;
mod decimation;
mod derivatives;
mod fit;
mod flying;
mod grid;
mod grow;
mod margins;
mod patch;
mod projection;
mod seeds;
mod support;

use crate::surface::SurfacePatch;
use decimation::{decimate, keep_largest_pieces, refine};
use derivatives::{
    classify, estimate_noise, local_fits, second_noise_gain, Normals, PixelNormals, SurfaceType,
};
use flying::{reject_flying_pixels, with_small_holes_filled};
use grow::{Grower, Tolerance};
use margins::{fill_margins, leftover_planes};
use nalgebra::Isometry3;
use patch::make_patch;
use projection::{to_grid, Cells};
use seeds::seeds;
use serde::{Deserialize, Serialize};
use support::{mark_support, mark_walls};

/// Segmentation parameters (the node's `segmentation.*`), SI units.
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
    /// Largest angle between a point's normal and a quadric's during growth, rad.
    pub quadric_normal_tolerance: f64,
    /// Grid spacing for unorganized clouds, m.
    pub grid_resolution: f64,
    /// Horizontal planes within this angle of up, at the lowest height, are the support.
    pub support_tilt: f64,
    /// An upright plane (within `support_tilt`) reaching down to the support is a wall when it
    /// is at least this wide, m, …
    pub wall_min_width: f64,
    /// … and at least this tall above the support, m: larger than the face of anything a hand
    /// grasps.
    pub wall_min_height: f64,
    /// Boundary simplification tolerance, pixels.
    pub boundary_tolerance: f64,
    /// A depth camera's view is grown on blocks of decimation × decimation pixels and its
    /// patches then finished on every pixel (1: every pixel throughout). Pixel counts above
    /// are the camera's pixels either way.
    pub decimation: usize,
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
            wall_min_width: 0.30,
            wall_min_height: 0.20,
            boundary_tolerance: 1.0,
            decimation: 2,
        }
    }
}

/// One view's cloud in its sensor frame.
#[derive(Debug, Clone, Copy)]
pub struct ViewInput<'a> {
    /// The view's index (patches say which view they came from).
    pub view: u32,
    /// 1 for an unorganized cloud.
    pub height: usize,
    /// Points per row; the point count for an unorganized cloud.
    pub width: usize,
    /// Points in the sensor frame, m, row by row; NaN where there is no return.
    pub points: &'a [[f32; 3]],
    /// The sensor frame's pose in the planning frame.
    pub sensor_pose: Isometry3<f64>,
}

/// Why a view could not be segmented.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentationError {
    /// No point with a return.
    #[error("view {view}: the cloud is empty")]
    Empty {
        /// The view.
        view: u32,
    },
    /// Width × height does not match the point count.
    #[error("view {view}: width × height = {width} × {height} does not match {points} points")]
    Dimensions {
        /// The view.
        view: u32,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The points it has.
        points: usize,
    },
    /// Fewer valid points than one derivative window needs.
    #[error("view {view}: only {valid} valid points, fewer than one {window} × {window} window")]
    TooFewPoints {
        /// The view.
        view: u32,
        /// Its valid points.
        valid: usize,
        /// The derivative window, pixels.
        window: usize,
    },
    #[error(
        "view {view}: the cloud spans {:.3e} × {:.3e} m, {cells:.3e} grid cells at {resolution} m, \
         more than {max} for its {points} points (a stray point far off, or a sparse cloud?)",
        extent[0],
        extent[1]
    )]
    /// The projected grid would be too large (a stray point far off).
    TooLarge {
        /// The view.
        view: u32,
        /// x and y extent of the finite points, m.
        extent: [f64; 2],
        /// Cells the grid would have.
        cells: f64,
        /// The grid's resolution, m.
        resolution: f64,
        /// The most cells allowed for this many points.
        max: usize,
        /// The view's valid points.
        points: usize,
    },
    /// The sensor pose is not a pose (non-finite, or a zero quaternion).
    #[error("view {view}: the sensor pose is not finite")]
    SensorPose {
        /// The view.
        view: u32,
    },
    /// A parameter out of its range.
    #[error("{0}")]
    Param(#[from] crate::param::ParamError),
}

/// The result for one view.
#[derive(Debug, Clone)]
pub struct ViewSegmentation {
    /// The view's index.
    pub view: u32,
    /// Its patches, in the planning frame.
    pub patches: Vec<SurfacePatch>,
    /// Patch id per input point (0: unlabelled).
    pub labels: Vec<u32>,
    /// Estimated depth noise σ, m (a depth camera's at the view's median depth: it grows as z²).
    pub noise: f64,
    /// How many seeds region growing started from.
    pub seeds: usize,
}

use crate::param::ParamError;

impl SegmentationParams {
    /// Checks every parameter's range: the node checks them when it starts, not at its first
    /// pair.
    pub fn validate(&self) -> Result<(), SegmentationError> {
        let check = |name, value, ok, why| ParamError::check("segmentation", name, value, ok, why);
        let w = self.window;
        check(
            "window",
            w as f64,
            (3..=15).contains(&w) && w % 2 == 1,
            "must be odd, 3..=15",
        )?;
        let n = self.decimation;
        check(
            "decimation",
            n as f64,
            (1..=4).contains(&n),
            "must be 1..=4",
        )?;
        let r = self.grid_resolution;
        check("grid_resolution", r, r > 1e-5, "must be > 1e-5 m")?;
        for (n, v) in [
            ("residual_sigmas", self.residual_sigmas),
            ("curvature_sigmas", self.curvature_sigmas),
            ("plane_normal_tolerance", self.plane_normal_tolerance),
            ("quadric_normal_tolerance", self.quadric_normal_tolerance),
            ("support_tilt", self.support_tilt),
            ("wall_min_width", self.wall_min_width),
            ("wall_min_height", self.wall_min_height),
            ("boundary_tolerance", self.boundary_tolerance),
        ] {
            check(n, v, v > 0.0, "must be positive")?;
        }
        Ok(())
    }
}

/// Segments one view. Patch ids start at `first_id`.
pub fn segment_view(
    input: &ViewInput,
    first_id: u32,
    params: &SegmentationParams,
) -> Result<ViewSegmentation, SegmentationError> {
    params.validate()?;
    let (mut g, cells) = to_grid(input, params)?;
    let (w, h) = (g.width(), g.height());
    // A depth camera's mixed pixels at depth steps lie on no surface: they go first.
    if g.is_pinhole() {
        reject_flying_pixels(&mut g);
    }
    let n = params.decimation;
    let coarse = (g.is_pinhole() && n > 1 && w / n >= MIN_COARSE && h / n >= MIN_COARSE)
        .then(|| decimate(&g, n));
    let (grown, noise) = match &coarse {
        Some(c) => {
            // Small faces get no seed at block scale as they do at pixel scale: what growth
            // left gets its RANSAC planes at block scale too.
            let block_params = params.per_block(n);
            let mut grown = grow_regions(c, &block_params);
            let tau = Tolerance {
                sigmas: params.residual_sigmas,
                noise: grown.noise,
            };
            let before = grown.models.len();
            leftover_planes(c, &mut grown.region, &mut grown.models, tau, &block_params);
            if grown.models.len() > before {
                let fill_tau = Tolerance {
                    sigmas: 1.5 * params.residual_sigmas,
                    noise: grown.noise,
                };
                fill_margins(c, &mut grown.region, &grown.models, fill_tau, before as u32);
            }
            (grown, estimate_noise(&g))
        }
        None => {
            let grown = grow_regions(&g, params);
            let noise = grown.noise;
            (grown, noise)
        }
    };
    let tau = Tolerance {
        sigmas: params.residual_sigmas,
        noise,
    };
    let fill_tau = Tolerance {
        sigmas: 1.5 * params.residual_sigmas,
        noise,
    };
    let seeds = grown.seeds;
    let mut models = grown.models;
    let (mut region, d) = match &coarse {
        // Each region back on the camera's pixels, by its surface, and its margins filled there.
        Some(c) => {
            let (mut region, of) = refine(
                &g,
                n,
                c.width(),
                &grown.region,
                &grown.normals,
                &models,
                tau,
            );
            keep_largest_pieces(&mut region, g.lattice(), models.len());
            fill_margins(&g, &mut region, &models, fill_tau, 1);
            let blocks = grown.normals;
            (region, PixelNormals::Blocks { blocks, of })
        }
        None => (grown.region, PixelNormals::Own(grown.normals)),
    };
    // Faces seen nearly edge-on can be narrower in the image than any derivative window: what
    // is still unclaimed gets a RANSAC plane per connected piece.
    let before = models.len();
    leftover_planes(&g, &mut region, &mut models, tau, params);
    if models.len() > before {
        fill_margins(&g, &mut region, &models, fill_tau, before as u32);
    }
    let z_typical = if g.is_pinhole() {
        median_depth(&g)
    } else {
        0.0
    };

    // Patches, in the planning frame.
    // Each region's pixels in ascending order, all in one buffer (a counting sort).
    let mut start = vec![0usize; models.len() + 1];
    for &r in &region {
        start[r as usize + 1] += 1;
    }
    for r in 1..start.len() {
        start[r] += start[r - 1];
    }
    let mut next = start.clone();
    let mut members = vec![0usize; w * h];
    for (k, &r) in region.iter().enumerate() {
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
            &g, &d, &region, r as u32, pix, &mut pts, id, input, params, noise,
        );
        if let Some(p) = made {
            relabel[r] = id;
            patches.push(p);
        }
    }
    mark_support(&mut patches, params.support_tilt);
    mark_walls(
        &mut patches,
        params.support_tilt,
        params.wall_min_width,
        params.wall_min_height,
    );
    let labels = match cells {
        Cells::Identity => region.iter().map(|r| relabel[*r as usize]).collect(),
        Cells::Projected(cells) => cells
            .iter()
            .enumerate()
            .map(|(i, c)| match c {
                // An unorganized point shares its cell's label if it lies on that surface.
                Some(k) => {
                    let r = relabel[region[*k] as usize];
                    let z = g.depth()[*k];
                    let near =
                        (input.points[i][2] as f64 - z).abs() <= 2.0 * tau.at(z).max(g.steps()[0]);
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
        noise: noise.sigma(z_typical),
        seeds,
    })
}

/// A decimated grid narrower or lower than this many blocks is segmented at full resolution.
const MIN_COARSE: usize = 32;

impl SegmentationParams {
    /// The parameters for a grid of n × n blocks: pixel counts and widths in blocks.
    fn per_block(&self, n: usize) -> SegmentationParams {
        SegmentationParams {
            min_seed: (self.min_seed / (n * n)).max(4),
            min_region: (self.min_region / (n * n)).max(4),
            seed_erosion: (self.seed_erosion / n).max(1),
            ..*self
        }
    }
}

/// What region growing gives a grid: each pixel's region (0: none), the regions' models (index
/// 0 unused), the pixels' normals, the grid's noise and how many seeds there were.
struct Grown {
    region: Vec<u32>,
    models: Vec<fit::Model>,
    normals: Normals,
    noise: derivatives::Noise,
    seeds: usize,
}

/// Local fits → H, K → HK types → seeds → region growing (twice: the second round seeded by
/// what the first left) → the edge margins filled by residual.
fn grow_regions(g: &grid::DepthGrid, params: &SegmentationParams) -> Grown {
    let (w, h) = (g.width(), g.height());
    let noise = estimate_noise(g);
    // The depth a pinhole's noise and footprint are quoted at (an orthographic grid has one σ
    // and one footprint).
    let z_typical = if g.is_pinhole() { median_depth(g) } else { 0.0 };
    let window = derivative_window(g, noise, z_typical, params.window);
    // The curvature estimate's noise per unit depth σ over the footprint² (∝ 1 / spacing²).
    let gain = second_noise_gain(window, 1.0);
    let projection = g.projection();
    // One pass over the local fits keeps the normal and the HK type of each pixel.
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
fn median_depth(g: &grid::DepthGrid) -> f64 {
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
