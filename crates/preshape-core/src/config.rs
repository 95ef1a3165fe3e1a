//! Planner parameters. Every field has a default; unknown fields are rejected by name.
//! Loading from text lives here (pure); reading files is the shell's job.

use crate::error::Error;
use crate::hand::HandModel;
use crate::objects::ObjectParams;
use crate::param::ParamError;
use serde::{Deserialize, Serialize};

/// The finest friction cone ε is computed with (`cone_edges`): the hull's cost grows about as
/// the square of the wrenches (2.7 ms for a 12-edge grasp, benches/wrench).
pub const MAX_CONE_EDGES: usize = 16;

/// The planner's parameters (`config/planner.yaml`'s `planner:` section), SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerParams {
    /// Spacing of thumb-tip samples over the thumb feature, m (the striper's 1 mm grid).
    pub sampling_resolution: f64,
    /// The hand moves off the thumb feature's centre only to lower the distance variance by
    /// more than this, m².
    pub useful_decrease: f64,
    /// Smallest patch area a contact can use, m²: smaller patches are fragments, not faces.
    pub min_feature_area: f64,
    /// Narrowest patch a contact may use, m, besides the room every contact needs (twice
    /// `edge_margin + boundary_overshoot`). 0: only that room; the paper's fingertip rule is
    /// its diameter, 0.016 (`config/paper.yaml`).
    pub min_feature_width: f64,
    /// Largest angle between a feature's normal and the horizontal, rad: fingertips move in the
    /// (horizontal) aperture plane.
    pub max_normal_tilt: f64,
    /// Largest angle between a finger feature's horizontal normal and the reversed thumb feature
    /// normal for the two to oppose, rad.
    pub max_opposition_angle: f64,
    /// Grasps needing more friction than this fail.
    pub max_friction_coefficient: f64,
    /// Verification shifts the aperture plane down, then up, by up to this much, m.
    pub max_height_shift: f64,
    /// Step of those shifts, m (defaults to the sampling resolution when 0).
    pub height_shift_step: f64,
    /// Closure-variable step of the trajectory sweep before refinement, rad.
    pub sweep_step: f64,
    /// Points in each sampled closure trajectory (preshape to contact, inclusive).
    pub trajectory_points: usize,
    /// The approach checked for collisions: the hand at its preshape moving along +z_palm
    /// from this far back to the wrist pose, m.
    pub approach_distance: f64,
    /// On the approach every link and the palm keep this from everything measured above the
    /// table's noise band, m: room for the arm's positioning error on the way in.
    pub approach_clearance: f64,
    /// At the final posture nothing but a contacting distal link may come this close to the
    /// data, m (covers the gaps between measured points and their noise).
    pub clearance: f64,
    /// How far a digit may close past its contact when the hand squeezes, m: no link of a
    /// closing digit comes this close to the support plane or a wall, from the preshape to the
    /// contact, so the squeeze cannot drive it into them.
    pub squeeze_travel: f64,
    /// Every contact at least this far from its face's true edges, in the face's plane, m: room
    /// for the hand's positioning error.
    pub edge_margin: f64,
    /// How far a segmented boundary may reach past the face's true edge, m (measured:
    /// docs/VALIDITY.md). Contacts keep `edge_margin` plus this inside the segmented boundary, so that
    /// `edge_margin` holds from the true edge.
    pub boundary_overshoot: f64,
    /// A contact needs this many measured points of its own patch within `contact_footprint`.
    pub min_contact_points: usize,
    /// Radius around a contact in which its patch's points back it, m.
    pub contact_footprint: f64,
    /// Largest tilt of a contact's fitted surface against the measured points within
    /// `contact_footprint`, rad (beyond what their noise allows): a surface fitted over a
    /// free-form region can be wrong at the contact where the data is not.
    pub max_normal_error: f64,
    /// Fitted thumb positions tried, best first, when a better one's grasp collides.
    pub fit_candidates: usize,
    /// Check every grasp against the range data (approach, closure, final posture, contacts
    /// backed by points). Off, with `edge_margin` and `boundary_overshoot` 0, the planner makes
    /// the paper's assumptions: no collision checking and exact positioning.
    pub collision_checks: bool,
    /// Where the abduction the finger features' normals ask for leaves a finger off its patch
    /// (or out of reach), try others, nearest first (issue 16). Off: the paper's abduction only.
    pub accessible_abduction: bool,
    /// Aperture planes besides the support's (issue 16): this many side approaches around
    /// each object, the palm upright and moving level towards it, evenly spaced from its
    /// largest upright face's normal. 0: top-down only (the paper's).
    pub side_approaches: usize,
    /// Aperture planes through the axis of each lying (not upright) convex cylinder patch: this
    /// many tilts from vertical on either side, ±90°·k/(N+1) for k = 1..N, z_palm normal to
    /// the axis (top-down is tilt 0; upright cylinders' planes through the axis are the side
    /// approaches'). 0: none.
    pub axis_tilts: usize,
    /// Only approaches (the direction the palm moves, z_palm) within `approach_cone` of this
    /// direction, planning frame, are planned: what the arm can reach.
    pub approach_axis: [f64; 3],
    /// Half-angle of that cone, rad (π: any approach; 0: `approach_axis` is the one approach,
    /// a fixed aperture plane normal to it).
    pub approach_cone: f64,
    /// A side or tilted grasp's quality is multiplied by this in the ranking (1: no preference;
    /// below 1 prefers top-down grasps, above 1 the others).
    pub side_weight: f64,
    /// The Coulomb friction coefficient the contacts can count on, for each grasp's 3-D
    /// Ferrari–Canny ε (planning/wrench).
    pub wrench_friction: f64,
    /// Edges of each contact's linearised friction cone for ε, 3 to 16: the pyramid lies inside
    /// the cone of `wrench_friction` and holds that of `wrench_friction`·cos(π/edges) (4: 0.707
    /// of it, 8: 0.924). 4 costs under 1 ms a pair; 8 adds 6–12 ms (docs/PERFORMANCE.md).
    pub cone_edges: usize,
    /// Rank by what holds: each grasp's quality is scaled by ε / (ε + 0.05), so a grasp
    /// without 3-D force closure at `wrench_friction` has quality 0 and comes last. Off: the
    /// paper's ranking (μ in the aperture plane, fitting variance, closure angle).
    pub rank_by_epsilon: bool,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            sampling_resolution: 0.001,
            useful_decrease: 1e-6,
            // About 7 × 7 mm: room for a contact with its 3 mm margin all round (the paper's
            // 16 × 16 mm, a fingertip's area, is in config/paper.yaml).
            min_feature_area: 5e-5,
            min_feature_width: 0.0,
            max_normal_tilt: 30f64.to_radians(),
            max_opposition_angle: 75f64.to_radians(),
            max_friction_coefficient: 1.0,
            max_height_shift: 0.02,
            height_shift_step: 0.0,
            sweep_step: 0.5f64.to_radians(),
            trajectory_points: 11,
            approach_distance: 0.10,
            approach_clearance: 0.001,
            clearance: 0.001,
            squeeze_travel: 0.001,
            edge_margin: 0.00175,
            boundary_overshoot: 0.00125,
            min_contact_points: 3,
            contact_footprint: 0.004,
            max_normal_error: 2.5f64.to_radians(),
            fit_candidates: 8,
            collision_checks: true,
            accessible_abduction: true,
            side_approaches: 4,
            axis_tilts: 1,
            approach_axis: [0.0, 0.0, -1.0],
            approach_cone: std::f64::consts::PI,
            side_weight: 1.0,
            wrench_friction: 0.5,
            cone_edges: 4,
            rank_by_epsilon: true,
        }
    }
}

