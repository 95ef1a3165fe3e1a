//! Verification (paper §2.3, end): sweep each digit's real 3-D trajectory from the preshape and
//! find its first contact with its feature, inside the patch boundary. A contact is made by the
//! fingertip sphere or by the inside of the distal link (a capsule of the same radius). If a digit
//! misses, the aperture plane is shifted down, then up, in steps.

use crate::config::PlannerParams;
use crate::geometry::{Plane, P3, V3};
use crate::hand::Closure;
use crate::hand::{Digit, HandModel};
use crate::planning::failure::{Failure, MissKind};
use crate::surface::{PatchRegion, SurfacePatch};
use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};

/// Where on the digit the contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactKind {
    /// On the fingertip's end (P1's typical precision contact).
    Tip,
    /// On the inside (pad) of the distal segment: the paper's "lateral" contact, typical of P2.
    Lateral,
}

/// A contact is lateral when its normal is within 30° of perpendicular to the distal link.
pub const LATERAL_MIN_ANGLE: f64 = std::f64::consts::FRAC_PI_3;

/// Where a digit's sweep first touches its feature.
#[derive(Debug, Clone, PartialEq)]
pub struct DigitContact {
    /// The digit.
    pub digit: Digit,
    /// Its feature.
    pub patch: u32,
    /// On the surface, planning frame.
    pub point: P3,
    /// Out of the object.
    pub normal: V3,
    /// Tip or lateral.
    pub kind: ContactKind,
    /// Angle between the distal link and the direction from the fingertip centre to the contact.
    pub distal_angle: f64,
    /// Closure variable at the preshape and at contact (θ for P1, φ for P2).
    pub closure_start: f64,
    /// At contact.
    pub closure_contact: f64,
    /// Arc length of the fingertip centre's path, preshape to contact, m.
    pub travel: f64,
    /// Fingertip centre from preshape to contact (`trajectory_points` points).
    pub path: Vec<P3>,
}

impl DigitContact {
    /// How far the closure variable moved, preshape to contact, rad.
    pub fn closure_angle(&self) -> f64 {
        self.closure_contact - self.closure_start
    }
}

/// The verified grasp: wrist pose after any height shift, and the three contacts.
#[derive(Debug, Clone)]
pub struct Verified {
    /// The palm frame's pose, planning frame.
    pub wrist: Isometry3<f64>,
    /// The aperture-plane shift that was needed, m.
    pub height_shift: f64,
    /// Thumb, finger_1, finger_2.
    pub contacts: [DigitContact; 3],
}

/// One candidate set × strategy as verification sees it: the hand closing along `closure`
/// towards its target features (thumb, finger_1, finger_2), the support plane no digit may
/// pass through, and the planner's parameters. Everything a sweep needs but the wrist pose.
#[derive(Debug, Clone)]
pub struct Attempt<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// The preshape and the trajectories it closes along.
    pub closure: Closure,
    /// Thumb, finger_1 and finger_2 features.
    pub targets: [&'a SurfacePatch; 3],
    /// The table, when one was found.
    pub support: Option<Plane>,
    /// Sweep step, height shifts, trajectory points.
    pub params: &'a PlannerParams,
}

struct Target<'a> {
    patch: &'a SurfacePatch,
    plane: Plane,
    region: PatchRegion,
}

/// Capsule clearance to a plane: (signed distance of the axis point nearest the plane minus the
/// radius, that axis point, whether the distal joint end is the nearer).
fn clearance(plane: &Plane, joint: &P3, tip: &P3, r: f64) -> (f64, P3, bool) {
    let (dj, dt) = (plane.signed_distance(joint), plane.signed_distance(tip));
    if (dj - dt).abs() < 1e-12 {
        (dt - r, nalgebra::center(joint, tip), true)
    } else if dj < dt {
        (dj - r, *joint, true)
    } else {
        (dt - r, *tip, false)
    }
}

impl Attempt<'_> {
    /// Digit `d`'s base, joints and fingertip centre at closure value `q`, planning frame.
    fn digit_world(&self, wrist: &Isometry3<f64>, d: Digit, q: f64) -> [P3; 4] {
        let c = &self.closure;
        self.hand
            .digit_points(d, &c.joints_at(q), c.abduction())
            .map(|p| wrist * p)
    }
}

