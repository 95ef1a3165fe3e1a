//! Whole-hand collision checking against everything measured (beyond the paper, which had none:
//! "all the grasps planned are feasible" on its objects). Every link is a capsule, the palm a
//! box, and the measured points sit in an R*-tree, whose envelope queries fit capsules and boxes.
//!
//! A point is a collision when it lies inside a part's solid: within the link's radius of its
//! axis, or inside the palm box. Points between the 1 mm samples of a surface, and the noise of
//! each point, are covered by the clearance the grasp check keeps at the final posture.

use super::sight::Sight;
use crate::geometry::{segment_distance, P3, V3};
use crate::hand::Digit;
use nalgebra::Isometry3;
use nalgebra::Rotation3;
use rstar::{primitives::GeomWithData, RStarInsertionStrategy, RTree, RTreeParams, AABB};
use std::sync::Arc;

/// Points in f32: 0.06 µm steps at half a metre are far below the checks' millimetres, and the
/// tree builds faster and takes half the memory.
type Labelled = GeomWithData<[f32; 3], u32>;

/// Nodes of up to 32 entries, not rstar's default 6: measured on both views of the cuboid
/// (`cargo bench --bench obstacle_index`), with f32 points the bulk load takes a third of the
/// time and the capsule queries two thirds. The tree is built once a pair and never changed.
struct WideNodes;

impl RTreeParams for WideNodes {
    const MIN_SIZE: usize = 10;
    const MAX_SIZE: usize = 32;
    const REINSERTION_COUNT: usize = 10;
    type DefaultInsertionStrategy = RStarInsertionStrategy;
}

/// Everything measured, in the planning frame: every point of every view but the support's, with
/// its patch id (0: in no patch). The support is a plane the planner checks exactly. With the
/// views' grids ([`Obstacles::seen_through`]), also what they saw through.
pub struct Obstacles {
    tree: Arc<RTree<Labelled, WideNodes>>,
    /// This frame is the indexed points' turned by it ([`Obstacles::rotated`]): queries turn
    /// back, points found turn forward, and the index is built once.
    turn: Option<Rotation3<f64>>,
    sight: Sight,
}

/// A measured point a part of the hand ran into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The point, planning frame.
    pub point: P3,
    /// Its patch (0: in no patch).
    pub patch: u32,
}

/// One link of a digit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Link {
    /// Base to the middle joint.
    Proximal,
    /// Middle joint to the distal joint.
    Middle,
    /// Distal joint to the fingertip centre (the fingertip's capsule).
    Distal,
}

impl Link {
    /// The three links, base outwards.
    pub const ALL: [Link; 3] = [Link::Proximal, Link::Middle, Link::Distal];
}

/// A part of the hand's collision model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandPart {
    /// A digit's link.
    Link(Digit, Link),
    /// The palm box.
    Palm,
}

impl std::fmt::Display for HandPart {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            HandPart::Link(d, l) => write!(f, "{d} {} link", format!("{l:?}").to_lowercase()),
            HandPart::Palm => f.write_str("palm"),
        }
    }
}

/// The stage of a grasp at which a part collides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The hand at its preshape moving along +z_palm from `approach_distance` to the wrist pose.
    Approach,
    /// A digit closing from the preshape to its contact.
    Closure,
    /// The final posture, with `clearance` kept.
    Grasp,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Approach => "approach",
            Stage::Closure => "closure",
            Stage::Grasp => "grasp",
        })
    }
}

/// The box `lo`..`hi` in f32, widened by a micrometre so that rounding leaves no point out.
fn aabb(lo: P3, hi: P3) -> AABB<[f32; 3]> {
    let f = |p: P3, d: f64| [(p.x + d) as f32, (p.y + d) as f32, (p.z + d) as f32];
    AABB::from_corners(f(lo, -1e-6), f(hi, 1e-6))
}

fn p3(q: &[f32; 3]) -> P3 {
    P3::new(q[0] as f64, q[1] as f64, q[2] as f64)
}

