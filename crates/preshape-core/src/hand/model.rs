//! The three-digit anthropomorphic hand: dimensions, joint limits and forward kinematics
//! (DESIGN.md §2, in exactly that convention).
//!
//! Everything here is in the palm frame: origin at the palm centre, `x` from the thumb base to the
//! finger bases, `z` out of the palm towards the object, `y = z × x`.

use crate::geometry::{P3, V3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// Joint names in the order of every published JointTrajectory.
pub const JOINT_NAMES: [&str; 11] = [
    "thumb_proximal",
    "thumb_middle",
    "thumb_distal",
    "finger_1_abduction",
    "finger_1_proximal",
    "finger_1_middle",
    "finger_1_distal",
    "finger_2_abduction",
    "finger_2_proximal",
    "finger_2_middle",
    "finger_2_distal",
];

/// One of the hand's three digits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Digit {
    /// Opposes the fingers, on the palm's −x side.
    Thumb,
    /// On the palm's +y side.
    Finger1,
    /// On the palm's −y side.
    Finger2,
}

impl Digit {
    /// Thumb, finger_1, finger_2: the order of every per-digit array.
    pub const ALL: [Digit; 3] = [Digit::Thumb, Digit::Finger1, Digit::Finger2];

    /// The digit's name in joint names and messages (`thumb`, `finger_1`, `finger_2`).
    pub fn name(self) -> &'static str {
        match self {
            Digit::Thumb => "thumb",
            Digit::Finger1 => "finger_1",
            Digit::Finger2 => "finger_2",
        }
    }

    /// 0, 1, 2 in [`Digit::ALL`] order.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for Digit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Flexion of one digit at its proximal, middle and distal joints (θ, φ, ψ), radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DigitJoints {
    /// Proximal flexion θ, rad.
    pub theta: f64,
    /// Middle flexion φ, rad.
    pub phi: f64,
    /// Distal flexion ψ, rad.
    pub psi: f64,
}

impl DigitJoints {
    /// Link angles from the palm plane: β1 = θ, β2 = θ+φ, β3 = θ+φ+ψ.
    pub fn betas(&self) -> [f64; 3] {
        [
            self.theta,
            self.theta + self.phi,
            self.theta + self.phi + self.psi,
        ]
    }
}

/// A whole-hand posture. Both fingers abduct by the same `abduction` in opposite senses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandPosture {
    /// The fingers' abduction α, rad (both fingers publish the same positive value).
    pub abduction: f64,
    /// The thumb's joints.
    pub thumb: DigitJoints,
    /// finger_1's joints.
    pub finger_1: DigitJoints,
    /// finger_2's joints.
    pub finger_2: DigitJoints,
}

impl HandPosture {
    /// Digit `d`'s joints.
    pub fn digit(&self, d: Digit) -> &DigitJoints {
        match d {
            Digit::Thumb => &self.thumb,
            Digit::Finger1 => &self.finger_1,
            Digit::Finger2 => &self.finger_2,
        }
    }

    /// Joint values in [`JOINT_NAMES`] order. Each finger's abduction joint reads `abduction`:
    /// the opposite sense is part of finger_2's kinematics, so both joints read positive when the
    /// fingers spread.
    pub fn joint_values(&self) -> [f64; 11] {
        let (t, f1, f2, a) = (&self.thumb, &self.finger_1, &self.finger_2, self.abduction);
        [
            t.theta, t.phi, t.psi, a, f1.theta, f1.phi, f1.psi, a, f2.theta, f2.phi, f2.psi,
        ]
    }
}

/// Each joint's [min, max], rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointLimits {
    /// θ.
    pub proximal: [f64; 2],
    /// φ.
    pub middle: [f64; 2],
    /// ψ.
    pub distal: [f64; 2],
    /// α.
    pub abduction: [f64; 2],
}

