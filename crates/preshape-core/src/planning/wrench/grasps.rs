//! ε for planned grasps, and the ranking by it: their three contacts, with torques about the
//! object's measured centre scaled by its measured radius.

use super::epsilon::{epsilon_l1, WrenchContact, WrenchFrame};
use crate::config::PlannerParams;
use crate::geometry::P3;
use crate::planning::plan::PlannedGrasp;
use crate::surface::SurfacePatch;
use rayon::prelude::*;

/// The ε at which a grasp keeps half its paper quality in the ranking: a box grasp's thumb
/// against two fingers 30 mm apart has about 0.05 at μ 0.5 with 8 cone edges.
pub const EPSILON_HALF: f64 = 0.05;

/// A grasp's three contacts, as the wrench space takes them.
pub fn contacts_of(g: &PlannedGrasp) -> [WrenchContact; 3] {
    g.contacts.each_ref().map(|c| WrenchContact {
        point: c.point,
        normal: c.normal,
    })
}

/// The object the patches measure (all but the support and walls): the area-weighted mean of
/// their centroids, and the largest distance from it to a boundary point or `contacts`. `None`
/// without such a patch.
pub fn object_frame(patches: &[SurfacePatch], contacts: &[P3]) -> Option<WrenchFrame> {
    let object: Vec<&SurfacePatch> = patches.iter().filter(|p| !p.support && !p.wall).collect();
    let area: f64 = object.iter().map(|p| p.area).sum();
    if object.is_empty() || !area.is_finite() || area <= 0.0 {
        return None;
    }
    let sum = object
        .iter()
        .fold(P3::origin().coords, |s, p| s + p.centroid.coords * p.area);
    let origin = P3::from(sum / area);
    let radius = object
        .iter()
        .flat_map(|p| p.boundary.iter())
        .chain(contacts)
        .map(|q| (q - origin).norm())
        .fold(0.0, f64::max);
    (radius.is_finite() && radius > 0.0).then_some(WrenchFrame { origin, radius })
}

/// Sets each grasp's `epsilon` (L1, at `wrench_friction` with `cone_edges` edges) in the frame
/// of the object `patches` measure, the grasps at once on rayon's pool; with
/// `rank_by_epsilon`, scales each quality by ε / (ε + [`EPSILON_HALF`]) (0 without 3-D force
/// closure). Then sorts them best first, the paper's quality breaking ties.
pub fn rank(grasps: &mut Vec<PlannedGrasp>, patches: &[SurfacePatch], params: &PlannerParams) {
    let points: Vec<P3> = grasps
        .iter()
        .flat_map(|g| g.contacts.iter().map(|c| c.point))
        .collect();
    let frame = object_frame(patches, &points);
    grasps.par_iter_mut().for_each(|g| {
        g.epsilon = frame.and_then(|f| {
            epsilon_l1(
                &contacts_of(g),
                &f,
                params.wrench_friction,
                params.cone_edges,
            )
        });
    });
    let mut keyed: Vec<(f64, PlannedGrasp)> = grasps
        .drain(..)
        .map(|mut g| {
            let paper = g.quality;
            if params.rank_by_epsilon {
                // Not computed (never seen): ranked as if it had no closure.
                let e = g.epsilon.unwrap_or(0.0);
                g.quality *= e / (e + EPSILON_HALF);
            }
            (paper, g)
        })
        .collect();
    keyed.sort_by(|(pa, a), (pb, b)| b.quality.total_cmp(&a.quality).then(pb.total_cmp(pa)));
    grasps.extend(keyed.into_iter().map(|(_, g)| g));
}