/// Distance from `p` to the parallelogram `a`, `b`, `b + u`, `a + u`: the segment a–b swept
/// along `u`.
fn swept_segment_distance(p: &P3, a: &P3, b: &P3, u: &V3) -> f64 {
    if u.norm_squared() == 0.0 {
        return segment_distance(p, a, b);
    }
    let e = b - a;
    let n = e.cross(u);
    let nn = n.norm_squared();
    if nn > 1e-24 {
        // Inside the parallelogram's projection: the distance to its plane.
        let w = p - a;
        let g = [e.dot(&e), e.dot(u), u.dot(u)];
        let (we, wu) = (w.dot(&e), w.dot(u));
        let det = g[0] * g[2] - g[1] * g[1];
        let s = (we * g[2] - wu * g[1]) / det;
        let t = (wu * g[0] - we * g[1]) / det;
        if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
            return (w.dot(&n) / nn.sqrt()).abs();
        }
    }
    let (a2, b2) = (a + u, b + u);
    segment_distance(p, a, b)
        .min(segment_distance(p, &a2, &b2))
        .min(segment_distance(p, a, &a2))
        .min(segment_distance(p, b, &b2))
}

impl std::fmt::Debug for Obstacles {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "Obstacles({} points)", self.len())
    }
}

impl Obstacles {
    /// The measured points with their patch ids; non-finite points are left out.
    pub fn new(points: impl IntoIterator<Item = (P3, u32)>) -> Self {
        let pts: Vec<Labelled> = points
            .into_iter()
            .filter(|(p, _)| p.iter().all(|v| v.is_finite()))
            .map(|(p, l)| GeomWithData::new([p.x as f32, p.y as f32, p.z as f32], l))
            .collect();
        Obstacles {
            tree: Arc::new(RTree::bulk_load_with_params(pts)),
            turn: None,
            sight: Sight::default(),
        }
    }

    /// These obstacles with what the views saw through: the hand then keeps out of space no
    /// view saw free ([`crate::planning::sight`]).
    pub fn seen_through(mut self, sight: Sight) -> Self {
        self.sight = sight;
        self
    }

    /// What the views saw through (empty without [`Obstacles::seen_through`]).
    pub fn sight(&self) -> &Sight {
        &self.sight
    }

    /// The same points turned by `r` about the origin: a level frame's obstacles
    /// (`aperture.rs`).
    pub fn rotated(&self, r: &Rotation3<f64>) -> Obstacles {
        Obstacles {
            tree: self.tree.clone(),
            turn: Some(self.turn.map_or(*r, |t| r * t)),
            sight: self.sight.rotated(r),
        }
    }

    /// A point of this frame in the index's.
    fn back(&self, p: &P3) -> P3 {
        self.turn.map_or(*p, |t| t.inverse_transform_point(p))
    }

    /// A point of the index's frame in this one.
    fn fwd(&self, p: P3) -> P3 {
        self.turn.map_or(p, |t| t * p)
    }

    /// How many points there are.
    pub fn len(&self) -> usize {
        self.tree.size()
    }

    /// Whether nothing was measured.
    pub fn is_empty(&self) -> bool {
        self.tree.size() == 0
    }

