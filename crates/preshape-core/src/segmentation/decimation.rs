//! A depth camera's view segmented coarse, its patches finished fine: the local fits, seeds and
//! region growing run on n × n blocks of pixels (a RealSense "decimation filter"), and their
//! regions come back to every pixel by the region's own surface, so patch boundaries and
//! labels are the camera's full resolution. A 640 × 480 camera's noise (1.5 mm at 0.5 m against
//! 0.8 mm pixels) asks for 15 × 15 derivative windows at full resolution; n² pixels averaged
//! halve the noise per doubling of n, and the windows shrink to 7 × 7 blocks.

use super::derivatives::{Normals, NO_BLOCK};
use super::fit::Model;
use super::flying::MAX_INCIDENCE_TAN;
use super::grid::{DepthGrid, Lattice, Projection};
use super::grow::Tolerance;

/// The grid of n × n blocks of a pinhole grid `g` (the last partial row and column of blocks
/// dropped). A block has a depth where at least three quarters of its pixels have one and no
/// two neighbours among them differ by more than a surface at 85° incidence gives (the flying
/// pixels' test: no depth step inside the block): their mean. Its pixel sees along the block's
/// central ray: fx/n, (cx − (n − 1)/2)/n.
pub(super) fn decimate(g: &DepthGrid, n: usize) -> DepthGrid {
    let Projection::Pinhole { fx, fy, cx, cy } = g.projection() else {
        unreachable!("only pinhole grids are decimated")
    };
    let (w, h) = (g.width() / n, g.height() / n);
    let (gw, z) = (g.width(), g.depth());
    let need = (3 * n * n).div_ceil(4);
    let mut depth = vec![f64::NAN; w * h];
    for by in 0..h {
        for bx in 0..w {
            let (mut count, mut sum, mut step) = (0, 0.0, 0.0f64);
            for y in by * n..(by + 1) * n {
                for x in bx * n..(bx + 1) * n {
                    let v = z[y * gw + x];
                    if !v.is_finite() {
                        continue;
                    }
                    count += 1;
                    sum += v;
                    // The steps to the right and below, inside the block.
                    if x + 1 < (bx + 1) * n {
                        step = step.max((z[y * gw + x + 1] - v).abs());
                    }
                    if y + 1 < (by + 1) * n {
                        step = step.max((z[(y + 1) * gw + x] - v).abs());
                    }
                }
            }
            if count >= need {
                let mean = sum / count as f64;
                // NaN steps (a missing neighbour) never win the max.
                if step <= MAX_INCIDENCE_TAN * mean / fx.min(fy) {
                    depth[by * w + bx] = mean;
                }
            }
        }
    }
    let centre = (n as f64 - 1.0) / 2.0;
    let projection = Projection::Pinhole {
        fx: fx / n as f64,
        fy: fy / n as f64,
        cx: (cx - centre) / n as f64,
        cy: (cy - centre) / n as f64,
    };
    DepthGrid::with_projection(w, h, projection, depth)
}

