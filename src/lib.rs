//! Preshape: dextrous-hand precision grasps from range data, after Wren & Fisher, "Planning
//! dextrous hand precision grasps from range data, using preshaping and finger trajectories".
//!
//! The layers, core first (the core knows nothing of DDS, files or plotting):
//! - [`geometry`], [`config`], [`hand`]: vocabulary, parameters, the hand and its strategies;
//! - [`segmentation`]: range views → [`SurfacePatch`]es ([`surface`], the perception → planning
//!   boundary); [`objects`]: the patches above the support split into objects;
//! - planning: features → candidate sets → preshape → fitting → verification → quality, entered
//!   through [`plan`] and [`reclose`]; its stages are under [`details`];
//! - the shell: [`ros`] (messages, the node, the tools), [`bag`] (MCAP and replay), [`sim`] (the
//!   striper simulator), [`eval`] (segmentation scoring) and [`plot`].
//!
//! Units are SI throughout; the planning frame has z up (DESIGN.md §1).
//!
//! ```no_run
//! use preshape::{plan, segment_views, PlannerConfig, SegmentationParams, ViewInput};
//! # fn views() -> Vec<ViewInput<'static>> { vec![] }
//! let views: Vec<ViewInput> = views(); // organized or unorganized points, sensor pose
//! let segs = segment_views(&views, &SegmentationParams::default())?;
//! let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
//! let cfg = PlannerConfig::default();
//! let best = plan(&patches, &cfg.hand, &cfg.planner)?.grasps.into_iter().next();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

// The core.
pub mod config;
pub mod geometry;
pub mod hand;
pub mod objects;
mod planning;
pub mod segmentation;
pub mod surface;

// The shell.
pub mod bag;
pub mod eval;
pub mod files;
pub mod plot;
pub mod ros;
pub mod sim;

pub use config::{PlannerConfig, PlannerParams};
pub use hand::{Digit, HandModel, Strategy};
pub use planning::collision::Obstacles;
pub use planning::failure::Failure;
pub use planning::planner::{
    plan, plan_among, plan_objects, reclose, reclose_each, Plan, PlanAttempt, PlanError,
    PlannedGrasp,
};
pub use segmentation::{
    segment_view, segment_views, SegmentationError, SegmentationParams, ViewInput, ViewSegmentation,
};
pub use surface::SurfacePatch;

/// Everything the views measured, as obstacles for [`plan_among`]: every point with a return, in
/// the planning frame, labelled with its patch; the support's and the walls' points are left out
/// (the planner checks them as planes).
pub fn obstacles_of(views: &[ViewInput], segs: &[ViewSegmentation]) -> Obstacles {
    Obstacles::new(measured(views, segs))
}

/// The points [`obstacles_of`] indexes, with their patch ids (0: in no patch).
pub fn obstacle_points(views: &[ViewInput], segs: &[ViewSegmentation]) -> Vec<(geometry::P3, u32)> {
    measured(views, segs).collect()
}

fn measured<'a>(
    views: &'a [ViewInput],
    segs: &'a [ViewSegmentation],
) -> impl Iterator<Item = (geometry::P3, u32)> + 'a {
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
                let q = geometry::P3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                (v.sensor_pose * q, *l)
            })
    })
}

/// The planning stages one by one, for tests, benchmarks and anyone who wants a stage on its
/// own; [`plan`] runs them all.
pub mod details {
    pub use crate::planning::{
        candidates, failure, features, fitting, planner, preshape_choice, quality, verification,
    };
}
