//! Determination of the preshape (paper §2.2): palm orientation from the thumb feature, the
//! aperture from the set's extent, abduction from the finger features' normals, then the flexion
//! parameter of each strategy from the aperture.

use crate::geometry::{horizontal_direction, up, V3};
use crate::hand::HandModel;
use crate::hand::{flexion_for_aperture, Preshape, Strategy};
use crate::planning::candidates::CandidateSet;
use crate::planning::failure::Failure;
use crate::surface::SurfacePatch;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

/// The palm frame's axes in the planning frame. `x` is the thumb's closing direction projected
/// into the aperture plane, `z = −up` (a top-down approach, aperture plane parallel to the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmAxes {
    /// From the thumb towards the fingers, planning frame.
    pub x: V3,
    /// `z × x`: towards finger_1.
    pub y: V3,
    /// Out of the palm, towards the object.
    pub z: V3,
}

impl PalmAxes {
    /// Axes for a horizontal opposition direction `x`.
    pub fn from_opposition(x: V3) -> Self {
        let z = -up();
        PalmAxes {
            x,
            y: z.cross(&x),
            z,
        }
    }

    /// The palm frame's rotation in the planning frame.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[self.x, self.y, self.z]))
    }

    /// The same as a unit quaternion.
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&self.rotation())
    }
}

/// Everything about the preshape that does not depend on the strategy.
#[derive(Debug, Clone, PartialEq)]
pub struct PreshapeChoice {
    /// The palm frame's axes.
    pub axes: PalmAxes,
    /// Thumb tip to the fingertips' midpoint, m.
    pub aperture: f64,
    /// The fingers' abduction α0, rad.
    pub abduction: f64,
    /// The feature of finger_1 (+y) and of finger_2 (−y).
    pub finger_features: [u32; 2],
    /// Angle between each finger's closing direction and its feature's reversed normal, in the
    /// aperture plane, rad.
    pub finger_angle_error: [f64; 2],
    /// The abduction each finger alone would take to meet its feature normally, rad.
    pub ideal_abduction: [f64; 2],
}

/// The angle of a finger feature's horizontal normal from the palm's x axis, towards +y.
fn normal_angle(axes: &PalmAxes, p: &SurfacePatch) -> Result<f64, Failure> {
    let n = horizontal_direction(&p.normal).ok_or(Failure::NoTrace { patch: p.id })?;
    Ok(n.dot(&axes.y).atan2(n.dot(&axes.x)))
}

/// Chooses palm axes, aperture and abduction for a candidate set. `fingers` holds the set's one or
/// two finger patches.
pub fn choose(
    set: &CandidateSet,
    thumb: &SurfacePatch,
    fingers: &[&SurfacePatch],
    hand: &HandModel,
) -> Result<PreshapeChoice, Failure> {
    let nt = horizontal_direction(&thumb.normal).ok_or(Failure::NoTrace { patch: thumb.id })?;
    // The thumb closes normal to its feature's trace in the aperture plane.
    let axes = PalmAxes::from_opposition(-nt);

    // finger_1 closes along (−cos α, −sin α), finger_2 along (−cos α, +sin α) in palm x/y: each
    // meets its feature normally when α equals +angle (finger_1) or −angle (finger_2) of the
    // feature normal. The coupled abduction takes the mean (least squares).
    let (f1, f2) = match fingers {
        [f] => (*f, *f),
        [a, b] => {
            if normal_angle(&axes, a)? >= normal_angle(&axes, b)? {
                (*a, *b)
            } else {
                (*b, *a)
            }
        }
        _ => unreachable!("a candidate set has one or two finger features"),
    };
    debug_assert_eq!(set.thumb, thumb.id);
    let ideal = [normal_angle(&axes, f1)?, -normal_angle(&axes, f2)?];
    let needed = 0.5 * (ideal[0] + ideal[1]);
    let [lo, hi] = hand.joint_limits.abduction;
    if needed > hi + 1e-9 {
        return Err(Failure::AbductionOutOfRange { needed, max: hi });
    }
    let abduction = needed.clamp(lo, hi);

    // Reach every feature over its whole extent: from the thumb feature's outermost point to the
    // finger features' farthest, plus fingertip radius and leeway on each side.
    let (thumb_lo, _) = thumb.extent_along(&axes.x);
    let finger_hi = fingers
        .iter()
        .map(|f| f.extent_along(&axes.x).1)
        .fold(f64::NEG_INFINITY, f64::max);
    let aperture = finger_hi - thumb_lo + 2.0 * (hand.fingertip_radius + hand.leeway);

    Ok(PreshapeChoice {
        axes,
        aperture,
        abduction,
        finger_features: [f1.id, f2.id],
        finger_angle_error: [(ideal[0] - abduction).abs(), (ideal[1] - abduction).abs()],
        ideal_abduction: ideal,
    })
}

/// Step between the abductions tried first when the normals' own fails, rad; the first that
/// works is then refined toward the normals' by halving this [`ABDUCTION_REFINEMENTS`] times.
pub const ABDUCTION_STEP: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// Halvings of [`ABDUCTION_STEP`] toward the normals' abduction (to 0.94°).
pub const ABDUCTION_REFINEMENTS: usize = 4;

/// The choice at abduction `a`, its fingers' angle errors following.
pub fn with_abduction(normal: &PreshapeChoice, a: f64) -> PreshapeChoice {
    PreshapeChoice {
        abduction: a,
        finger_angle_error: normal.ideal_abduction.map(|i| (i - a).abs()),
        ..normal.clone()
    }
}

/// The abductions to try when the one the normals ask for fails (a finger off its small patch,
/// out of reach): every [`ABDUCTION_STEP`] over the joint's range, nearest to the normals' first.
/// The criterion: accessibility is a constraint (every contact inside its patch by the margin, the
/// grasp valid), stability the order among the abductions that meet it (the least deviation
/// from the normals needs the least friction).
pub fn other_abductions(normal: &PreshapeChoice, hand: &HandModel) -> Vec<f64> {
    let [lo, hi] = hand.joint_limits.abduction;
    let n = ((hi - lo) / ABDUCTION_STEP).floor() as usize;
    let mut alphas: Vec<f64> = (0..=n)
        .map(|i| lo + i as f64 * ABDUCTION_STEP)
        .filter(|a| (a - normal.abduction).abs() > 1e-9)
        .collect();
    alphas.sort_by(|a, b| {
        (a - normal.abduction)
            .abs()
            .total_cmp(&(b - normal.abduction).abs())
    });
    alphas
}

/// The strategy's preshape for a choice: θ0 follows uniquely from the aperture.
pub fn for_strategy(
    choice: &PreshapeChoice,
    strategy: Strategy,
    hand: &HandModel,
) -> Result<Preshape, Failure> {
    let theta0 = flexion_for_aperture(hand, strategy, choice.abduction, choice.aperture)?;
    let p = Preshape {
        strategy,
        theta0,
        abduction: choice.abduction,
    };
    hand.check_posture(&p.posture())?;
    Ok(p)
}
