//! One object whose top no view saw: looking under a shelf or past a tall neighbour, the views
//! may see only two of an object's sides, facing away from each other, with nothing measured
//! between them. The voxel split puts them in two objects (each a few millimetres thick); they
//! are one when they face away from each other across at most `objects.max_hidden_width` and
//! no measured point (the support's included) lies in the column between them: had there been
//! a gap, the views looking past the sides would have seen into it.

use crate::geometry::{P3, V3};
use crate::surface::SurfacePatch;
use std::collections::HashMap;

/// How far from the line between the two sides a measured point blocks the merge, m.
const COLUMN_RADIUS: f64 = 0.010;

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
/// above, from the support up to the taller patch's top).
fn nothing_between(a: &SurfacePatch, b: &SurfacePatch, points: &[(P3, u32)]) -> bool {
    let (p, q) = (a.centroid, b.centroid);
    let top = a
        .boundary
        .iter()
        .chain(&b.boundary)
        .map(|v| v.z)
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.005;
    let d = V3::new(q.x - p.x, q.y - p.y, 0.0);
    let len2 = d.norm_squared();
    if len2 < 1e-12 {
        return false;
    }
    !points.iter().any(|(x, id)| {
        if *id == a.id || *id == b.id || x.z > top {
            return false;
        }
        let w = V3::new(x.x - p.x, x.y - p.y, 0.0);
        let t = w.dot(&d) / len2;
        (0.1..=0.9).contains(&t) && (w - d * t).norm() <= COLUMN_RADIUS
    })
}
