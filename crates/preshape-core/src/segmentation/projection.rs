//! Range data onto a regular depth grid: organized clouds on a regular x/y grid as they are,
//! anything else projected along the sensor's optical axis (the nearest point per cell).

use super::grid::{DepthGrid, Projection};
use super::{SegmentationParams, ViewInput};
use crate::error::Error;

pub(super) const MAX_CELLS: usize = 4096 * 4096;
/// A projected grid may have this many cells a valid point, and never fewer than
/// [`MIN_CELL_BOUND`] in all: a view's points cover its grid densely, so a grid that is mostly
/// empty comes from a few points spread wide (49 points over 4 × 4 m would take 16 M cells, a
/// gigabyte and seconds).
pub(super) const CELLS_PER_POINT: usize = 64;
/// The grid every view may have, whatever its point count: 512 × 512.
pub(super) const MIN_CELL_BOUND: usize = 512 * 512;

/// Which grid cell each input point fell in.
pub(super) enum Cells {
    /// Organized on the grid: point i is cell i.
    Identity,
    Projected(Vec<Option<usize>>),
}

/// Builds the depth grid and the map from input points to cells.
pub(super) fn to_grid(
    input: &ViewInput,
    params: &SegmentationParams,
) -> Result<(DepthGrid, Cells), Error> {
    let view = input.view;
    let n = input.points.len();
    if n == 0 {
        return Err(Error::Empty { view });
    }
    let pose = input.sensor_pose.to_homogeneous();
    if pose.iter().any(|c| !c.is_finite()) {
        return Err(Error::SensorPose { view });
    }
    if input.width.checked_mul(input.height) != Some(n) {
        return Err(Error::Dimensions {
            view,
            width: input.width,
            height: input.height,
            points: n,
        });
    }
    let finite = |p: &[f32; 3]| p.iter().all(|c| c.is_finite());
    let valid = input.points.iter().filter(|p| finite(p)).count();
    if valid < params.window * params.window {
        return Err(Error::TooFewPoints {
            view,
            valid,
            window: params.window,
        });
    }
    if input.height > 1 {
        if let Some(g) = organized_grid(input).or_else(|| pinhole_grid(input)) {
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
    let max = MAX_CELLS.min(MIN_CELL_BOUND.max(CELLS_PER_POINT * valid));
    if cells.is_nan() || cells > max as f64 {
        return Err(Error::TooLarge {
            view,
            extent,
            cells,
            resolution: s,
            max,
            points: valid,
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
pub(super) fn organized_grid(input: &ViewInput) -> Option<DepthGrid> {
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

/// An organized cloud seen through a pinhole: every point's x/z and y/z are its pixel's
/// normalised coordinates (u − cx)/fx and (v − cy)/fy, within half a pixel, fx and fy positive
/// (an optical frame: x right, y down, z forward). The intrinsics are fitted by least squares
/// over every point, so the cloud needs no CameraInfo. Then segmentation works in the camera's
/// own pixels.
pub(super) fn pinhole_grid(input: &ViewInput) -> Option<DepthGrid> {
    let (w, h) = (input.width, input.height);
    let pts = input.points;
    let ok = |p: &[f32; 3]| ok_point(p) && p[2] > 0.0;
    // s = x/z against u, and t = y/z against v: slope 1/f, intercept −c/f. Both axes in one
    // pass, row by row (no division of the index per point), on every fourth row of a tall
    // image: the fit only has to come within half a pixel, and every point is checked below.
    let (mut n, mut su, mut suu, mut sv, mut svv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut ss, mut sus, mut st, mut svt) = (0.0, 0.0, 0.0, 0.0);
    let every = if h >= 64 { 4 } else { 1 };
    for (v, row) in pts.chunks_exact(w).enumerate().step_by(every) {
        let v = v as f64;
        let (mut rn, mut ru, mut ruu, mut rs, mut rus, mut rt) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (u, p) in row.iter().enumerate().filter(|(_, p)| ok(p)) {
            let u = u as f64;
            let inv = 1.0 / p[2] as f64;
            let (s, t) = (p[0] as f64 * inv, p[1] as f64 * inv);
            rn += 1.0;
            ru += u;
            ruu += u * u;
            rs += s;
            rus += u * s;
            rt += t;
        }
        n += rn;
        su += ru;
        suu += ruu;
        ss += rs;
        sus += rus;
        sv += rn * v;
        svv += rn * v * v;
        st += rt;
        svt += rt * v;
    }
    let line = |sx: f64, sxx: f64, sy: f64, sxy: f64| -> Option<(f64, f64)> {
        let var = n * sxx - sx * sx;
        if n < 10.0 || var <= 0.0 {
            return None;
        }
        let slope = (n * sxy - sx * sy) / var;
        let intercept = (sy - slope * sx) / n;
        let f = 1.0 / slope;
        (f.is_finite() && (1.0..1e6).contains(&f)).then_some((f, -intercept * f))
    };
    let (fx, cx) = line(su, suu, ss, sus)?;
    let (fy, cy) = line(sv, svv, st, svt)?;
    // |x/z · f + c − u| < ½ as |x f + (c − u) z| < z/2 (z > 0): no division per point.
    let on_rays = pts.chunks_exact(w).enumerate().all(|(v, row)| {
        let cv = cy - v as f64;
        row.iter().enumerate().all(|(u, p)| {
            !ok_point(p) || {
                let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
                z > 0.0
                    && (x * fx + (cx - u as f64) * z).abs() < 0.5 * z
                    && (y * fy + cv * z).abs() < 0.5 * z
            }
        })
    });
    on_rays.then(|| {
        let depth = pts
            .iter()
            .map(|p| if ok_point(p) { p[2] as f64 } else { f64::NAN })
            .collect();
        let projection = Projection::Pinhole { fx, fy, cx, cy };
        DepthGrid::with_projection(w, h, projection, depth)
    })
}

pub(super) fn ok_point(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite())
}
