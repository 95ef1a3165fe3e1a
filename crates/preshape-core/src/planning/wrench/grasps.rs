//! ε for planned grasps: their three contacts, with torques about the object's measured centre
//! scaled by its measured radius.

use super::epsilon::{epsilon_l1, WrenchContact, WrenchFrame};
use crate::config::PlannerParams;
use crate::geometry::P3;
use crate::planning::plan::PlannedGrasp;
use crate::surface::SurfacePatch;
use rayon::prelude::*;

/// The object the patches measure (all but the support and walls): the area-weighted mean of
/// their centroids, and the largest distance from it to a boundary point or `contacts`. `None`
/// without such a patch.
pub fn object_frame(patches: &[SurfacePatch], contacts: &[P3]) -> Option<WrenchFrame> {
    let object: Vec<&SurfacePatch> = patches.iter().filter(|p| !p.support && !p.wall).collect();
    let area: f64 = object.iter().map(|p| p.area).sum();
    if object.is_empty() || area.is_nan() || area <= 0.0 {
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
/// of the object `patches` measure, the grasps at once on rayon's pool.
pub fn set_epsilons(grasps: &mut [PlannedGrasp], patches: &[SurfacePatch], params: &PlannerParams) {
    let points: Vec<P3> = grasps
        .iter()
        .flat_map(|g| g.contacts.iter().map(|c| c.point))
        .collect();
    let Some(frame) = object_frame(patches, &points) else {
        return;
    };
    grasps.par_iter_mut().for_each(|g| {
        let contacts: Vec<WrenchContact> = g
            .contacts
            .iter()
            .map(|c| WrenchContact {
                point: c.point,
                normal: c.normal,
            })
            .collect();
        g.epsilon = epsilon_l1(&contacts, &frame, params.wrench_friction, params.cone_edges);
    });
}
