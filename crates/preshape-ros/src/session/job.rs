//! One pair of striper views through the whole pipeline, messages in, messages out:
//! PointCloud2 + sensor poses → segmentation → planning → GraspPlan, MarkerArray and a labelled
//! cloud per view. Shared by `replay` and the node; no I/O here.

use crate::wire::convert::{self, PlanInputs};
use crate::wire::msgs::preshape_msgs::msg::GraspPlan;
use crate::wire::msgs::sensor_msgs::msg::PointCloud2;
use crate::wire::msgs::std_msgs::msg::Header;
use crate::wire::msgs::visualization_msgs::msg::MarkerArray;
use crate::wire::pointcloud::{self};
use crate::RosError;
use nalgebra::Isometry3;
use preshape_core::config::PlannerConfig;
use preshape_core::planning::planner::Plan;
use preshape_core::segmentation::{segment_views, SegmentationParams, ViewInput};
use preshape_core::surface::SurfacePatch;
use std::time::Instant;

/// What one pair of views becomes: the messages out and the plan they came from.
pub struct PairOutput {
    /// The plan, as published on `~/grasp_plan`.
    pub grasp_plan: GraspPlan,
    /// The markers, as published on `~/markers`.
    pub markers: MarkerArray,
    /// The input points with each one's patch id as `label`, per view.
    pub labels: Vec<PointCloud2>,
    /// The planner's own result.
    pub plan: Plan,
    /// Every patch of both views.
    pub patches: Vec<SurfacePatch>,
    /// Each stage's wall time, s, in pipeline order.
    pub timings: Vec<(&'static str, f64)>,
}

/// Plans from the clouds of the views (any number, usually two) with each cloud's sensor pose
/// in the planning frame.
pub fn plan_pair(
    clouds: &[(&PointCloud2, Isometry3<f64>)],
    planning_frame: &str,
    cfg: &PlannerConfig,
    seg: &SegmentationParams,
    max_points: u64,
) -> Result<PairOutput, RosError> {
    let t0 = Instant::now();
    let read = read_clouds(clouds, max_points)?;
    let t_decode = t0.elapsed().as_secs_f64();
    let inputs: Vec<ViewInput> = read
        .iter()
        .zip(clouds)
        .enumerate()
        .map(|(v, (r, (_, pose)))| ViewInput {
            view: v as u32,
            width: r.width,
            height: r.height,
            points: &r.points,
            sensor_pose: *pose,
        })
        .collect();
    let t1 = Instant::now();
    let segs = segment_views(&inputs, seg)?;
    let t_seg = t1.elapsed().as_secs_f64();
    let mut patches: Vec<SurfacePatch> = segs
        .iter()
        .flat_map(|s| s.patches.iter().cloned())
        .collect();
    let t2 = Instant::now();
    let measured = preshape_core::obstacle_points(&inputs, &segs);
    let sight = preshape_core::sight_of(&inputs, &segs);
    let plan = preshape_core::plan_measured(&mut patches, &measured, &sight, cfg)?;
    let t_plan = t2.elapsed().as_secs_f64();
    let mut timings = vec![("decode", t_decode), ("segmentation", t_seg)];
    timings.extend(plan.timings.named());
    timings.push(("planning", t_plan));
    let grasp_plan = convert::grasp_plan(
        &plan,
        &patches,
        &plan_inputs(clouds, planning_frame, &timings),
    );
    let header = Header {
        stamp: grasp_plan.header.stamp.clone(),
        frame_id: planning_frame.into(),
    };
    let markers = convert::markers(&plan, &patches, &cfg.hand, &header);
    let labels = read
        .iter()
        .zip(&segs)
        .zip(clouds)
        .map(|((r, s), (c, _))| {
            pointcloud::build(c.header.clone(), r.width, r.height, &r.points, &s.labels)
        })
        .collect();
    Ok(PairOutput {
        grasp_plan,
        markers,
        labels,
        plan,
        patches,
        timings,
    })
}

/// Every cloud's points, or the first cloud that cannot be read, by view and frame.
fn read_clouds(
    clouds: &[(&PointCloud2, Isometry3<f64>)],
    max_points: u64,
) -> Result<Vec<pointcloud::CloudPoints>, RosError> {
    clouds
        .iter()
        .enumerate()
        .map(|(view, (c, _))| {
            pointcloud::read(c, max_points).map_err(|source| RosError::Cloud {
                view,
                frame: c.header.frame_id.clone(),
                source,
            })
        })
        .collect()
}

/// What GraspPlan says of its inputs: frame, the clouds' stamps and frames, the timings.
fn plan_inputs<'a>(
    clouds: &[(&PointCloud2, Isometry3<f64>)],
    planning_frame: &'a str,
    timings: &[(&'static str, f64)],
) -> PlanInputs<'a> {
    PlanInputs {
        planning_frame,
        stamps: clouds.iter().map(|(c, _)| c.header.stamp.clone()).collect(),
        frames: clouds
            .iter()
            .map(|(c, _)| c.header.frame_id.clone())
            .collect(),
        timings: timings.to_vec(),
    }
}