/// Every pixel of `g` joins, of the regions of its block and the eight around it (in the
/// n-decimated grid), the one whose surface it lies nearest along its ray, within `tau`; the
/// rest stay unclaimed for the fine fill. So a boundary between two regions falls where the
/// pixels say, not on the blocks' lattice. Each pixel takes the normal of a block of its region
/// (its own where it can): the index of that block, [`NO_BLOCK`] where none.
pub(super) fn refine(
    g: &DepthGrid,
    n: usize,
    coarse_width: usize,
    coarse_region: &[u32],
    coarse_normals: &Normals,
    models: &[Model],
    tau: Tolerance,
) -> (Vec<u32>, Vec<u32>) {
    let Projection::Pinhole { fx, fy, cx, cy } = g.projection() else {
        unreachable!("only pinhole grids are decimated")
    };
    let (w, h) = (g.width(), g.height());
    let cw = coarse_width.max(1);
    let ch = coarse_region.len() / cw;
    let mut region = vec![0u32; w * h];
    let mut normals = vec![NO_BLOCK; w * h];
    if ch == 0 {
        return (region, normals);
    }
    let uniform = uniform_blocks(coarse_region, cw, ch);
    // Each column's ray slope s; each row's is t.
    let s_of: Vec<f64> = (0..w).map(|x| (x as f64 - cx) / fx).collect();
    let depth = g.depth();
    for y in 0..h {
        let by = (y / n).min(ch - 1);
        let t = (y as f64 - cy) / fy;
        for (x, &s) in s_of.iter().enumerate() {
            let k = y * w + x;
            let z = depth[k];
            if !z.is_finite() {
                continue;
            }
            let bx = (x / n).min(cw - 1);
            let own = by * cw + bx;
            let (p, ray) = ([s * z, t * z, z], [s, t, 1.0]);
            let limit = tau.at(z);
            let one = uniform[own];
            if one != 0 {
                if models[one as usize].within(&p, &ray, limit) {
                    region[k] = one;
                    if coarse_normals.is_valid(own) {
                        normals[k] = own as u32;
                    }
                }
                continue;
            }
            // Where regions meet: the nearest surface among the blocks around.
            let near = (coarse_region, models, cw, ch);
            if let Some((r, c)) = nearest_region(near, bx, by, &p, &ray, limit) {
                region[k] = r;
                let c = if coarse_region[own] == r { own } else { c };
                if coarse_normals.is_valid(c) {
                    normals[k] = c as u32;
                }
            }
        }
    }
    (region, normals)
}

/// The blocks around block (bx, by), itself included, clipped to the cw × ch grid of blocks.
fn around(bx: usize, by: usize, cw: usize, ch: usize) -> impl Iterator<Item = usize> {
    let (x0, x1) = (bx.saturating_sub(1), (bx + 1).min(cw - 1));
    let (y0, y1) = (by.saturating_sub(1), (by + 1).min(ch - 1));
    (y0..=y1).flat_map(move |r| (x0..=x1).map(move |c| r * cw + c))
}

/// Each block's region where the blocks around are all in it (0 elsewhere): there a pixel has
/// that one candidate, and most pixels are there.
fn uniform_blocks(coarse_region: &[u32], cw: usize, ch: usize) -> Vec<u32> {
    (0..cw * ch)
        .map(|c| {
            let r = coarse_region[c];
            let all = r != 0 && around(c % cw, c / cw, cw, ch).all(|q| coarse_region[q] == r);
            if all {
                r
            } else {
                0
            }
        })
        .collect()
}

/// Of the regions of the blocks around (bx, by), the one whose surface lies nearest the point
/// along its ray, within `limit`, with the block it was found in.
fn nearest_region(
    (coarse_region, models, cw, ch): (&[u32], &[Model], usize, usize),
    bx: usize,
    by: usize,
    p: &[f64; 3],
    ray: &[f64; 3],
    limit: f64,
) -> Option<(u32, usize)> {
    let mut best: Option<(f64, u32, usize)> = None;
    for c in around(bx, by, cw, ch) {
        let r = coarse_region[c];
        if r == 0 || best.is_some_and(|(_, br, _)| br == r) {
            continue;
        }
        let res = models[r as usize].depth_residual(p, ray).abs();
        if res <= limit && best.is_none_or(|(b, _, _)| res < b) {
            best = Some((res, r, c));
        }
    }
    best.map(|(_, r, c)| (r, c))
}

