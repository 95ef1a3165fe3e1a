//! What a plan holds: the planned grasps with their trajectories and contacts, every attempt
//! with its result, the stages' times.

use crate::hand::{HandPosture, Preshape, Strategy};
use crate::objects::SceneObject;
use crate::planning::candidates::{CandidateSet, SetCounts};
use crate::planning::failure::Failure;
use crate::planning::features::FeatureVerdict;
use crate::planning::verification::DigitContact;
use nalgebra::Isometry3;

/// One point of a closure trajectory: every digit moves from its preshape value to its contact
/// value, linearly in its closure variable, over `fraction` ∈ [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryPoint {
    /// Where along the closure, 0 (preshape) to 1 (contact).
    pub fraction: f64,
    /// The hand's joint values there.
    pub posture: HandPosture,
}

/// A planned, verified grasp with everything the messages need.
#[derive(Debug, Clone)]
pub struct PlannedGrasp {
    /// e.g. `P1-t3-f5+6`.
    pub id: String,
    /// P1 or P2.
    pub strategy: Strategy,
    /// The candidate set it grasps.
    pub set: CandidateSet,
    /// finger_1's and finger_2's patches.
    pub finger_patches: [u32; 2],
    /// The palm frame's pose in the planning frame.
    pub wrist_pose: Isometry3<f64>,
    /// Thumb tip to the midpoint of the fingertips at the preshape, m.
    pub aperture: f64,
    /// The fingers' abduction α, rad.
    pub abduction: f64,
    /// The preshape: strategy, flexion parameter θ0 and abduction.
    pub preshape: Preshape,
    /// The preshape as joint values (one trajectory point).
    pub pre_grasp_posture: HandPosture,
    /// Preshape to contact; the last point is the contact posture.
    pub grasp_posture: Vec<TrajectoryPoint>,
    /// thumb, finger_1, finger_2.
    pub contacts: [DigitContact; 3],
    /// Variance of the projected preshape-to-contact distances from fitting, m².
    pub distance_variance: f64,
    /// The least friction coefficient for equilibrium of the three contacts in the aperture plane.
    pub min_friction_coefficient: f64,
    /// Ferrari–Canny ε (L1) of the three contacts in 3-D at `wrench_friction`, torques about
    /// the object's measured centre over its radius: 0 without force closure out of the
    /// aperture plane too ([`crate::planning::wrench`]); `None` where it could not be computed.
    pub epsilon: Option<f64>,
    /// RMS closure angle of the digits, rad.
    pub preshape_deviation: f64,
    /// Aperture-plane shift verification needed, m.
    pub height_shift: f64,
    /// Ranking score in [0, 1]; higher is better (0: no 3-D force closure, when ranked by ε).
    pub quality: f64,
    /// How far back along −z_palm the collision-checked approach starts, m; 0 where nothing
    /// was measured to check it against. The hand moves in along +z_palm.
    pub approach_distance: f64,
    /// The object grasped ([`plan_objects`]); 0 where the patches were not split into objects.
    pub object: u32,
}

impl PlannedGrasp {
    /// z_palm in the planning frame: the way the palm moves in, normal to the aperture plane.
    pub fn approach(&self) -> crate::geometry::V3 {
        self.wrist_pose.rotation * crate::geometry::V3::z()
    }

    /// The mean of the three contact points, on the aperture plane (where it is drawn).
    pub fn contact_centroid(&self) -> crate::geometry::P3 {
        let sum = self
            .contacts
            .iter()
            .fold(crate::geometry::V3::zeros(), |s, c| s + c.point.coords);
        crate::geometry::P3::from(sum / self.contacts.len() as f64)
    }
}

/// One candidate set tried with one strategy.
#[derive(Debug, Clone)]
pub struct PlanAttempt {
    /// The candidate set.
    pub set: CandidateSet,
    /// The strategy tried.
    pub strategy: Strategy,
    /// The approach it was tried from: the unit direction the palm moves (z_palm), planning
    /// frame; (0, 0, −1) top-down.
    pub approach: crate::geometry::V3,
    /// The grasp's id, or why it failed.
    pub result: Result<String, Failure>,
}

/// Everything the planner found for one set of patches.
#[derive(Debug, Clone, Default)]
pub struct Plan {
    /// Each patch's verdict as a graspable feature, by patch id.
    pub features: Vec<(u32, FeatureVerdict)>,
    /// How many two- and three-feature candidate sets there were.
    pub counts: SetCounts,
    /// Every candidate set × strategy, with its grasp or why it failed.
    pub attempts: Vec<PlanAttempt>,
    /// Best first.
    pub grasps: Vec<PlannedGrasp>,
    /// Wall time of each stage, summed over every set and strategy.
    pub timings: StageTimes,
    /// The objects the patches were split into ([`plan_objects`]; empty for [`plan_among`]).
    pub objects: Vec<SceneObject>,
    /// The ids of the objects planned, in `objects`.
    pub planned_objects: Vec<u32>,
}

impl Plan {
    /// How many candidate sets with `finger_features` finger features (1: the two-feature sets,
    /// 2: the three-feature sets) succeeded with P1 or P2.
    pub fn graspable_sets(&self, finger_features: usize) -> usize {
        self.attempts
            .iter()
            .filter(|a| a.set.fingers.len() == finger_features && a.result.is_ok())
            .map(|a| &a.set)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
    }
}

/// Seconds spent in each planning stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Finding the objects among the measured points (`plan_measured`).
    pub objects: f64,
    /// Fitting pieces of measured surface to objects without a grasp (`plan_measured`).
    pub pieces: f64,
    /// Graspable features.
    pub features: f64,
    /// Candidate sets.
    pub candidate_sets: f64,
    /// Preshape choice.
    pub preshape: f64,
    /// Fitting.
    pub fitting: f64,
    /// Verification.
    pub verification: f64,
    /// Friction, ranking and trajectories.
    pub quality: f64,
}

impl StageTimes {
    /// (stage name, seconds) in pipeline order.
    pub fn named(&self) -> [(&'static str, f64); 8] {
        [
            ("objects", self.objects),
            ("pieces", self.pieces),
            ("features", self.features),
            ("candidate_sets", self.candidate_sets),
            ("preshape", self.preshape),
            ("fitting", self.fitting),
            ("verification", self.verification),
            ("quality", self.quality),
        ]
    }
}
