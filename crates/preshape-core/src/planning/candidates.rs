//! Candidate grasping sets (paper §2.1): the thumb on one feature and the fingers either both on
//! one other feature (a 2-feature set) or each on its own (a 3-feature set), wherever the thumb
//! feature and every finger feature oppose.

use crate::geometry::{horizontal_direction, V3};
use crate::surface::SurfacePatch;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Patch ids: the thumb's feature and one (2-feature set) or two (3-feature set) finger features.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct CandidateSet {
    /// The thumb's feature.
    pub thumb: u32,
    /// One feature (both fingers on it) or two (one each).
    pub fingers: Vec<u32>,
}

impl CandidateSet {
    /// 2 or 3.
    pub fn feature_count(&self) -> usize {
        1 + self.fingers.len()
    }
}

impl std::fmt::Display for CandidateSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let fingers: Vec<String> = self.fingers.iter().map(|i| i.to_string()).collect();
        write!(f, "thumb {} / fingers {}", self.thumb, fingers.join("+"))
    }
}

/// The angle between a finger feature's horizontal normal and the reversed thumb-feature normal:
/// 0 for antipodal faces. `None` when either normal is vertical.
pub fn opposition_angle(thumb: &SurfacePatch, finger: &SurfacePatch) -> Option<f64> {
    let nt = horizontal_direction(&thumb.normal)?;
    let nf = horizontal_direction(&finger.normal)?;
    Some((-nt).dot(&nf).clamp(-1.0, 1.0).acos())
}

/// Whether `finger` opposes `thumb` within `max_angle` (rad) in the aperture plane.
pub fn opposes(thumb: &SurfacePatch, finger: &SurfacePatch, max_angle: f64) -> bool {
    thumb.id != finger.id && opposition_angle(thumb, finger).is_some_and(|a| a <= max_angle)
}

/// Counts by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetCounts {
    /// Sets of a thumb feature and one finger feature.
    pub two_feature: usize,
    /// Sets of a thumb feature and two finger features.
    pub three_feature: usize,
}

/// Every candidate set over `features` (graspable patches): all 2-feature sets, then all
/// 3-feature sets, in patch order.
pub fn candidate_sets(features: &[&SurfacePatch], max_opposition_angle: f64) -> Vec<CandidateSet> {
    let mut two = Vec::new();
    let mut three = Vec::new();
    for t in features {
        let opposing: Vec<&&SurfacePatch> = features
            .iter()
            .filter(|f| opposes(t, f, max_opposition_angle))
            .collect();
        for f in &opposing {
            two.push(CandidateSet {
                thumb: t.id,
                fingers: vec![f.id],
            });
        }
        for (i, a) in opposing.iter().enumerate() {
            for b in &opposing[i + 1..] {
                three.push(CandidateSet {
                    thumb: t.id,
                    fingers: vec![a.id.min(b.id), a.id.max(b.id)],
                });
            }
        }
    }
    two.extend(three);
    two
}

/// How many sets of each size.
pub fn count(sets: &[CandidateSet]) -> SetCounts {
    SetCounts {
        two_feature: sets.iter().filter(|s| s.fingers.len() == 1).count(),
        three_feature: sets.iter().filter(|s| s.fingers.len() == 2).count(),
    }
}

/// The `n` sets of `sets` whose features face each other best across the grasp: for each, the
/// largest of the angles between the thumb feature's normal and the level line from the
/// fingers' features to it, and between each finger feature's normal and the reverse line
/// (the digits close along level lines: a normal that rises is a contact that slips) (0 for contacts pressing straight at one another), best first; ties keep
/// their order.
pub fn most_antipodal(
    sets: Vec<CandidateSet>,
    by_id: &HashMap<u32, &SurfacePatch>,
    n: usize,
) -> Vec<CandidateSet> {
    let mut scored: Vec<(f64, CandidateSet)> = sets
        .into_iter()
        .map(|s| (antipodal_angle(&s, by_id).unwrap_or(f64::INFINITY), s))
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    scored.truncate(n);
    scored.into_iter().map(|(_, s)| s).collect()
}

/// [`most_antipodal`]'s angle of one set; `None` when a feature is unknown or the features are
/// one above another.
fn antipodal_angle(set: &CandidateSet, by_id: &HashMap<u32, &SurfacePatch>) -> Option<f64> {
    let thumb = by_id.get(&set.thumb)?;
    let fingers: Vec<&&SurfacePatch> = set
        .fingers
        .iter()
        .map(|f| by_id.get(f))
        .collect::<Option<_>>()?;
    let mid = fingers
        .iter()
        .fold(V3::zeros(), |a, f| a + f.centroid.coords)
        / fingers.len() as f64;
    let across = horizontal_direction(&(mid - thumb.centroid.coords))?;
    let off = |normal: &V3, towards: V3| normal.dot(&towards).clamp(-1.0, 1.0).acos();
    Some(
        fingers
            .iter()
            .map(|f| off(&f.normal, across))
            .fold(off(&thumb.normal, -across), f64::max),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::P3;

    /// A 20 mm square face at `c`, upright, facing `n` (level).
    fn face(id: u32, c: P3, n: V3) -> SurfacePatch {
        let u = V3::z();
        let w = n.cross(&u) * 0.01;
        let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .map(|(a, b)| c + w * a + u * (0.01 * b))
            .to_vec();
        SurfacePatch::planar(id, 0, corners, n).unwrap()
    }

    #[test]
    fn faces_pressed_straight_at_each_other_come_first() {
        // Worked by hand, level frame: thumb face 1 at x = 0 facing −x; face 2 at x = 0.05
        // facing +x straight across (0°); face 3 at x = 0.05, 0.03 to the side, facing +x: the
        // line from 1 to 3 runs at atan(0.03 / 0.05) = 31° to both normals; face 4 facing
        // +x turned 60° about z, straight across: 60°.
        let turned = V3::new(60f64.to_radians().cos(), 60f64.to_radians().sin(), 0.0);
        let faces = [
            face(1, P3::origin(), -V3::x()),
            face(2, P3::new(0.05, 0.0, 0.0), V3::x()),
            face(3, P3::new(0.05, 0.03, 0.0), V3::x()),
            face(4, P3::new(0.05, 0.0, 0.0), turned),
        ];
        let by_id: HashMap<u32, &SurfacePatch> = faces.iter().map(|f| (f.id, f)).collect();
        let set = |t, f: &[u32]| CandidateSet {
            thumb: t,
            fingers: f.to_vec(),
        };
        let sets = vec![set(1, &[4]), set(1, &[3]), set(1, &[2]), set(1, &[3, 4])];
        let best = most_antipodal(sets.clone(), &by_id, 3);
        // {3, 4}: fingers' mid at y = 0.015, the line 16.7° off; face 4's normal 60° − 16.7°.
        assert_eq!(best, vec![set(1, &[2]), set(1, &[3]), set(1, &[3, 4])]);
        let angle = antipodal_angle(&set(1, &[3]), &by_id).unwrap();
        assert!((angle - (0.03f64 / 0.05).atan()).abs() < 1e-9, "{angle}");
        let angle = antipodal_angle(&set(1, &[3, 4]), &by_id).unwrap();
        let line = (0.015f64 / 0.05).atan();
        assert!(
            (angle - (60f64.to_radians() - line)).abs() < 1e-9,
            "{angle}"
        );
    }
}
