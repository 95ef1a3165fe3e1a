//! The whole pipeline on a set of views, as the node runs it on each pair: segmentation, the
//! objects, and planning with every validity check against everything measured. For a program
//! that has its own range data.

use crate::config::PlannerConfig;
use crate::error::Error;
use crate::geometry::P3;
use crate::objects::{ObjectParams, SceneObject, Selection};
use crate::obstacles::{obstacle_points, sight_of};
use crate::planning::collision::Obstacles;
use crate::planning::planner::{add_times, plan_objects, Plan};
use crate::planning::sight::Sight;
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
    let plan = plan_measured(&mut patches, &measured, &sight_of(views, &segs), cfg)?;
    Ok(ViewsPlan { patches, plan })
}

/// The objects among `measured` (every point with its patch, 0: none) and their plan, checked
/// against everything measured (when `planner.collision_checks`). An object whose patches give
/// no grasp is planned again on pieces of its measured surface (`objects.piece_radius`), which
/// join `patches` and the object. `patches` gain the sides `objects.hidden_faces` infers too.
pub fn plan_measured(
    patches: &mut Vec<SurfacePatch>,
    measured: &[(P3, u32)],
    sight: &Sight,
    cfg: &PlannerConfig,
) -> Result<Plan, Error> {
    let t = std::time::Instant::now();
    let mut objects = crate::objects::find(measured, patches, &cfg.objects);
    let t_objects = t.elapsed().as_secs_f64();
    if patches.is_empty() {
        return Ok(Plan::default());
    }
    let obstacles = cfg
        .planner
        .collision_checks
        .then(|| Obstacles::new(measured.iter().copied()).seen_through(sight.clone()));
    let mut plan = plan_objects(
        patches,
        &objects,
        obstacles.as_ref(),
        &cfg.hand,
        &cfg.planner,
        &cfg.objects,
    )?;
    // Pieces are checked against the points on them: without range data, none.
    if let Some(obstacles) = &obstacles {
        on_pieces(patches, &mut objects, measured, obstacles, cfg, &mut plan)?;
    }
    plan.timings.objects += t_objects;
    Ok(plan)
}

/// Each planned object without a grasp, planned on the pieces of its measured surface alone
/// (with the support and the walls); what they give joins `plan`.
fn on_pieces(
    patches: &mut Vec<SurfacePatch>,
    objects: &mut [SceneObject],
    measured: &[(P3, u32)],
    obstacles: &Obstacles,
    cfg: &PlannerConfig,
    plan: &mut Plan,
) -> Result<(), Error> {
    let bare: Vec<u32> = plan
        .planned_objects
        .iter()
        .copied()
        .filter(|&o| !plan.grasps.iter().any(|g| g.object == o))
        .collect();
    for o in bare {
        let Some(object) = objects.iter_mut().find(|x| x.id == o) else {
            continue;
        };
        let first = patches.iter().map(|p| p.id).max().unwrap_or(0) + 1;
        let t = std::time::Instant::now();
        let pieces = crate::objects::pieces(measured, patches, object, &cfg.objects, first);
        plan.timings.pieces += t.elapsed().as_secs_f64();
        if pieces.is_empty() {
            continue;
        }
        let ids: Vec<u32> = pieces.iter().map(|p| p.id).collect();
        // The pieces alone, with the support and the walls: the object's patches gave nothing.
        let mut own: Vec<SurfacePatch> = patches
            .iter()
            .filter(|p| p.support || p.wall)
            .cloned()
            .collect();
        own.extend(pieces.iter().cloned());
        let on = SceneObject {
            patches: ids.clone(),
            ..object.clone()
        };
        let choice = ObjectParams {
            selection: Selection::All,
            ..cfg.objects
        };
        let more = plan_objects(
            &own,
            std::slice::from_ref(&on),
            Some(obstacles),
            &cfg.hand,
            &cfg.planner,
            &choice,
        )?;
        plan.features
            .extend(more.features.into_iter().filter(|(id, _)| ids.contains(id)));
        plan.counts.two_feature += more.counts.two_feature;
        plan.counts.three_feature += more.counts.three_feature;
        plan.attempts.extend(more.attempts);
        plan.grasps.extend(more.grasps);
        add_times(&mut plan.timings, &more.timings);
        object.patches.extend(&ids);
        patches.extend(pieces);
    }
    plan.objects = objects.to_vec();
    plan.features.sort_by_key(|(id, _)| *id);
    plan.grasps.sort_by(|a, b| b.quality.total_cmp(&a.quality));
    Ok(())
}
