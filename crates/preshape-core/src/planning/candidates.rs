//! Candidate grasping sets (paper §2.1): the thumb on one feature and the fingers either both on
//! one other feature (a 2-feature set) or each on its own (a 3-feature set), wherever the thumb
//! feature and every finger feature oppose.

use crate::geometry::horizontal_direction;
use crate::surface::SurfacePatch;
use serde::{Deserialize, Serialize};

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
