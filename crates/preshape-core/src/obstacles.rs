//! Everything the views measured, as obstacles: the points with a return, in the planning frame,
//! labelled with their patch, less the support's and the walls' (the planner checks those as
//! planes).

use crate::planning::collision::Obstacles;
use crate::planning::sight::Sight;
use crate::segmentation::{ViewInput, ViewSegmentation};

/// Everything the views measured, as obstacles for [`plan_among`](crate::plan_among): every point with a return, in
/// the planning frame, labelled with its patch; the support's and the walls' points are left out
/// (the planner checks them as planes).
pub fn obstacles_of(views: &[ViewInput], segs: &[ViewSegmentation]) -> Obstacles {
    Obstacles::new(measured(views, segs)).seen_through(sight_of(views, segs))
}

/// What the organized views saw through: their depth grids with their sensor poses.
pub fn sight_of(views: &[ViewInput], segs: &[ViewSegmentation]) -> Sight {
    let grids = views
        .iter()
        .zip(segs)
        .filter_map(|(v, s)| Some((s.grid.clone()?, v.sensor_pose)));
    Sight::new(grids.collect())
}

/// The points [`obstacles_of`] indexes, with their patch ids (0: in no patch).
pub fn obstacle_points(
    views: &[ViewInput],
    segs: &[ViewSegmentation],
) -> Vec<(crate::geometry::P3, u32)> {
    measured(views, segs).collect()
}

fn measured<'a>(
    views: &'a [ViewInput],
    segs: &'a [ViewSegmentation],
) -> impl Iterator<Item = (crate::geometry::P3, u32)> + 'a {
    let ids = segs
        .iter()
        .flat_map(|s| s.patches.iter().map(|p| p.id as usize));
    let mut support = vec![false; ids.max().unwrap_or(0) + 1];
    for p in segs
        .iter()
        .flat_map(|s| &s.patches)
        .filter(|p| p.support || p.wall)
    {
        support[p.id as usize] = true;
    }
    views.iter().zip(segs).flat_map(move |(v, s)| {
        let support = support.clone();
        v.points
            .iter()
            .zip(&s.labels)
            .filter(move |(p, l)| {
                p[2].is_finite() && !support.get(**l as usize).copied().unwrap_or(false)
            })
            .map(move |(p, l)| {
                let q = crate::geometry::P3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                (v.sensor_pose * q, *l)
            })
    })
}