fn sweep(
    at: &Attempt,
    wrist: &Isometry3<f64>,
    d: Digit,
    target: &Target,
) -> Result<DigitContact, MissKind> {
    let (support, params) = (at.support.as_ref(), at.params);
    let r = at.hand.fingertip_radius;
    let (q0, q1) = at.closure.closure_range();
    let g = |q: f64| {
        let p = at.digit_world(wrist, d, q);
        clearance(&target.plane, &p[2], &p[3], r).0
    };
    let touches_support = |q: f64| {
        support.is_some_and(|s| {
            at.digit_world(wrist, d, q)[1..]
                .iter()
                .any(|p| s.signed_distance(p) < r - 1e-9)
        })
    };
    if g(q0) < 0.0 {
        return Err(MissKind::StartsInside);
    }
    let steps = (((q1 - q0) / params.sweep_step).ceil() as usize).max(8);
    let mut prev = q0;
    let mut hit = None;
    for k in 1..=steps {
        let q = q0 + (q1 - q0) * k as f64 / steps as f64;
        if touches_support(q) && g(q) > 0.0 {
            return Err(MissKind::HitsSupport);
        }
        if g(q) <= 0.0 {
            hit = Some((prev, q));
            break;
        }
        prev = q;
    }
    let (mut a, mut b) = hit.ok_or(MissKind::NeverReaches)?;
    // 40 halvings of a sweep step (under 0.01 rad) leave under 1e-14 rad.
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if g(m) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    let qc = 0.5 * (a + b);
    let pts = at.digit_world(wrist, d, qc);
    let (_, axis, _) = clearance(&target.plane, &pts[2], &pts[3], r);
    let n = target.plane.normal.into_inner();
    let point = target.plane.project(&(axis - n * r));
    if !target.region.contains(&point, 1e-9) {
        return Err(MissKind::OutsideBoundary);
    }
    let dir3 = (pts[3] - pts[2]).normalize();
    let to_contact = point - pts[3];
    let distal_angle = if to_contact.norm() > 1e-12 {
        dir3.dot(&to_contact.normalize()).clamp(-1.0, 1.0).acos()
    } else {
        dir3.dot(&-n).clamp(-1.0, 1.0).acos()
    };
    let n_path = params.trajectory_points;
    let path: Vec<P3> = (0..n_path)
        .map(|k| at.digit_world(wrist, d, q0 + (qc - q0) * k as f64 / (n_path - 1) as f64)[3])
        .collect();
    // Arc length by a fine polyline (the path is a smooth curve; 32 chords are within 1e-7 m).
    const ARC: usize = 32;
    let tips: Vec<P3> = (0..=ARC)
        .map(|k| at.digit_world(wrist, d, q0 + (qc - q0) * k as f64 / ARC as f64)[3])
        .collect();
    let travel = tips.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    Ok(DigitContact {
        digit: d,
        patch: target.patch.id,
        point,
        normal: n,
        kind: if distal_angle >= LATERAL_MIN_ANGLE {
            ContactKind::Lateral
        } else {
            ContactKind::Tip
        },
        distal_angle,
        closure_start: q0,
        closure_contact: qc,
        travel,
        path,
    })
}

/// The order of aperture-plane shifts tried: none, then down, then up.
pub fn shifts(params: &PlannerParams) -> Vec<f64> {
    let step = params.shift_step();
    let n = (params.max_height_shift / step + 1e-9).floor() as usize;
    let mut v = vec![0.0];
    v.extend((1..=n).map(|k| -(k as f64) * step));
    v.extend((1..=n).map(|k| k as f64 * step));
    v
}

fn planar_targets(targets: [&SurfacePatch; 3]) -> Result<Vec<Target<'_>>, Failure> {
    targets
        .into_iter()
        .map(|p| {
            Ok(Target {
                patch: p,
                plane: p.plane().ok_or(Failure::Unsupported {
                    patch: p.id,
                    what: "quadric",
                })?,
                region: PatchRegion::of(p),
            })
        })
        .collect()
}

/// Every digit's sweep at one wrist pose, with no height shifts: its contact, or how it misses.
/// For drawing and diagnosis; [`verify`] stops at the first miss.
pub fn sweep_each(
    at: &Attempt,
    wrist: &Isometry3<f64>,
) -> Result<[Result<DigitContact, MissKind>; 3], Failure> {
    let tg = planar_targets(at.targets)?;
    Ok([0, 1, 2].map(|k| sweep(at, wrist, Digit::ALL[k], &tg[k])))
}

/// Verifies a fitted wrist pose: every digit's sweep must reach its own feature, at the fitted
/// height or at the first aperture-plane shift where all three do.
pub fn verify(at: &Attempt, wrist: &Isometry3<f64>) -> Result<Verified, Failure> {
    let tg = planar_targets(at.targets)?;
    let mut first_miss: Option<(Digit, u32, MissKind)> = None;
    for dz in shifts(at.params) {
        let w = Translation3::new(0.0, 0.0, dz) * wrist;
        let mut contacts = Vec::with_capacity(3);
        for (d, t) in Digit::ALL.into_iter().zip(&tg) {
            match sweep(at, &w, d, t) {
                Ok(c) => contacts.push(c),
                Err(kind) => {
                    first_miss.get_or_insert((d, t.patch.id, kind));
                    break;
                }
            }
        }
        if let Ok(contacts) = <[DigitContact; 3]>::try_from(contacts) {
            return Ok(Verified {
                wrist: w,
                height_shift: dz,
                contacts,
            });
        }
    }
    let (digit, patch, kind) = first_miss.expect("a failed shift records its miss");
    Err(Failure::Miss {
        digit,
        patch,
        kind,
        max_shift: at.params.max_height_shift,
    })
}
