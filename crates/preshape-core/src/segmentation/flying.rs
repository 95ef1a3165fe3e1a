//! Flying pixels: where a depth camera's pixel straddles a depth step (an object's silhouette
//! against the table), it reports a depth between the two surfaces, on neither. Those pixels
//! would seed nothing but still be claimed by the fill or bridge two patches, so they go before
//! segmentation, as PCL's shadow-point filter and the camera drivers' own filters do.

use super::grid::{DepthGrid, Projection};

/// The steepest incidence (between the ray and the surface normal) a real surface may be seen
/// at: a depth step between neighbouring pixels beyond what such a surface gives is a
/// discontinuity, not a surface.
pub(super) const MAX_INCIDENCE_TAN: f64 = 11.43; // tan 85°

/// The 8 neighbours of an interior pixel k of a grid `w` wide.
fn ring(k: usize, w: usize) -> [usize; 8] {
    [
        k - w - 1,
        k - w,
        k - w + 1,
        k - 1,
        k + 1,
        k + w - 1,
        k + w,
        k + w + 1,
    ]
}

/// Clears every flying pixel of a pinhole grid: one whose depth lies strictly between its two
/// neighbours along some image direction with a step to each steeper than a surface at 85°
/// incidence gives, or one with no neighbour within such a step. Decided on the depths as
/// given, so that clearing one pixel does not condemn the next. Returns how many went.
pub(super) fn reject_flying_pixels(g: &mut DepthGrid) -> usize {
    let (w, h) = (g.width(), g.height());
    if w < 3 || h < 3 {
        return 0;
    }
    let z = g.depth();
    // The step one pixel further along the ray's footprint (depth over focal length) a surface
    // at 85° gives, per metre of depth.
    let step_per_depth = match g.projection() {
        Projection::Pinhole { fx, fy, .. } => MAX_INCIDENCE_TAN / fx.min(fy),
        // A striper's range image has no mixed pixels to reject.
        Projection::Orthographic { .. } => return 0,
    };
    let mut flying = Vec::new();
    for y in 1..h - 1 {
        let (up, row, down) = (
            &z[(y - 1) * w..y * w],
            &z[y * w..(y + 1) * w],
            &z[(y + 1) * w..(y + 2) * w],
        );
        for x in 1..w - 1 {
            let zk = row[x];
            if !zk.is_finite() {
                continue;
            }
            let step = step_per_depth * zk;
            // The steps to the 8 neighbours, opposite ones side by side (NaN where there is
            // no return: every comparison with it is false, so it is neither near nor far).
            let d = [
                row[x - 1] - zk,
                row[x + 1] - zk,
                up[x] - zk,
                down[x] - zk,
                up[x - 1] - zk,
                down[x + 1] - zk,
                up[x + 1] - zk,
                down[x - 1] - zk,
            ];
            // Between: far from both neighbours along a direction, on opposite sides.
            let between = d
                .chunks_exact(2)
                .any(|p| p[0].abs() > step && p[1].abs() > step && p[0] * p[1] < 0.0);
            let alone = !d.iter().any(|s| s.abs() <= step);
            if between || alone {
                flying.push(y * w + x);
            }
        }
    }
    for &k in &flying {
        g.clear(k);
    }
    flying.len()
}

/// The grid with every small hole (a missing pixel with at least 6 of its 8 neighbours, all
/// within a surface's step of each other) given its neighbours' mean depth: for the local fits
/// only, whose windows must be complete. A camera's scattered dropouts (1% of pixels leaves 10%
/// of 15 × 15 windows complete) would otherwise take the derivatives of whole faces. The filled
/// pixels stay without a return for everything else.
pub(super) fn with_small_holes_filled(g: &DepthGrid) -> Option<DepthGrid> {
    let (w, h) = (g.width(), g.height());
    if w < 3 || h < 3 {
        return None;
    }
    let z = g.depth();
    let mut filled = z.to_vec();
    let mut any = false;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let k = y * w + x;
            if z[k].is_finite() {
                continue;
            }
            let (mut n, mut sum, mut lo, mut hi) = (0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
            for q in ring(k, w) {
                if z[q].is_finite() {
                    n += 1;
                    sum += z[q];
                    lo = lo.min(z[q]);
                    hi = hi.max(z[q]);
                }
            }
            if n < 6 {
                continue;
            }
            let mean = sum / n as f64;
            let step = match g.projection() {
                super::grid::Projection::Pinhole { fx, fy, .. } => {
                    MAX_INCIDENCE_TAN * mean / fx.min(fy)
                }
                super::grid::Projection::Orthographic { spacing, .. } => {
                    MAX_INCIDENCE_TAN * spacing
                }
            };
            if hi - lo <= 2.0 * step {
                filled[k] = mean;
                any = true;
            }
        }
    }
    any.then(|| DepthGrid::with_projection(w, h, g.projection(), filled))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segmentation::grid::Projection;

    fn pinhole(w: usize, h: usize, depth: Vec<f64>) -> DepthGrid {
        let p = Projection::Pinhole {
            fx: 600.0,
            fy: 600.0,
            cx: w as f64 / 2.0,
            cy: h as f64 / 2.0,
        };
        DepthGrid::with_projection(w, h, p, depth)
    }

    #[test]
    fn mixed_pixels_at_a_step_go_and_steep_surfaces_stay() {
        // Columns 0..10 at 0.45 m, 11..20 at 0.55 m, column 10 mixed at 0.50 m: a 100 mm step.
        // At 0.5 m and f = 600 a pixel spans 0.83 mm; 85° gives a 9.5 mm step.
        let (w, h) = (21, 5);
        let depth: Vec<f64> = (0..w * h)
            .map(|k| match k % w {
                0..=9 => 0.45,
                10 => 0.50,
                _ => 0.55,
            })
            .collect();
        let mut g = pinhole(w, h, depth);
        assert_eq!(
            reject_flying_pixels(&mut g),
            3,
            "the mixed column's inner rows"
        );
        assert!((1..4).all(|y| !g.valid(y * w + 10)));
        assert!((0..w * h).filter(|k| k % w != 10).all(|k| g.valid(k)));
        // A surface at 80° incidence steps 4.7 mm a pixel: a ramp, not a discontinuity.
        let ramp: Vec<f64> = (0..w * h).map(|k| 0.45 + (k % w) as f64 * 0.0047).collect();
        let mut g = pinhole(w, h, ramp);
        assert_eq!(reject_flying_pixels(&mut g), 0);
        // A lone return 50 mm in front of a wall.
        let mut lone = vec![0.5; w * h];
        lone[2 * w + 5] = 0.45;
        let mut g = pinhole(w, h, lone);
        assert_eq!(reject_flying_pixels(&mut g), 1);
        assert!(!g.valid(2 * w + 5));
    }
}
