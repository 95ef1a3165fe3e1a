//! The support (the table) among a view's patches.

use crate::geometry::V3;
use crate::surface::SurfacePatch;

/// Marks the support: planes facing up within `tilt`, at the lowest such height (within 5 mm),
/// whose total area is the largest of the horizontal planes' (the table, seen in pieces).
pub(super) fn mark_support(patches: &mut [SurfacePatch], tilt: f64) {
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