impl Default for JointLimits {
    fn default() -> Self {
        JointLimits {
            proximal: [0.0, FRAC_PI_2],
            middle: [0.0, FRAC_PI_2],
            distal: [0.0, FRAC_PI_2],
            // The strategy table's 0 ≤ α0 < π/2.
            abduction: [0.0, 1.5],
        }
    }
}

/// Hand dimensions (m) and limits. Defaults are DESIGN.md §2's human-index-finger-like values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandModel {
    /// Proximal, middle, distal link lengths l1, l2, l3.
    pub link_lengths: [f64; 3],
    /// Thumb base in the palm frame, m.
    pub thumb_base: [f64; 3],
    /// finger_1 base in the palm frame, m.
    pub finger_1_base: [f64; 3],
    /// finger_2 base in the palm frame, m.
    pub finger_2_base: [f64; 3],
    /// Fingertip sphere (and distal capsule) radius.
    pub fingertip_radius: f64,
    /// Positioning leeway for wrist and object uncertainty, added on each side of the aperture.
    pub leeway: f64,
    /// The joints' limits.
    pub joint_limits: JointLimits,
    /// Radius of the proximal and middle links' capsules in the collision model, m; 0: the
    /// fingertip radius. (The distal link is the fingertip's capsule.)
    pub link_radius: f64,
    /// The palm's box in the palm frame, its lowest corner, m: behind the palm plane (z ≤ 0).
    pub palm_box_min: [f64; 3],
    /// The palm box's highest corner, m.
    pub palm_box_max: [f64; 3],
}

impl Default for HandModel {
    fn default() -> Self {
        HandModel {
            link_lengths: [0.045, 0.028, 0.020],
            thumb_base: [-0.030, 0.0, 0.0],
            finger_1_base: [0.030, 0.012, 0.0],
            finger_2_base: [0.030, -0.012, 0.0],
            fingertip_radius: 0.008,
            leeway: 0.005,
            joint_limits: JointLimits::default(),
            link_radius: 0.0,
            palm_box_min: [-0.038, -0.024, -0.025],
            palm_box_max: [0.038, 0.024, 0.0],
        }
    }
}

/// A posture or a hand model that breaks the hand's rules.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandError {
    /// A joint beyond its limits.
    #[error("joint {joint} = {value:.4} rad is outside its limits [{min:.4}, {max:.4}]")]
    JointOutOfRange {
        /// The joint's name.
        joint: &'static str,
        /// Its value, rad.
        value: f64,
        /// Lower limit, rad.
        min: f64,
        /// Upper limit, rad.
        max: f64,
    },
    /// A distal link that points away from the preshape's centre (β3 outside [π/2, π]).
    #[error("{digit}: distal link angle β3 = {beta3:.4} rad breaks π/2 ≤ β3 ≤ π (the distal link may not point away from the preshape's centre)")]
    DistalRule {
        /// The digit.
        digit: Digit,
        /// Its distal link angle, rad.
        beta3: f64,
    },
    /// Link lengths, bases, radius or limits that make no hand.
    #[error("hand model: {0}")]
    InvalidModel(String),
}

const ANGLE_TOL: f64 = 1e-9;

impl HandModel {
    /// The proximal and middle links' capsule radius ([`HandModel::link_radius`], or the
    /// fingertip radius when that is 0).
    pub fn link_capsule_radius(&self) -> f64 {
        if self.link_radius > 0.0 {
            self.link_radius
        } else {
            self.fingertip_radius
        }
    }

