//! The sides of a box that no view saw. One camera sees at most two sides of a box, 90° apart,
//! and no grasp has opposition on those (DESIGN.md §4). When everything measured on an object
//! is a box's — a flat top filling a rectangle and flat upright sides on that rectangle's edges,
//! nothing else — its unseen sides are taken to be the rest of that box: planes through the
//! top's measured far edges, down to the support. They are patches like any other, marked
//! `inferred`, with no points. Only asked for (`objects.hidden_faces`): a grasp on one rests on
//! the hypothesis, and the finger that reaches it moves where no sensor looked.

use super::scene_object::SceneObject;
use crate::geometry::{P3, V3};
use crate::surface::SurfacePatch;

/// A top's normal within this of the support's, a side's within this of horizontal.
const UPRIGHT_TOLERANCE_DEG: f64 = 5.0;
/// A side patch belongs to a face of the top's rectangle when its normal is within this of
/// the face's and its centroid this near the face's plane.
const FACE_ANGLE_DEG: f64 = 10.0;
const FACE_DISTANCE: f64 = 0.005;
/// The top must cover this much of the rectangle around it: a disc (a cylinder's top) covers
/// π/4, a triangle a half.
const TOP_FILL: f64 = 0.9;
/// Patches smaller than this share of the top's area are not evidence either way (slivers at
/// edges).
const SLIVER: f64 = 0.05;
/// An inferred side must be at least this long and high to be worth a patch.
const MIN_SIDE: f64 = 0.010;

/// Adds to `patches` the unseen sides of every box-like object in `objects`, ids from one
/// past the largest, each added to its object's patch list. Returns how many were added.
pub fn infer_hidden_faces(patches: &mut Vec<SurfacePatch>, objects: &mut [SceneObject]) -> usize {
    let Some(support) = patches.iter().find(|p| p.support).and_then(|p| p.plane()) else {
        return 0;
    };
    let up = support.normal.into_inner();
    let mut next = patches.iter().map(|p| p.id).max().unwrap_or(0) + 1;
    let mut added = 0;
    for o in objects.iter_mut() {
        let own: Vec<&SurfacePatch> = patches
            .iter()
            .filter(|p| !p.support && o.patches.contains(&p.id))
            .collect();
        let Some(sides) = box_sides(&own, up, support.offset) else {
            continue;
        };
        let mut new = Vec::new();
        for side in sides.iter().filter(|s| !s.seen) {
            if let Ok(p) = side.patch(next) {
                new.push(p);
                next += 1;
            }
        }
        for p in new {
            o.patches.push(p.id);
            patches.push(p);
            added += 1;
        }
        o.patches.sort_unstable();
    }
    added
}

/// One side of the box: its outward normal, its plane's offset along it, its horizontal
/// extent along `along` and its heights (along the support's normal), and whether a view saw
/// it.
struct Side {
    normal: V3,
    offset: f64,
    along: V3,
    span: (f64, f64),
    up: V3,
    heights: (f64, f64),
    view: u32,
    seen: bool,
}

impl Side {
    /// The side as a rectangle patch, marked inferred.
    fn patch(&self, id: u32) -> Result<SurfacePatch, crate::surface::PatchError> {
        let at =
            |s: f64, h: f64| P3::from(self.normal * self.offset + self.along * s + self.up * h);
        let (s0, s1) = self.span;
        let (h0, h1) = self.heights;
        let corners = vec![at(s0, h0), at(s1, h0), at(s1, h1), at(s0, h1)];
        let mut p = SurfacePatch::planar(id, self.view, corners, self.normal)?;
        p.inferred = true;
        Ok(p)
    }
}