/// A `planner:` parameter's check.
fn check(name: &'static str, value: f64, ok: bool, why: &'static str) -> Result<(), ParamError> {
    ParamError::check("planner", name, value, ok, why)
}

impl PlannerParams {
    /// How far inside its segmented boundary a contact must be: `edge_margin` from the true
    /// edge, which may lie `boundary_overshoot` inside the segmented one.
    pub fn contact_margin(&self) -> f64 {
        self.edge_margin + self.boundary_overshoot
    }

    /// Checks every parameter's range (values that would exhaust time or memory too).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_search()?;
        self.validate_verification()?;
        self.validate_approaches()
    }

    /// The fitting search: sampling, feature and opposition limits, friction, height shifts.
    fn validate_search(&self) -> Result<(), ParamError> {
        let p = self;
        check(
            "sampling_resolution",
            p.sampling_resolution,
            // A tenth of the striper's 1 mm grid: finer only costs time and memory (1e-5 m took
            // 7 s and 1.4 GB to plan the cuboid; a large feature would exhaust memory).
            p.sampling_resolution >= 1e-4,
            "must be at least 1e-4 m",
        )?;
        check(
            "useful_decrease",
            p.useful_decrease,
            p.useful_decrease >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "min_feature_area",
            p.min_feature_area,
            p.min_feature_area >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "max_normal_tilt",
            p.max_normal_tilt,
            (0.0..std::f64::consts::FRAC_PI_2).contains(&p.max_normal_tilt),
            "must lie in [0, π/2)",
        )?;
        check(
            "max_opposition_angle",
            p.max_opposition_angle,
            (0.0..std::f64::consts::FRAC_PI_2).contains(&p.max_opposition_angle),
            "must lie in [0, π/2)",
        )?;
        check(
            "max_friction_coefficient",
            p.max_friction_coefficient,
            p.max_friction_coefficient >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "max_height_shift",
            p.max_height_shift,
            p.max_height_shift >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "height_shift_step",
            p.height_shift_step,
            p.height_shift_step == 0.0 || p.height_shift_step >= 1e-5,
            "must be 0 (the sampling resolution) or at least 1e-5 m",
        )?;
        // Verification sweeps every shift: bound their number (41 by default).
        check(
            "max_height_shift",
            p.max_height_shift,
            p.max_height_shift <= 1000.0 * p.shift_step(),
            "must be at most 1000 height-shift steps (height_shift_step, or sampling_resolution when that is 0)",
        )?;
        Ok(())
    }

    /// The verification: sweep step, trajectory points, distances and contact support.
    fn validate_verification(&self) -> Result<(), ParamError> {
        let p = self;
        check(
            "sweep_step",
            p.sweep_step,
            p.sweep_step > 1e-5 && p.sweep_step < 0.2,
            "must lie in (1e-5, 0.2) rad",
        )?;
        check(
            "trajectory_points",
            p.trajectory_points as f64,
            (2..=1000).contains(&p.trajectory_points),
            "must lie in [2, 1000]",
        )?;
        for (name, v, max) in [
            ("approach_distance", p.approach_distance, 1.0),
            ("clearance", p.clearance, 0.05),
            ("approach_clearance", p.approach_clearance, 0.05),
            ("squeeze_travel", p.squeeze_travel, 0.02),
            ("edge_margin", p.edge_margin, 0.05),
            ("boundary_overshoot", p.boundary_overshoot, 0.05),
            ("contact_footprint", p.contact_footprint, 0.05),
        ] {
            check(
                name,
                v,
                v.is_finite() && (0.0..=max).contains(&v),
                "must lie in [0, limit] m (1 m for approach_distance, 5 cm otherwise)",
            )?;
        }
        check(
            "min_feature_width",
            p.min_feature_width,
            p.min_feature_width.is_finite() && (0.0..=0.2).contains(&p.min_feature_width),
            "must lie in [0, 0.2] m",
        )?;
        check(
            "max_normal_error",
            p.max_normal_error,
            p.max_normal_error > 0.0 && p.max_normal_error <= std::f64::consts::FRAC_PI_2,
            "must lie in (0, π/2] rad",
        )?;
        check(
            "min_contact_points",
            p.min_contact_points as f64,
            p.min_contact_points <= 10_000,
            "must be at most 10000",
        )?;
        check(
            "fit_candidates",
            p.fit_candidates as f64,
            (1..=1000).contains(&p.fit_candidates),
            "must lie in [1, 1000]",
        )?;
        Ok(())
    }

    /// The approaches: side approaches, axis tilts, the approach cone and the side weight.
    fn validate_approaches(&self) -> Result<(), ParamError> {
        let p = self;
        check(
            "side_approaches",
            p.side_approaches as f64,
            p.side_approaches <= 16,
            "must lie in [0, 16]",
        )?;
        check(
            "axis_tilts",
            p.axis_tilts as f64,
            p.axis_tilts <= 8,
            "must lie in [0, 8]",
        )?;
        let axis = nalgebra::Vector3::from(p.approach_axis);
        for v in p.approach_axis {
            check(
                "approach_axis",
                v,
                axis.norm() > 1e-9,
                "must be a finite, non-zero vector",
            )?;
        }
        check(
            "approach_cone",
            p.approach_cone,
            (0.0..=std::f64::consts::PI).contains(&p.approach_cone),
            "must lie in [0, π] rad",
        )?;
        check(
            "side_weight",
            p.side_weight,
            p.side_weight > 0.0 && p.side_weight <= 10.0,
            "must lie in (0, 10]",
        )?;
        check(
            "wrench_friction",
            p.wrench_friction,
            (0.0..=3.0).contains(&p.wrench_friction),
            "must lie in [0, 3]",
        )?;
        check(
            "cone_edges",
            p.cone_edges as f64,
            (3..=MAX_CONE_EDGES).contains(&p.cone_edges),
            "must lie in [3, 16]",
        )?;
        Ok(())
    }

    /// The aperture-plane shift step verification uses, m.
    pub fn shift_step(&self) -> f64 {
        if self.height_shift_step > 0.0 {
            self.height_shift_step
        } else {
            self.sampling_resolution
        }
    }
}

