//! One view segmented: the grid, region growing (at block scale first for a depth camera),
//! the regions back on the pixels, the leftover faces, the patches and each point's label; and
//! several views, each on its own thread.

use super::data::{ViewInput, ViewSegmentation};
use super::decimation::{decimate, keep_largest_pieces, refine};
use super::derivatives::{estimate_noise, PixelNormals};
use super::flying::reject_flying_pixels;
use super::grow::Tolerance;
use super::margins::{fill_margins, leftover_planes};
use super::patch::make_patch;
use super::projection::{to_grid, Cells};
use super::regions::{grow_regions, median_depth, Grown};
use super::support::{mark_support, mark_walls};
use super::SegmentationParams;
use super::{derivatives, fit, grid};
use crate::error::Error;
use crate::surface::SurfacePatch;

/// Segments one view. Patch ids start at `first_id`.
pub fn segment_view(
    input: &ViewInput,
    first_id: u32,
    params: &SegmentationParams,
) -> Result<ViewSegmentation, Error> {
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
        Some(c) => grow_blocks(&g, c, params),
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
    let (mut region, mut models, d) = on_pixels(&g, coarse.as_ref(), grown, n, tau, fill_tau);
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
    let (mut patches, relabel) = patches_of(
        &g,
        &d,
        &region,
        models.len(),
        first_id,
        input,
        params,
        noise,
    );
    mark_support(&mut patches, params.support_tilt);
    mark_walls(
        &mut patches,
        params.support_tilt,
        params.wall_min_width,
        params.wall_min_height,
    );
    let labels = labels_of(&cells, &region, &relabel, &g, input, tau);
    Ok(ViewSegmentation {
        view: input.view,
        patches,
        labels,
        noise: noise.sigma(z_typical),
        seeds,
        // What the view saw through (its flying pixels cleared: the rays around them judge).
        grid: matches!(cells, Cells::Identity).then_some(g),
    })
}

/// Region growing on n × n blocks. Small faces get no seed at block scale as they do at pixel
/// scale: what growth left gets its RANSAC planes at block scale too. The noise is the
/// pixels'.
fn grow_blocks(
    g: &grid::DepthGrid,
    c: &grid::DepthGrid,
    params: &SegmentationParams,
) -> (Grown, derivatives::Noise) {
    let block_params = params.per_block(params.decimation);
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
    (grown, estimate_noise(g))
}

/// The regions on the view's own pixels: as grown, or (grown on blocks) each region back on
/// the camera's pixels by its surface, and its margins filled there.
fn on_pixels(
    g: &grid::DepthGrid,
    coarse: Option<&grid::DepthGrid>,
    grown: Grown,
    n: usize,
    tau: Tolerance,
    fill_tau: Tolerance,
) -> (Vec<u32>, Vec<fit::Model>, PixelNormals) {
    let models = grown.models;
    match coarse {
        Some(c) => {
            let (mut region, of) =
                refine(g, n, c.width(), &grown.region, &grown.normals, &models, tau);
            keep_largest_pieces(&mut region, g.lattice(), models.len());
            fill_margins(g, &mut region, &models, fill_tau, 1);
            let blocks = grown.normals;
            (region, models, PixelNormals::Blocks { blocks, of })
        }
        None => (grown.region, models, PixelNormals::Own(grown.normals)),
    }
}

/// The patches of the regions large enough, in the planning frame, and each region's patch id
/// (0: none).
#[allow(clippy::too_many_arguments)]
fn patches_of(
    g: &grid::DepthGrid,
    d: &PixelNormals,
    region: &[u32],
    regions: usize,
    first_id: u32,
    input: &ViewInput,
    params: &SegmentationParams,
    noise: derivatives::Noise,
) -> (Vec<SurfacePatch>, Vec<u32>) {
    // Each region's pixels in ascending order, all in one buffer (a counting sort).
    let mut start = vec![0usize; regions + 1];
    for &r in region {
        start[r as usize + 1] += 1;
    }
    for r in 1..start.len() {
        start[r] += start[r - 1];
    }
    let mut next = start.clone();
    let mut members = vec![0usize; g.width() * g.height()];
    for (k, &r) in region.iter().enumerate() {
        members[next[r as usize]] = k;
        next[r as usize] += 1;
    }
    let mut patches = Vec::new();
    let mut relabel = vec![0u32; regions];
    let mut pts = Vec::new();
    for r in 1..regions {
        let pix = &members[start[r]..start[r + 1]];
        if pix.len() < params.min_region {
            continue;
        }
        let id = first_id + patches.len() as u32;
        let made = make_patch(
            g, d, region, r as u32, pix, &mut pts, id, input, params, noise,
        );
        if let Some(p) = made {
            relabel[r] = id;
            patches.push(p);
        }
    }
    (patches, relabel)
}

/// Each input point's patch id.
fn labels_of(
    cells: &Cells,
    region: &[u32],
    relabel: &[u32],
    g: &grid::DepthGrid,
    input: &ViewInput,
    tau: Tolerance,
) -> Vec<u32> {
    match cells {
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
    }
}

/// A decimated grid narrower or lower than this many blocks is segmented at full resolution.
const MIN_COARSE: usize = 32;

/// Segments several views; patch ids run on across views from 1. The views are independent, so
/// with more than one core each gets its own thread (a pair then takes about one view's time);
/// the result is the same as segmenting them one after another.
pub fn segment_views(
    views: &[ViewInput],
    params: &SegmentationParams,
) -> Result<Vec<ViewSegmentation>, Error> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let each: Vec<Result<ViewSegmentation, Error>> = if views.len() > 1 && cores > 1 {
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
