//! One object whose top no view saw: looking under a shelf or past a tall neighbour, the views
//! may see only two of an object's sides, facing away from each other, with nothing measured
//! between them. The voxel split puts them in two objects (each a few millimetres thick); they
//! are one when they face away from each other across at most `objects.max_hidden_width` and
//! no measured point (the support's included) lies in the column between them: had there been
//! a gap, the views looking past the sides would have seen into it.

use crate::geometry::{P3, V3};
use crate::surface::SurfacePatch;
use std::collections::HashMap;

/// How far from the line between the two sides a measured point blocks the merge, m, at most:
/// no further than half the narrower side's width across that line, since beside a thin
/// object the table is seen right next to it.
const COLUMN_RADIUS: f64 = 0.010;

/// How far below the lower side's top a point in no patch may be the object's own top, m.
const TOP_BAND: f64 = 0.005;

/// Joins the components whose patches are back to back across an unseen gap: each component's
/// point indices and patch ids are appended to the one it joins (which keeps its index; the
/// joined one is left empty).
pub(super) fn merge(
    component_points: &mut [Vec<usize>],
    patches_of: &mut [Vec<u32>],
    points: &[(P3, u32)],
    patches: &[SurfacePatch],
    max_width: f64,
) {
    if max_width <= 0.0 {
        return;
    }
    let by_id: HashMap<u32, &SurfacePatch> = patches.iter().map(|p| (p.id, p)).collect();
    let n = patches_of.len();
    for a in 0..n {
        for b in a + 1..n {
            if patches_of[a].is_empty() || patches_of[b].is_empty() {
                continue;
            }
            let (sa, sb) = (sides(&patches_of[a], &by_id), sides(&patches_of[b], &by_id));
            let joined = sa.iter().any(|pa| {
                sb.iter()
                    .any(|pb| back_to_back(pa, pb, max_width) && nothing_between(pa, pb, points))
            });
            if joined {
                let (pts, ids) = (
                    std::mem::take(&mut component_points[b]),
                    std::mem::take(&mut patches_of[b]),
                );
                component_points[a].extend(pts);
                patches_of[a].extend(ids);
            }
        }
    }
}

/// A component's upright patches (its sides).
fn sides<'a>(ids: &[u32], by_id: &HashMap<u32, &'a SurfacePatch>) -> Vec<&'a SurfacePatch> {
    ids.iter()
        .filter_map(|id| by_id.get(id).copied())
        .filter(|p| !p.support && !p.wall && p.normal.z.abs() < 0.5)
        .collect()
}

/// Opposed (normals over 135° apart), each facing away from the other, at most `max_width`
/// apart.
fn back_to_back(a: &SurfacePatch, b: &SurfacePatch, max_width: f64) -> bool {
    let d: V3 = b.centroid - a.centroid;
    a.normal.dot(&b.normal) < -(45f64.to_radians().cos())
        && d.dot(&a.normal) < 0.0
        && d.dot(&b.normal) > 0.0
        && d.norm() <= max_width
}

/// No measured point of another patch (or of none) in the upright column along the segment
/// between the two patches' centroids (its middle 80%, within `COLUMN_RADIUS` of it seen from
/// above or half the narrower patch's width across it, from the support up to the taller
/// patch's top). Points in no patch within [`TOP_BAND`] below the lower side's top do not
/// count: they are where the object's own top was seen too little to make a patch.
fn nothing_between(a: &SurfacePatch, b: &SurfacePatch, points: &[(P3, u32)]) -> bool {
    let (p, q) = (a.centroid, b.centroid);
    let (top_a, top_b) = (a.z_range().1, b.z_range().1);
    let (top, own_top) = (top_a.max(top_b) + 0.005, top_a.min(top_b) - TOP_BAND);
    let d = V3::new(q.x - p.x, q.y - p.y, 0.0);
    let len2 = d.norm_squared();
    if len2 < 1e-12 {
        return false;
    }
    let across = V3::new(-d.y, d.x, 0.0).normalize();
    let half_width = |s: &SurfacePatch| {
        let (lo, hi) = s.extent_along(&across);
        (hi - lo) / 2.0
    };
    let radius = COLUMN_RADIUS.min(half_width(a)).min(half_width(b));
    !points.iter().any(|(x, id)| {
        let ignored = *id == a.id || *id == b.id || x.z > top || (*id == 0 && x.z >= own_top);
        let w = V3::new(x.x - p.x, x.y - p.y, 0.0);
        let t = w.dot(&d) / len2;
        !ignored && (0.1..=0.9).contains(&t) && (w - d * t).norm() <= radius
    })
}