    /// The points in the box `lo`..`hi` of the index's frame, with their patches.
    fn in_envelope(&self, lo: P3, hi: P3) -> impl Iterator<Item = (P3, u32)> + '_ {
        self.tree
            .locate_in_envelope(aabb(lo, hi))
            .map(|q| (p3(q.geom()), q.data))
    }

    /// The first point within `r` of the segment `a`–`b` swept along `u` that `ignore` (given
    /// the point and its patch) does not set aside.
    pub fn near_swept_segment(
        &self,
        a: &P3,
        b: &P3,
        u: &V3,
        r: f64,
        ignore: impl Fn(&P3, u32) -> bool,
    ) -> Option<Hit> {
        let (a, b, u) = (
            &self.back(a),
            &self.back(b),
            &self.turn.map_or(*u, |t| t.inverse() * u),
        );
        let (a2, b2) = (a + u, b + u);
        let pad = V3::repeat(r);
        let lo = a.inf(b).inf(&a2).inf(&b2) - pad;
        let hi = a.sup(b).sup(&a2).sup(&b2) + pad;
        // The distance to the parallelogram's plane bounds the distance to it from below: most
        // points are rejected by that alone.
        let n = (b - a).cross(u);
        let n = if n.norm_squared() > 1e-24 {
            n.normalize()
        } else {
            V3::zeros()
        };
        self.in_envelope(lo, hi)
            .filter(|(p, l)| (p - a).dot(&n).abs() < r && !ignore(&self.fwd(*p), *l))
            .find(|(p, _)| swept_segment_distance(p, a, b, u) < r)
            .map(|(point, patch)| Hit {
                point: self.fwd(point),
                patch,
            })
    }

    /// The first point inside the box `lo`..`hi` of the frame at `pose`, the box extended by
    /// `sweep` along the frame's −z (the palm box over an approach).
    pub fn in_box(&self, pose: &Isometry3<f64>, lo: &V3, hi: &V3, sweep: f64) -> Option<Hit> {
        self.in_box_where(pose, lo, hi, sweep, |_, _| false)
    }

    /// [`in_box`](Self::in_box) for the points that `ignore` (given the point, in this frame,
    /// and its patch) does not set aside.
    pub fn in_box_where(
        &self,
        pose: &Isometry3<f64>,
        lo: &V3,
        hi: &V3,
        sweep: f64,
        ignore: impl Fn(&P3, u32) -> bool,
    ) -> Option<Hit> {
        let pose = &match self.turn {
            Some(t) => Isometry3::from_parts(Default::default(), t.inverse().into()) * pose,
            None => *pose,
        };
        let lo = V3::new(lo.x, lo.y, lo.z - sweep);
        let corners: Vec<P3> = (0..8)
            .map(|k| {
                let c = V3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                pose * P3::from(c)
            })
            .collect();
        let (wlo, whi) = corners
            .iter()
            .fold((corners[0], corners[0]), |(a, b), c| (a.inf(c), b.sup(c)));
        self.in_envelope(wlo, whi)
            .find(|(p, l)| {
                let q = pose.inverse_transform_point(p);
                (0..3).all(|i| q[i] > lo[i] && q[i] < hi[i]) && !ignore(&self.fwd(*p), *l)
            })
            .map(|(point, patch)| Hit {
                point: self.fwd(point),
                patch,
            })
    }

    /// The points within `r` of `p`, of every patch.
    pub fn points_near(&self, p: &P3, r: f64) -> Vec<P3> {
        let (p, pad) = (self.back(p), V3::repeat(r));
        self.in_envelope(p - pad, p + pad)
            .filter(|(q, _)| (q - p).norm_squared() <= r * r)
            .map(|(q, _)| self.fwd(q))
            .collect()
    }

    /// How many points of patch `patch` lie within `r` of `p`.
    pub fn count_near(&self, p: &P3, r: f64, patch: u32) -> usize {
        self.count_near_where(p, r, |_, l| l == patch)
    }

    /// How many points within `r` of `p` `keep` (given the point and its patch) counts.
    pub fn count_near_where(&self, p: &P3, r: f64, keep: impl Fn(&P3, u32) -> bool) -> usize {
        let (p, pad) = (self.back(p), V3::repeat(r));
        self.in_envelope(p - pad, p + pad)
            .filter(|(q, l)| (q - p).norm_squared() <= r * r && keep(&self.fwd(*q), *l))
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swept_segment_distance_by_hand() {
        // The segment x ∈ [0, 1] at y = z = 0 swept 1 along y: the unit square in z = 0.
        let (a, b, u) = (P3::origin(), P3::new(1.0, 0.0, 0.0), V3::new(0.0, 1.0, 0.0));
        let d = |p: P3| swept_segment_distance(&p, &a, &b, &u);
        assert!((d(P3::new(0.5, 0.5, 0.3)) - 0.3).abs() < 1e-12);
        assert!((d(P3::new(0.5, 1.4, 0.0)) - 0.4).abs() < 1e-12);
        assert!((d(P3::new(2.0, 2.0, 0.0)) - 2f64.sqrt()).abs() < 1e-12);
        // No sweep: the segment.
        let z = V3::zeros();
        assert!((swept_segment_distance(&P3::new(0.5, 0.2, 0.0), &a, &b, &z) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn queries_find_what_is_near_and_only_that() {
        let pts: Vec<(P3, u32)> = (0..=20)
            .flat_map(|i| {
                (0..=20).map(move |j| (P3::new(i as f64 * 0.01, j as f64 * 0.01, 0.0), 7))
            })
            .chain([
                (P3::new(0.1, 0.1, 0.05), 3),
                (P3::new(f64::NAN, 0.0, 0.0), 1),
            ])
            .collect();
        let o = Obstacles::new(pts);
        assert_eq!(o.len(), 442);
        // A segment 4 mm above the plane, radius 5 mm: touches patch 7 unless it is ignored.
        let (a, b) = (P3::new(0.05, 0.05, 0.004), P3::new(0.15, 0.05, 0.004));
        let hit = o.near_swept_segment(&a, &b, &V3::zeros(), 0.005, |_, _| false);
        assert_eq!(hit.map(|h| h.patch), Some(7));
        assert!(o
            .near_swept_segment(&a, &b, &V3::zeros(), 0.005, |_, l| l == 7)
            .is_none());
        // Swept to (y, z) = (0.1, 0.05): through the lone point of patch 3.
        let up = V3::new(0.0, 0.05, 0.046);
        let hit = o
            .near_swept_segment(&a, &b, &up, 0.005, |_, l| l == 7)
            .unwrap();
        assert_eq!(hit.patch, 3);
        // A box around (0.1, 0.1, 0.05), in a frame turned 90° about z.
        let pose = Isometry3::new(
            V3::new(0.1, 0.1, 0.05),
            V3::z() * std::f64::consts::FRAC_PI_2,
        );
        let (lo, hi) = (V3::repeat(-0.002), V3::repeat(0.002));
        assert_eq!(o.in_box(&pose, &lo, &hi, 0.0).map(|h| h.patch), Some(3));
        let above = Isometry3::translation(0.1, 0.1, 0.08);
        assert!(o.in_box(&above, &lo, &hi, 0.0).is_none());
        // Swept 0.04 along −z from there, it reaches the point.
        assert_eq!(o.in_box(&above, &lo, &hi, 0.04).map(|h| h.patch), Some(3));
        assert_eq!(o.count_near(&P3::new(0.1, 0.1, 0.0), 0.0105, 7), 5);
    }

    /// The rotated obstacles (queries turned back into the index) answer as an index built
    /// from the turned points does, twice turned as well.
    #[test]
    fn rotated_obstacles_answer_as_turned_points_do() {
        let pts: Vec<(P3, u32)> = (0..400)
            .map(|k| {
                let f = k as f64;
                let p = P3::new((f * 0.37).sin(), (f * 0.71).cos(), (f * 0.13).sin()) * 0.05;
                (p, k % 5)
            })
            .collect();
        let (r1, r2) = (
            Rotation3::from_euler_angles(0.3, -0.8, 1.1),
            Rotation3::from_euler_angles(-1.2, 0.4, 0.2),
        );
        let turned = Obstacles::new(pts.clone()).rotated(&r1).rotated(&r2);
        let rebuilt = Obstacles::new(pts.iter().map(|(p, l)| (r2 * (r1 * p), *l)));
        for k in 0..60 {
            let f = k as f64;
            let a = P3::new((f * 1.3).sin(), (f * 0.9).cos(), (f * 2.1).sin()) * 0.04;
            let b = a + V3::new(0.02, -0.01, 0.015);
            let u = V3::new(0.0, 0.01, -0.02);
            let ignore = |p: &P3, l: u32| l == 2 && p.z > 0.0;
            let hit = |o: &Obstacles| o.near_swept_segment(&a, &b, &u, 0.006, ignore);
            match (hit(&turned), hit(&rebuilt)) {
                (Some(h), Some(g)) => {
                    // Either may find another point first; each is one within reach.
                    for hit in [h, g] {
                        assert!(swept_segment_distance(&hit.point, &a, &b, &u) < 0.006);
                    }
                }
                (h, g) => assert_eq!(h.is_some(), g.is_some()),
            }
            assert_eq!(
                turned.count_near(&a, 0.02, 3),
                rebuilt.count_near(&a, 0.02, 3)
            );
            let (mut near_t, mut near_r) =
                (turned.points_near(&a, 0.02), rebuilt.points_near(&a, 0.02));
            assert_eq!(near_t.len(), near_r.len());
            let key = |p: &P3| (p.x * 1e6).round() as i64;
            near_t.sort_by_key(key);
            near_r.sort_by_key(key);
            for (p, q) in near_t.iter().zip(&near_r) {
                assert!((p - q).norm() < 1e-6);
            }
            let pose = Isometry3::new(a.coords, V3::new(0.2, f * 0.1, -0.3));
            let (lo, hi) = (V3::new(-0.01, -0.006, -0.004), V3::new(0.01, 0.006, 0.0));
            let boxed = |o: &Obstacles| o.in_box(&pose, &lo, &hi, 0.02).is_some();
            assert_eq!(boxed(&turned), boxed(&rebuilt));
        }
    }
}
