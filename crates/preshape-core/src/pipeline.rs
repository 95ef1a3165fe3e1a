//! The whole pipeline on a set of views, as the node runs it on each pair: segmentation, the
//! objects, and planning with every validity check against everything measured. For a program
//! that has its own range data.

use crate::config::PlannerConfig;
use crate::error::Error;
use crate::obstacles::obstacle_points;
use crate::planning::collision::Obstacles;
use crate::planning::planner::{plan_objects, Plan};
use crate::segmentation::{segment_views, SegmentationParams, ViewInput};
use crate::surface::SurfacePatch;

/// Every view's patches, split into objects, and their plan.
#[derive(Debug, Clone, Default)]
pub struct ViewsPlan {
    /// Every patch of every view (with the sides `objects.hidden_faces` inferred).
    pub patches: Vec<SurfacePatch>,
    /// The grasps, best first, with every attempt and the objects.
    pub plan: Plan,
}

/// Segments the views, splits their patches into objects and plans each selected object with
/// the whole hand checked against every measured point (when `planner.collision_checks`).
pub fn plan_views(
    views: &[ViewInput],
    seg: &SegmentationParams,
    cfg: &PlannerConfig,
) -> Result<ViewsPlan, Error> {
    let segs = segment_views(views, seg)?;
    let mut patches: Vec<SurfacePatch> = segs.iter().flat_map(|s| s.patches.clone()).collect();
    let measured = obstacle_points(views, &segs);
    let objects = crate::objects::find(&measured, &mut patches, &cfg.objects);
    if patches.is_empty() {
        return Ok(ViewsPlan::default());
    }
    let obstacles = cfg
        .planner
        .collision_checks
        .then(|| Obstacles::new(measured));
    let plan = plan_objects(
        &patches,
        &objects,
        obstacles.as_ref(),
        &cfg.hand,
        &cfg.planner,
        &cfg.objects,
    )?;
    Ok(ViewsPlan { patches, plan })
}