/// Keeps each region's largest 4-connected piece and unclaims the rest: a pixel that joined a
/// neighbouring block's region across a crease may lie apart from it, and a patch is one piece.
/// Pieces are runs along rows joined to the runs they touch in the row above (union–find): a
/// few thousand runs rather than a flood over every pixel.
pub(super) fn keep_largest_pieces(region: &mut [u32], lattice: Lattice, regions: usize) {
    let w = lattice.width().max(1);
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    // Every run: its first pixel, its end (exclusive), its region; and its parent.
    let mut runs: Vec<(usize, usize, u32)> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut above = 0..0;
    for (y, row) in region.chunks(w).enumerate() {
        let this_row = runs.len();
        let mut a = above.start;
        let mut x = 0;
        while x < row.len() {
            let r = row[x];
            let mut e = x + 1;
            while e < row.len() && row[e] == r {
                e += 1;
            }
            if r != 0 {
                let i = runs.len();
                runs.push((y * w + x, y * w + e, r));
                parent.push(i);
                // The runs above that overlap columns [x, e), joined where their region is r.
                let col = |k: usize| k - (y - 1) * w;
                while a < above.end && col(runs[a].1) <= x {
                    a += 1;
                }
                let mut b = a;
                while b < above.end && col(runs[b].0) < e {
                    if runs[b].2 == r {
                        let (p, q) = (root(&mut parent, b), root(&mut parent, i));
                        parent[p.max(q)] = p.min(q);
                    }
                    b += 1;
                }
            }
            x = e;
        }
        above = this_row..runs.len();
    }
    let mut size = vec![0usize; runs.len()];
    for (i, &(from, to, _)) in runs.iter().enumerate() {
        let p = root(&mut parent, i);
        size[p] += to - from;
    }
    let mut largest = vec![usize::MAX; regions];
    for (i, &(_, _, r)) in runs.iter().enumerate() {
        let best = &mut largest[r as usize];
        if parent[i] == i && (*best == usize::MAX || size[i] > size[*best]) {
            *best = i;
        }
    }
    for (i, &(from, to, r)) in runs.iter().enumerate() {
        if root(&mut parent, i) != largest[r as usize] {
            region[from..to].fill(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pinhole(w: usize, h: usize, depth: Vec<f64>) -> DepthGrid {
        let p = Projection::Pinhole {
            fx: 600.0,
            fy: 500.0,
            cx: 300.5,
            cy: 250.0,
        };
        DepthGrid::with_projection(w, h, p, depth)
    }

    #[test]
    fn only_each_regions_largest_piece_stays() {
        // Region 1: a U (its arms joined by the bottom row) and a stray pixel; region 2: a
        // column of 3 and a pixel touching it only diagonally.
        #[rustfmt::skip]
        let mut region = vec![
            1, 0, 1, 0, 2,
            1, 0, 1, 2, 0,
            1, 1, 1, 2, 0,
            0, 0, 0, 2, 1,
        ];
        keep_largest_pieces(&mut region, Lattice::new(5, 4), 3);
        #[rustfmt::skip]
        let want = vec![
            1, 0, 1, 0, 0,
            1, 0, 1, 2, 0,
            1, 1, 1, 2, 0,
            0, 0, 0, 2, 0,
        ];
        assert_eq!(region, want);
    }

    #[test]
    fn a_block_sees_along_its_centre_and_keeps_no_step() {
        // A slope seen by a 600 × 500 px pinhole: every block's depth is its four pixels'
        // mean, and its ray the mean of theirs.
        let (w, h) = (40, 30);
        let depth: Vec<f64> = (0..w * h)
            .map(|k| 0.5 + 0.0004 * (k % w) as f64 + 0.0003 * (k / w) as f64)
            .collect();
        let g = pinhole(w, h, depth.clone());
        let d = decimate(&g, 2);
        assert_eq!((d.width(), d.height()), (20, 15));
        for k in 0..d.width() * d.height() {
            let (bx, by) = (k % 20, k / 20);
            let mean = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|(dx, dy)| depth[(2 * by + dy) * w + 2 * bx + dx])
                .sum::<f64>()
                / 4.0;
            assert!((d.depth()[k] - mean).abs() < 1e-12);
            // The block's ray is the mean of its pixels' rays: s of column 2 bx + 0.5.
            let (s, _) = d.coords(bx as f64, by as f64);
            let want = (2.0 * bx as f64 + 0.5 - 300.5) / 600.0;
            assert!((s - want).abs() < 1e-12, "{s} {want}");
        }
        // A 100 mm step inside a block, or two of its four pixels missing: no depth.
        let mut stepped = depth.clone();
        stepped[0] += 0.1;
        stepped[2 * w + 2] = f64::NAN;
        stepped[2 * w + 3] = f64::NAN;
        let d = decimate(&pinhole(w, h, stepped), 2);
        assert!(!d.valid(0) && !d.valid(20 + 1));
        assert!(d.valid(1) && d.valid(20));
        // One missing of four: the mean of the other three.
        let mut one = depth;
        one[0] = f64::NAN;
        let d = decimate(&pinhole(w, h, one.clone()), 2);
        assert!((d.depth()[0] - (one[1] + one[w] + one[w + 1]) / 3.0).abs() < 1e-12);
    }
}
