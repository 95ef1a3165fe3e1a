//! The plan as MoveIt 2 consumes it: each planned grasp as `moveit_msgs/Grasp` (a GraspList
//! beside the GraspPlan), and a plan's outcome as a `MoveItErrorCodes` answer for the planning
//! service and action. Built from the published GraspPlan, so nothing is planned twice and the
//! two messages cannot disagree.

use crate::wire::msgs::geometry_msgs::msg::{Vector3, Vector3Stamped};
use crate::wire::msgs::moveit_msgs::msg::{Grasp, GripperTranslation, MoveItErrorCodes};
use crate::wire::msgs::preshape_msgs::msg::{GraspList, GraspPlan, PlannedGrasp, SurfacePatch};
use crate::wire::msgs::std_msgs::msg::Header;
use std::collections::BTreeMap;

/// The name an object goes by in moveit_msgs (`allowed_touch_objects`, the planning service's
/// `target.id`): `object_<id>`, the id of its preshape_msgs/SceneObject.
pub fn object_name(id: u32) -> String {
    format!("object_{id}")
}

/// The SceneObject id a moveit_msgs object name means (`object_<id>`), if it is one.
pub fn object_id(name: &str) -> Option<u32> {
    name.strip_prefix("object_")?
        .parse()
        .ok()
        .filter(|n| *n > 0)
}

/// What a Grasp says beyond the plan: how far to lift and the force limit (node parameters).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspExport {
    /// How far the hand lifts the object off its support after closing, m.
    pub retreat_distance: f64,
    /// The least lift that still counts, m.
    pub retreat_min_distance: f64,
    /// `Grasp.max_contact_force`, N (0: no limit, as MoveIt reads it).
    pub max_contact_force: f64,
    /// The object every grasp may touch (`allowed_touch_objects`): a goal's own name for its
    /// cloud's object; `None`: each grasp's object by [`object_name`].
    pub object_name: Option<String>,
}

impl Default for GraspExport {
    fn default() -> Self {
        GraspExport {
            retreat_distance: 0.10,
            retreat_min_distance: 0.02,
            max_contact_force: 0.0,
            object_name: None,
        }
    }
}

/// Every grasp of `plan` as moveit_msgs/Grasp, best first, with the plan's header.
pub fn grasp_list(plan: &GraspPlan, export: &GraspExport) -> GraspList {
    let up = support_normal(&plan.patches);
    GraspList {
        header: plan.header.clone(),
        grasps: plan
            .grasps
            .iter()
            .map(|g| grasp(g, &plan.header, up, export))
            .collect(),
    }
}