    /// Checks dimensions and limits; a config that passes gives finite kinematics.
    pub fn validate(&self) -> Result<(), HandError> {
        let bad = |s: String| Err(HandError::InvalidModel(s));
        for (i, l) in self.link_lengths.iter().enumerate() {
            if !(l.is_finite() && *l > 0.0) {
                return bad(format!(
                    "link_lengths[{i}] = {l} must be a positive length in metres"
                ));
            }
        }
        if !(self.fingertip_radius.is_finite() && self.fingertip_radius > 0.0) {
            return bad(format!(
                "fingertip_radius = {} must be positive",
                self.fingertip_radius
            ));
        }
        if !(self.leeway.is_finite() && self.leeway >= 0.0) {
            return bad(format!("leeway = {} must be ≥ 0", self.leeway));
        }
        if !(self.link_radius.is_finite() && self.link_radius >= 0.0) {
            return bad(format!(
                "link_radius = {} must be ≥ 0 (0: the fingertip radius)",
                self.link_radius
            ));
        }
        let (lo, hi) = (self.palm_box_min, self.palm_box_max);
        if !(lo.iter().chain(&hi).all(|c| c.is_finite()) && (0..3).all(|i| lo[i] < hi[i])) {
            return bad(format!(
                "palm_box_min = {lo:?}, palm_box_max = {hi:?} must be finite with min < max on every axis"
            ));
        }
        for (name, b) in [
            ("thumb_base", self.thumb_base),
            ("finger_1_base", self.finger_1_base),
            ("finger_2_base", self.finger_2_base),
        ] {
            if !b.iter().all(|c| c.is_finite()) {
                return bad(format!("{name} = {b:?} must be finite"));
            }
        }
        if self.finger_1_base[0] <= self.thumb_base[0] {
            return bad(
                "finger bases must lie on the +x side of the thumb base (x is the opposition axis)"
                    .into(),
            );
        }
        let l = &self.joint_limits;
        for (name, [lo, hi]) in [
            ("proximal", l.proximal),
            ("middle", l.middle),
            ("distal", l.distal),
            ("abduction", l.abduction),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(format!(
                    "joint_limits.{name} = [{lo}, {hi}] must be finite with min < max"
                ));
            }
        }
        if l.abduction[0] < 0.0 || l.abduction[1] >= FRAC_PI_2 {
            return bad("joint_limits.abduction must lie within [0, π/2)".into());
        }
        Ok(())
    }

    /// Digit `d`'s base in the palm frame.
    pub fn base(&self, d: Digit) -> P3 {
        P3::from(match d {
            Digit::Thumb => self.thumb_base,
            Digit::Finger1 => self.finger_1_base,
            Digit::Finger2 => self.finger_2_base,
        })
    }

    /// The digit's outward direction `o` in the palm plane.
    pub fn outward(d: Digit, abduction: f64) -> V3 {
        match d {
            Digit::Thumb => V3::new(-1.0, 0.0, 0.0),
            Digit::Finger1 => V3::new(abduction.cos(), abduction.sin(), 0.0),
            Digit::Finger2 => V3::new(abduction.cos(), -abduction.sin(), 0.0),
        }
    }

    /// In-plane reach `r = Σ lj cos βj` (along `o`) and depth `h = Σ lj sin βj` (along palm z)
    /// of a digit's fingertip centre from its base.
    pub fn reach(&self, j: &DigitJoints) -> (f64, f64) {
        let b = j.betas();
        let l = &self.link_lengths;
        (
            l[0] * b[0].cos() + l[1] * b[1].cos() + l[2] * b[2].cos(),
            l[0] * b[0].sin() + l[1] * b[1].sin() + l[2] * b[2].sin(),
        )
    }

    /// Base (proximal joint), middle joint, distal joint and fingertip centre, palm frame.
    pub fn digit_points(&self, d: Digit, j: &DigitJoints, abduction: f64) -> [P3; 4] {
        let o = Self::outward(d, abduction);
        let z = V3::z();
        let b = j.betas();
        let mut pts = [self.base(d); 4];
        for k in 0..3 {
            let dir = o * b[k].cos() + z * b[k].sin();
            pts[k + 1] = pts[k] + dir * self.link_lengths[k];
        }
        pts
    }

    /// Digit `d`'s fingertip centre in the palm frame.
    pub fn fingertip(&self, d: Digit, j: &DigitJoints, abduction: f64) -> P3 {
        self.digit_points(d, j, abduction)[3]
    }

    /// Enforces the joint limits and the distal-link rule π/2 ≤ β3 ≤ π for every digit.
    pub fn check_posture(&self, p: &HandPosture) -> Result<(), HandError> {
        let values = p.joint_values();
        let lim = &self.joint_limits;
        for (name, v) in JOINT_NAMES.iter().zip(values) {
            let [min, max] = if name.ends_with("abduction") {
                lim.abduction
            } else if name.ends_with("proximal") {
                lim.proximal
            } else if name.ends_with("middle") {
                lim.middle
            } else {
                lim.distal
            };
            if !(v.is_finite() && v >= min - ANGLE_TOL && v <= max + ANGLE_TOL) {
                return Err(HandError::JointOutOfRange {
                    joint: name,
                    value: v,
                    min,
                    max,
                });
            }
        }
        for d in Digit::ALL {
            let beta3 = p.digit(d).betas()[2];
            if !(FRAC_PI_2 - ANGLE_TOL..=PI + ANGLE_TOL).contains(&beta3) {
                return Err(HandError::DistalRule { digit: d, beta3 });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    #[test]
    fn straight_out_digit_lies_in_palm_plane() {
        let h = HandModel::default();
        let j = DigitJoints {
            theta: 0.0,
            phi: 0.0,
            psi: 0.0,
        };
        // 45 + 28 + 20 = 93 mm outward of the base.
        let t = h.fingertip(Digit::Thumb, &j, 0.0);
        assert!((t - P3::new(-0.030 - 0.093, 0.0, 0.0)).norm() < 1e-12);
        let f = h.fingertip(Digit::Finger2, &j, FRAC_PI_2 / 3.0);
        // α = 30°: (cos 30°, −sin 30°) · 0.093 from (0.030, −0.012).
        let e = P3::new(0.030 + 0.093 * 0.866_025_403_784, -0.012 - 0.093 * 0.5, 0.0);
        assert!((f - e).norm() < 1e-9);
    }

    #[test]
    fn unknown_config_field_is_rejected_by_name() {
        let e = serde_yaml_ng::from_str::<HandModel>("link_lenghts: [0.1, 0.1, 0.1]").unwrap_err();
        assert!(e.to_string().contains("link_lenghts"), "{e}");
        let ok: HandModel = serde_yaml_ng::from_str("fingertip_radius: 0.01").unwrap();
        assert_eq!(ok.fingertip_radius, 0.01);
        assert_eq!(ok.link_lengths, HandModel::default().link_lengths);
    }

    #[test]
    fn limits_and_distal_rule_are_enforced() {
        let h = HandModel::default();
        let j = DigitJoints {
            theta: FRAC_PI_4,
            phi: FRAC_PI_4,
            psi: 0.2,
        };
        let mut p = HandPosture {
            abduction: 0.3,
            thumb: j,
            finger_1: j,
            finger_2: j,
        };
        assert!(h.check_posture(&p).is_ok());
        p.abduction = 1.6;
        let e = h.check_posture(&p).unwrap_err();
        assert!(e.to_string().contains("finger_1_abduction"), "{e}");
        p.abduction = 0.3;
        p.finger_2.psi = 0.0; // β3 = π/2 exactly: allowed
        assert!(h.check_posture(&p).is_ok());
        p.finger_2.phi = 0.5; // β3 < π/2: distal link points away from the centre
        let e = h.check_posture(&p).unwrap_err();
        assert!(
            matches!(
                e,
                HandError::DistalRule {
                    digit: Digit::Finger2,
                    ..
                }
            ),
            "{e}"
        );
        let bad = HandModel {
            link_lengths: [0.04, -0.01, 0.02],
            ..HandModel::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("link_lengths[1]"));
    }
}