/// The planner's whole configuration: `config/planner.yaml`'s `hand` and `planner` sections.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// The hand (`hand:`).
    pub hand: HandModel,
    /// The planner's parameters (`planner:`).
    pub planner: PlannerParams,
    /// How the points above the support become objects and which are planned (`objects:`).
    pub objects: ObjectParams,
}

impl PlannerConfig {
    /// Parses and validates YAML text with `hand:` and `planner:` sections.
    pub fn from_yaml(text: &str) -> Result<Self, Error> {
        let c: PlannerConfig = if text.trim().is_empty() {
            PlannerConfig::default()
        } else {
            serde_yaml_ng::from_str(text)?
        };
        c.hand.validate()?;
        c.planner.validate()?;
        c.objects.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_equals_the_defaults() {
        let text = include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/planner.yaml"
        ));
        assert_eq!(
            PlannerConfig::from_yaml(text).unwrap(),
            PlannerConfig::default()
        );
    }

    #[test]
    fn bad_values_and_unknown_fields_are_named() {
        let e = PlannerConfig::from_yaml("planner:\n  sampling_resolution: -1\n").unwrap_err();
        assert!(e.to_string().contains("sampling_resolution"), "{e}");
        let e = PlannerConfig::from_yaml("planner:\n  samplng_resolution: 0.002\n").unwrap_err();
        assert!(e.to_string().contains("samplng_resolution"), "{e}");
        let e = PlannerConfig::from_yaml("hand:\n  fingertip_radius: 0\n").unwrap_err();
        assert!(e.to_string().contains("fingertip_radius"), "{e}");
    }

    #[test]
    fn parameters_that_would_exhaust_time_or_memory_are_refused() {
        // Each of these used to run out of memory (the first two panicked allocating 1e12 height
        // shifts) or take seconds per candidate set.
        for (yaml, name) in [
            ("planner: {max_height_shift: 1.0e9}", "max_height_shift"),
            ("planner: {height_shift_step: 1.0e-12}", "height_shift_step"),
            (
                "planner: {sampling_resolution: 1.0e-5}",
                "sampling_resolution",
            ),
            // 0.02 m of shifts in 1e-5 m steps: 2000 steps each way.
            ("planner: {height_shift_step: 1.0e-5}", "max_height_shift"),
        ] {
            let e = PlannerConfig::from_yaml(yaml).unwrap_err().to_string();
            assert!(e.contains(&format!("planner.{name} =")), "{yaml}: {e}");
        }
        // The bound is the count of steps, not the shift: 0.1 m in 1 mm steps is 100 steps.
        PlannerConfig::from_yaml("planner: {max_height_shift: 0.1, height_shift_step: 0.001}")
            .unwrap();
    }
}