/// The support's outward normal in the planning frame (the first support plane; +z without
/// one): the way a lift clears the object off the table.
fn support_normal(patches: &[SurfacePatch]) -> [f64; 3] {
    patches
        .iter()
        .find(|p| p.support && p.r#type == SurfacePatch::TYPE_PLANE && p.parameters.len() >= 3)
        .map(|p| [p.parameters[0], p.parameters[1], p.parameters[2]])
        .filter(|n| (n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-6)
        .unwrap_or([0.0, 0.0, 1.0])
}

fn translation(header: &Header, v: [f64; 3], desired: f64, min: f64) -> GripperTranslation {
    GripperTranslation {
        direction: Vector3Stamped {
            header: header.clone(),
            vector: Vector3 {
                x: v[0],
                y: v[1],
                z: v[2],
            },
        },
        desired_distance: desired as f32,
        min_distance: min as f32,
    }
}

/// One grasp. The approach is the one the collision checks swept (along +z_palm, ending at the
/// preshape; any shorter final part of it is clear too, so half of it is the least that must be
/// feasible); placing retreats back along it; the retreat after grasping lifts along the
/// support's normal.
fn grasp(g: &PlannedGrasp, header: &Header, up: [f64; 3], export: &GraspExport) -> Grasp {
    let a = &g.approach_direction;
    let approach = [a.x, a.y, a.z];
    let back = [-a.x, -a.y, -a.z];
    let d = g.approach_distance;
    Grasp {
        id: g.id.clone(),
        pre_grasp_posture: g.pre_grasp_posture.clone(),
        grasp_posture: g.grasp_posture.clone(),
        grasp_pose: g.wrist_pose.clone(),
        grasp_quality: g.quality,
        pre_grasp_approach: translation(header, approach, d, d / 2.0),
        post_grasp_retreat: translation(
            header,
            up,
            export.retreat_distance,
            export.retreat_min_distance,
        ),
        post_place_retreat: translation(header, back, d, d / 2.0),
        max_contact_force: export.max_contact_force as f32,
        allowed_touch_objects: vec![export
            .object_name
            .clone()
            .unwrap_or_else(|| object_name(g.object))],
    }
}

/// What a planning request gets back: the grasps, and MoveIt's error code with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// Best first.
    pub grasps: Vec<Grasp>,
    /// SUCCESS with grasps; otherwise why not.
    pub error: MoveItErrorCodes,
    /// Each grasp's object (SceneObject id).
    pub grasp_objects: Vec<u32>,
    /// The plan's objects.
    pub objects: Vec<u32>,
}

fn code(val: i32, message: String) -> MoveItErrorCodes {
    MoveItErrorCodes {
        val,
        message,
        source: "preshape".into(),
    }
}

impl Answer {
    /// The answer of a plan: SUCCESS with its grasps, or PLANNING_FAILED saying why each
    /// candidate set failed (reasons counted, most frequent first).
    pub fn of_plan(plan: &GraspPlan, export: &GraspExport) -> Answer {
        let list = grasp_list(plan, export);
        if !list.grasps.is_empty() {
            let n = list.grasps.len();
            return Answer {
                grasps: list.grasps,
                error: code(MoveItErrorCodes::SUCCESS, format!("{n} grasps")),
                grasp_objects: plan.grasps.iter().map(|g| g.object).collect(),
                objects: plan.objects.iter().map(|o| o.id).collect(),
            };
        }
        Answer {
            objects: plan.objects.iter().map(|o| o.id).collect(),
            ..Answer::failed(MoveItErrorCodes::PLANNING_FAILED, no_grasp_reason(plan))
        }
    }

    /// This answer for a request that names object `id`: its grasps on that object only, or
    /// INVALID_OBJECT_NAME when the plan has no such object. A failure to plan stays that.
    pub fn for_object(&self, id: u32) -> Answer {
        let names = || {
            let n: Vec<String> = self.objects.iter().map(|&o| object_name(o)).collect();
            if n.is_empty() {
                "none".to_string()
            } else {
                n.join(", ")
            }
        };
        if !self.objects.contains(&id) {
            if self.error.val != MoveItErrorCodes::SUCCESS && self.objects.is_empty() {
                return self.clone();
            }
            return Answer {
                objects: self.objects.clone(),
                ..Answer::failed(
                    MoveItErrorCodes::INVALID_OBJECT_NAME,
                    format!(
                        "no {} in the plan: its objects are {}",
                        object_name(id),
                        names()
                    ),
                )
            };
        }
        let keep: Vec<usize> = (0..self.grasps.len())
            .filter(|&k| self.grasp_objects.get(k) == Some(&id))
            .collect();
        if keep.is_empty() {
            let why = if self.error.val == MoveItErrorCodes::SUCCESS {
                format!(
                    "no grasp on {}: the plan's grasps are on other objects",
                    object_name(id)
                )
            } else {
                self.error.message.clone()
            };
            return Answer {
                objects: self.objects.clone(),
                ..Answer::failed(MoveItErrorCodes::PLANNING_FAILED, why)
            };
        }
        Answer {
            grasps: keep.iter().map(|&k| self.grasps[k].clone()).collect(),
            error: code(
                MoveItErrorCodes::SUCCESS,
                format!("{} grasps on {}", keep.len(), object_name(id)),
            ),
            grasp_objects: vec![id; keep.len()],
            objects: self.objects.clone(),
        }
    }

    /// No grasps, with `val` and the reason.
    pub fn failed(val: i32, message: String) -> Answer {
        Answer {
            grasps: Vec::new(),
            error: code(val, message),
            grasp_objects: Vec::new(),
            objects: Vec::new(),
        }
    }
}

/// Why a plan has no grasp, in one line.
fn no_grasp_reason(plan: &GraspPlan) -> String {
    let graspable = plan.patches.iter().filter(|p| p.graspable).count();
    if plan.patches.is_empty() {
        return "no surface patches in the data".into();
    }
    if plan.attempts.is_empty() {
        return format!(
            "no candidate set: {} patches, {graspable} graspable features",
            plan.patches.len()
        );
    }
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for a in plan.attempts.iter().filter(|a| !a.success) {
        *counts.entry(a.failure_reason.as_str()).or_default() += 1;
    }
    let mut by: Vec<_> = counts.into_iter().collect();
    by.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let reasons: Vec<String> = by.iter().map(|(r, n)| format!("{n}× {r}")).collect();
    format!(
        "no attempt of {} succeeded: {}",
        plan.attempts.len(),
        reasons.join("; ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::geometry_msgs::msg::PoseStamped;
    use crate::wire::msgs::preshape_msgs::msg::PlanAttempt;

    fn plan_with(grasps: Vec<PlannedGrasp>) -> GraspPlan {
        GraspPlan {
            header: Header {
                frame_id: "world".into(),
                ..Default::default()
            },
            patches: vec![SurfacePatch {
                support: true,
                r#type: SurfacePatch::TYPE_PLANE,
                // A tilted support: the lift must follow it, not the frame's z.
                parameters: vec![0.0, 0.6, 0.8, 0.0],
                ..Default::default()
            }],
            grasps,
            ..Default::default()
        }
    }

    #[test]
    fn a_grasp_carries_the_checked_approach_and_lifts_along_the_support() {
        let g = PlannedGrasp {
            id: "g1".into(),
            quality: 0.7,
            approach_direction: Vector3 {
                x: 0.0,
                y: 0.0,
                z: -1.0,
            },
            approach_distance: 0.1,
            object: 2,
            wrist_pose: PoseStamped {
                header: Header {
                    frame_id: "world".into(),
                    ..Default::default()
                },
                ..Default::default()
            },
            ..Default::default()
        };
        let export = GraspExport {
            max_contact_force: 5.0,
            ..Default::default()
        };
        let list = grasp_list(&plan_with(vec![g]), &export);
        let m = &list.grasps[0];
        assert_eq!(m.id, "g1");
        assert_eq!(m.grasp_quality, 0.7);
        assert_eq!(m.grasp_pose.header.frame_id, "world");
        let a = &m.pre_grasp_approach;
        assert_eq!(a.direction.header.frame_id, "world");
        assert_eq!(
            (a.direction.vector.z, a.desired_distance, a.min_distance),
            (-1.0, 0.1, 0.05)
        );
        let p = &m.post_place_retreat.direction.vector;
        assert_eq!((p.x, p.y, p.z), (0.0, 0.0, 1.0));
        let r = &m.post_grasp_retreat;
        assert_eq!((r.direction.vector.y, r.direction.vector.z), (0.6, 0.8));
        assert_eq!((r.desired_distance, r.min_distance), (0.10, 0.02));
        assert_eq!(m.max_contact_force, 5.0);
        assert_eq!(m.allowed_touch_objects, vec!["object_2".to_string()]);
        let ok = Answer::of_plan(&plan_with(vec![PlannedGrasp::default()]), &export);
        assert_eq!(ok.error.val, MoveItErrorCodes::SUCCESS);
    }

    #[test]
    fn a_request_for_one_object_gets_its_grasps_only() {
        use crate::wire::msgs::preshape_msgs::msg::SceneObject;
        let on = |id: &str, object| PlannedGrasp {
            id: id.into(),
            object,
            ..Default::default()
        };
        let mut plan = plan_with(vec![on("a", 1), on("b", 2), on("c", 1)]);
        plan.objects = (1..=3)
            .map(|id| SceneObject {
                id,
                ..Default::default()
            })
            .collect();
        let all = Answer::of_plan(&plan, &GraspExport::default());
        let ids = |a: &Answer| a.grasps.iter().map(|g| g.id.clone()).collect::<Vec<_>>();
        assert_eq!(ids(&all), ["a", "b", "c"]);
        let one = all.for_object(1);
        assert_eq!(ids(&one), ["a", "c"]);
        assert!(one
            .grasps
            .iter()
            .all(|g| g.allowed_touch_objects == ["object_1"]));
        assert_eq!(ids(&all.for_object(2)), ["b"]);
        let none = all.for_object(3);
        assert_eq!(none.error.val, MoveItErrorCodes::PLANNING_FAILED);
        assert!(
            none.error.message.contains("object_3"),
            "{}",
            none.error.message
        );
        let missing = all.for_object(7);
        assert_eq!(missing.error.val, MoveItErrorCodes::INVALID_OBJECT_NAME);
        assert!(missing
            .error
            .message
            .contains("object_1, object_2, object_3"));
        assert_eq!(object_id("object_12"), Some(12));
        for bad in ["object_0", "object_", "object_-1", "box_1", "object_1x"] {
            assert_eq!(object_id(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_plan_without_grasps_fails_with_its_counted_reasons() {
        let mut plan = plan_with(vec![]);
        let attempt = |why: &str| PlanAttempt {
            failure_reason: why.into(),
            ..Default::default()
        };
        plan.attempts = vec![
            attempt("out of travel"),
            attempt("miss"),
            attempt("out of travel"),
        ];
        let a = Answer::of_plan(&plan, &GraspExport::default());
        assert!(a.grasps.is_empty());
        assert_eq!(a.error.val, MoveItErrorCodes::PLANNING_FAILED);
        assert_eq!(
            a.error.message,
            "no attempt of 3 succeeded: 2× out of travel; 1× miss"
        );
        plan.patches.clear();
        let a = Answer::of_plan(&plan, &GraspExport::default());
        assert_eq!(a.error.message, "no surface patches in the data");
    }
}
