//! Seeds for region growing: the connected interiors of large same-type HK regions.

use super::derivatives::SurfaceType;
use super::grid::Lattice;
use super::SegmentationParams;

/// The pixels of each seed: connected interiors of large same-type regions, largest first.
pub(super) fn seeds(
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
pub(super) fn uniform_boxes(
    types: &[Option<SurfaceType>],
    w: usize,
    h: usize,
    e: usize,
) -> Vec<bool> {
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
pub(super) fn flood(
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
