//! The support (the table) and the walls among a view's patches.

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

/// How far above the support a wall's lowest measured point may be, m: the corner where it
/// meets the table is an edge margin, and objects in front hide some of its foot.
const WALL_REACH: f64 = 0.02;

/// Marks the walls: planes upright within `tilt`, whose lowest boundary point is within
/// [`WALL_REACH`] of the support, at least `min_width` wide and `min_height` tall above it (a
/// shelf's back, a wall, a bin's side). An object leaning against one stays an object: the wall
/// is not one of its faces. Without a support there are no walls.
pub(super) fn mark_walls(patches: &mut [SurfacePatch], tilt: f64, min_width: f64, min_height: f64) {
    let Some(support) = patches.iter().find(|p| p.support).and_then(|p| p.plane()) else {
        return;
    };
    let up = support.normal.into_inner();
    for p in patches.iter_mut() {
        if p.support || !p.is_planar() || p.normal.dot(&up).abs() > tilt.sin() {
            continue;
        }
        // Across the wall, level.
        let along = up.cross(&p.normal);
        if along.norm() < 1e-9 || p.boundary.is_empty() {
            continue;
        }
        let along = along.normalize();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut bottom, mut top) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in &p.boundary {
            let x = along.dot(&q.coords);
            let z = support.signed_distance(q);
            lo = lo.min(x);
            hi = hi.max(x);
            bottom = bottom.min(z);
            top = top.max(z);
        }
        if bottom <= WALL_REACH && hi - lo >= min_width && top >= min_height {
            p.wall = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::P3;

    fn rectangle(id: u32, corners: [P3; 4], normal: V3) -> SurfacePatch {
        SurfacePatch::planar(id, 0, corners.to_vec(), normal).unwrap()
    }

    /// A table, a 400 × 250 mm wall at y = 0.1 facing −y, and smaller or raised upright planes.
    #[test]
    fn a_large_upright_plane_on_the_support_is_a_wall_and_an_object_face_is_not() {
        let table = rectangle(
            1,
            [
                P3::new(-0.3, -0.3, 0.0),
                P3::new(0.3, -0.3, 0.0),
                P3::new(0.3, 0.1, 0.0),
                P3::new(-0.3, 0.1, 0.0),
            ],
            V3::z(),
        );
        let upright = |id, x0: f64, x1: f64, z0: f64, z1: f64, y: f64| {
            rectangle(
                id,
                [
                    P3::new(x0, y, z0),
                    P3::new(x1, y, z0),
                    P3::new(x1, y, z1),
                    P3::new(x0, y, z1),
                ],
                -V3::y(),
            )
        };
        let mut patches = vec![
            table,
            // The wall, its foot 5 mm up (an edge margin).
            upright(2, -0.2, 0.2, 0.005, 0.25, 0.1),
            // A box's face: 60 mm wide, 80 mm tall.
            upright(3, -0.03, 0.03, 0.0, 0.08, -0.02),
            // Wide and tall but hanging 50 mm above the table (a cupboard door).
            upright(4, -0.2, 0.2, 0.05, 0.30, 0.05),
            // Wide but low: a long box's side, 350 × 100 mm.
            upright(5, -0.175, 0.175, 0.0, 0.10, 0.0),
        ];
        mark_support(&mut patches, 10f64.to_radians());
        mark_walls(&mut patches, 10f64.to_radians(), 0.30, 0.20);
        let walls: Vec<u32> = patches.iter().filter(|p| p.wall).map(|p| p.id).collect();
        assert_eq!(walls, vec![2]);
        assert!(patches[0].support && !patches[0].wall);
        // No support, no walls.
        let mut alone = vec![upright(2, -0.2, 0.2, 0.005, 0.25, 0.1)];
        mark_walls(&mut alone, 10f64.to_radians(), 0.30, 0.20);
        assert!(!alone[0].wall);
    }
}