/// The four sides of the box an object's patches describe, or None when they describe
/// anything else. `support_offset` is the support plane's `normal · p`.
fn box_sides(own: &[&SurfacePatch], up: V3, support_offset: f64) -> Option<[Side; 4]> {
    let upright = UPRIGHT_TOLERANCE_DEG.to_radians();
    let top = own
        .iter()
        .filter(|p| p.is_planar() && p.normal.dot(&up) > upright.cos())
        .max_by(|a, b| a.area.total_cmp(&b.area))?;
    let evidence: Vec<&&SurfacePatch> = own
        .iter()
        .filter(|p| p.id != top.id && p.area >= SLIVER * top.area)
        .collect();
    // Every other patch flat and upright: a box's side.
    let vertical = |p: &SurfacePatch| p.is_planar() && p.normal.dot(&up).abs() < upright.sin();
    if !evidence.iter().all(|p| vertical(p)) {
        return None;
    }
    // The box's axes: the largest side's normal, level; else the top's own outline's.
    let a = match evidence.iter().max_by(|x, y| x.area.total_cmp(&y.area)) {
        Some(s) => level(s.normal.into_inner(), up)?,
        None => outline_axis(top, up)?,
    };
    let b = up.cross(&a);
    let range = |d: &V3| {
        top.boundary
            .iter()
            .map(|q| q.coords.dot(d))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (a0, a1) = range(&a);
    let (b0, b1) = range(&b);
    if (a1 - a0) * (b1 - b0) * TOP_FILL > top.area {
        return None;
    }
    let heights = (support_offset, top.centroid.coords.dot(&up));
    if heights.1 - heights.0 < MIN_SIDE || a1 - a0 < MIN_SIDE || b1 - b0 < MIN_SIDE {
        return None;
    }
    let side = |normal: V3, offset: f64, along: V3, span: (f64, f64)| Side {
        normal,
        offset,
        along,
        span,
        up,
        heights,
        view: top.view,
        seen: false,
    };
    let mut sides = [
        side(a, a1, b, (b0, b1)),
        side(-a, -a0, b, (b0, b1)),
        side(b, b1, a, (a0, a1)),
        side(-b, -b0, a, (a0, a1)),
    ];
    // Each side patch must lie on one of the rectangle's sides, which it marks as seen.
    let near = FACE_ANGLE_DEG.to_radians().cos();
    for p in &evidence {
        let on = sides.iter_mut().find(|s| {
            p.normal.dot(&s.normal) > near
                && (p.centroid.coords.dot(&s.normal) - s.offset).abs() < FACE_DISTANCE
        })?;
        on.seen = true;
    }
    Some(sides)
}

/// `v` made perpendicular to `up` and unit, if it is not (nearly) along it.
fn level(v: V3, up: V3) -> Option<V3> {
    let h = v - up * v.dot(&up);
    (h.norm() > 1e-6).then(|| h.normalize())
}

/// The direction of the top outline's longest edge, level.
fn outline_axis(top: &SurfacePatch, up: V3) -> Option<V3> {
    let n = top.boundary.len();
    let (i, _) = (0..n)
        .map(|i| (i, (top.boundary[(i + 1) % n] - top.boundary[i]).norm()))
        .max_by(|x, y| x.1.total_cmp(&y.1))?;
    level(top.boundary[(i + 1) % n] - top.boundary[i], up)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::scene_object::OrientedBox;
    use nalgebra::Isometry3;

    fn rect(id: u32, corners: [[f64; 3]; 4], outward: [f64; 3]) -> SurfacePatch {
        SurfacePatch::planar(
            id,
            0,
            corners.iter().map(|c| P3::from(*c)).collect(),
            V3::from(outward),
        )
        .unwrap()
    }

    /// The table: a 0.6 m square support at z = 0.
    fn table_patch(id: u32, half: f64) -> SurfacePatch {
        let h = half;
        rect(
            id,
            [[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]],
            [0.0, 0.0, 1.0],
        )
        .as_support()
    }

    /// A 60 × 40 × 80 mm box centred on the origin, as one camera at −x, −y sees it: its top
    /// and its −x and −y sides.
    fn seen_box() -> Vec<SurfacePatch> {
        let (x, y, z) = (0.03, 0.02, 0.08);
        vec![
            table_patch(1, 0.3),
            rect(
                2,
                [[-x, -y, z], [x, -y, z], [x, y, z], [-x, y, z]],
                [0.0, 0.0, 1.0],
            ),
            rect(
                3,
                [[-x, -y, 0.0], [-x, y, 0.0], [-x, y, z], [-x, -y, z]],
                [-1.0, 0.0, 0.0],
            ),
            rect(
                4,
                [[-x, -y, 0.0], [x, -y, 0.0], [x, -y, z], [-x, -y, z]],
                [0.0, -1.0, 0.0],
            ),
        ]
    }

    fn object(patches: Vec<u32>) -> SceneObject {
        SceneObject {
            id: 1,
            patches,
            centroid: P3::origin(),
            bounding_box: OrientedBox {
                pose: Isometry3::identity(),
                size: V3::new(0.06, 0.04, 0.08),
            },
            point_count: 1000,
        }
    }

    #[test]
    fn a_box_seen_from_one_corner_gets_its_two_far_sides() {
        let mut patches = seen_box();
        let mut objects = [object(vec![2, 3, 4])];
        assert_eq!(infer_hidden_faces(&mut patches, &mut objects), 2);
        assert_eq!(objects[0].patches, vec![2, 3, 4, 5, 6]);
        let new: Vec<&SurfacePatch> = patches.iter().filter(|p| p.inferred).collect();
        // By hand: the +x side (x = 0.03, 40 × 80 mm) and the +y side (y = 0.02, 60 × 80 mm).
        let mut by_normal: Vec<(V3, f64, f64)> = new
            .iter()
            .map(|p| (p.normal.into_inner(), p.plane().unwrap().offset, p.area))
            .collect();
        by_normal.sort_by(|a, b| b.0.x.total_cmp(&a.0.x));
        assert!((by_normal[0].0 - V3::x()).norm() < 1e-9, "{by_normal:?}");
        assert!((by_normal[0].1 - 0.03).abs() < 1e-9 && (by_normal[0].2 - 0.0032).abs() < 1e-9);
        assert!((by_normal[1].0 - V3::y()).norm() < 1e-9, "{by_normal:?}");
        assert!((by_normal[1].1 - 0.02).abs() < 1e-9 && (by_normal[1].2 - 0.0048).abs() < 1e-9);
        assert!(new.iter().all(|p| p.point_count == 0 && !p.support));
    }

    #[test]
    fn anything_but_a_box_gets_nothing() {
        // A top that fills half its rectangle (a triangle: a prism standing on its end).
        let triangle = SurfacePatch::planar(
            2,
            0,
            vec![
                P3::new(-0.03, -0.02, 0.08),
                P3::new(0.03, -0.02, 0.08),
                P3::new(0.03, 0.02, 0.08),
            ],
            V3::z(),
        )
        .unwrap();
        let mut patches = vec![table_patch(1, 0.3), triangle];
        assert_eq!(infer_hidden_faces(&mut patches, &mut [object(vec![2])]), 0);
        // A sloping face beside the top.
        let mut sloped = seen_box();
        sloped[2] = rect(
            3,
            [
                [-0.03, -0.02, 0.0],
                [-0.03, 0.02, 0.0],
                [-0.02, 0.02, 0.08],
                [-0.02, -0.02, 0.08],
            ],
            [-1.0, 0.0, 0.1],
        );
        assert_eq!(
            infer_hidden_faces(&mut sloped, &mut [object(vec![2, 3, 4])]),
            0
        );
        // An upright face off the top's outline (something sticks out of the box).
        let mut off = seen_box();
        off[2] = rect(
            3,
            [
                [-0.05, -0.02, 0.0],
                [-0.05, 0.02, 0.0],
                [-0.05, 0.02, 0.08],
                [-0.05, -0.02, 0.08],
            ],
            [-1.0, 0.0, 0.0],
        );
        assert_eq!(
            infer_hidden_faces(&mut off, &mut [object(vec![2, 3, 4])]),
            0
        );
        // No support, nothing to stand the sides on.
        let mut floating: Vec<SurfacePatch> = seen_box().into_iter().skip(1).collect();
        assert_eq!(
            infer_hidden_faces(&mut floating, &mut [object(vec![2, 3, 4])]),
            0
        );
        // All four sides seen: nothing to add.
        let mut all = seen_box();
        all.push(rect(
            5,
            [
                [0.03, -0.02, 0.0],
                [0.03, 0.02, 0.0],
                [0.03, 0.02, 0.08],
                [0.03, -0.02, 0.08],
            ],
            [1.0, 0.0, 0.0],
        ));
        all.push(rect(
            6,
            [
                [-0.03, 0.02, 0.0],
                [0.03, 0.02, 0.0],
                [0.03, 0.02, 0.08],
                [-0.03, 0.02, 0.08],
            ],
            [0.0, 1.0, 0.0],
        ));
        assert_eq!(
            infer_hidden_faces(&mut all, &mut [object(vec![2, 3, 4, 5, 6])]),
            0
        );
    }
}
