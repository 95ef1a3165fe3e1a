//! Verification (paper §2.3, end): sweep each digit's real 3-D trajectory from the preshape and
//! find its first contact with its feature, inside the patch boundary. A contact is made by the
//! fingertip sphere or by the inside of the distal link (a capsule of the same radius). If a digit
//! misses, the aperture plane is shifted down, then up, in steps.

use crate::config::PlannerParams;
use crate::geometry::{principal_axes, Plane, P3, V3};
use crate::hand::Closure;
use crate::hand::{Digit, HandModel};
use crate::planning::collision::{HandPart, Hit, Link, Obstacles, Stage};
use crate::planning::extent::Extent;
use crate::planning::failure::{Failure, MissKind};
use crate::planning::sight::{Seen, Sight};
use crate::surface::{PieceSurface, Shape, SurfacePatch, SurfaceRegion};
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
    /// Distance from the contact to its patch's boundary, in the face's plane, m.
    pub boundary_distance: f64,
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
    /// The walls (upright support planes): like the table, no part of the hand passes them.
    pub walls: Vec<Plane>,
    /// Sweep step, height shifts, trajectory points, collision and contact limits.
    pub params: &'a PlannerParams,
    /// Everything measured, when there is range data: every grasp is checked against it.
    pub obstacles: Option<&'a Obstacles>,
    /// Pairs of patch ids that are one surface (a cylinder's halves seen by two views): a
    /// fingertip touching its feature may touch the feature's twin beside the contact.
    pub twins: &'a [(u32, u32)],
    /// The object's extent when some of the targets are inferred sides: its own seen faces
    /// hide nothing beyond it from the seen-space check (`extent.rs`).
    pub extent: Option<&'a Extent>,
}

struct Target<'a> {
    patch: &'a SurfacePatch,
    region: SurfaceRegion,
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
    let (q0, q1) = at.closure.closure_range();
    let at_q = |q: f64| clearances(at, wrist, d, target, q);
    let (g0, _) = at_q(q0);
    if g0 < 0.0 {
        return Err(MissKind::StartsInside);
    }
    let ((a, ga), b, gb) = advance(at, &at_q, q0, g0, q1)?;
    let qc = touch(&|q| at_q(q).0, (a, ga), (b, gb));
    contact_at(at, wrist, d, target, q0, qc)
}

/// The clearance to the feature's surface at closure value q, and the joints' and fingertip's
/// clearance to the support and the walls: one forward kinematics for both.
fn clearances(
    at: &Attempt,
    wrist: &Isometry3<f64>,
    d: Digit,
    target: &Target,
    q: f64,
) -> (f64, f64) {
    let r = at.hand.fingertip_radius;
    let p = at.digit_world(wrist, d, q);
    let g = target.region.shape.segment_clearance(&p[2], &p[3]).0 - r;
    let s = at
        .support
        .as_ref()
        .into_iter()
        .chain(&at.walls)
        .flat_map(|s| p[1..].iter().map(move |p| s.signed_distance(p) - r))
        .fold(f64::INFINITY, f64::min);
    (g, s)
}

/// The closure swept from q0 until the digit meets its feature: the bracket ((a, g(a)), b,
/// g(b)) with g(a) > 0 ≥ g(b). Conservative advancement: no point of the digit moves faster
/// than `speed` per radian of the closure variable (P2's distal link turns at 5/3 of its rate),
/// so neither clearance can reach zero within clearance / speed. Steps never shrink below a
/// 16th of the sweep step, where a grazing touch shorter than that could pass unseen.
#[allow(clippy::type_complexity)]
fn advance(
    at: &Attempt,
    at_q: &dyn Fn(f64) -> (f64, f64),
    q0: f64,
    g0: f64,
    q1: f64,
) -> Result<((f64, f64), f64, f64), MissKind> {
    let speed = 5.0 / 3.0 * at.hand.link_lengths.iter().sum::<f64>();
    let min_step = at.params.sweep_step / 16.0;
    let squeeze = at.params.squeeze_travel;
    let (mut prev, mut q) = ((q0, g0), q0);
    let hit = loop {
        let (gq, sq) = at_q(q);
        // The squeeze band holds at the contact too: the squeeze starts there.
        if sq < squeeze - 1e-9 {
            return Err(MissKind::HitsSupport);
        }
        if gq <= 0.0 {
            break Some((prev, q, gq));
        }
        if q >= q1 {
            break None;
        }
        prev = (q, gq);
        q = (q + (gq.min(sq - squeeze) / speed).max(min_step)).min(q1);
    };
    hit.ok_or(MissKind::NeverReaches)
}

/// The touch, g = 0, bracketed by g(a) > 0 ≥ g(b): the Illinois method (regula falsi that
/// halves the stale end's weight), to 1e-13 m of clearance or 1e-11 rad.
fn touch(g: &dyn Fn(f64) -> f64, (mut a, mut ga): (f64, f64), (mut b, mut gb): (f64, f64)) -> f64 {
    let mut qc = b;
    let mut stale = 0i8;
    for _ in 0..64 {
        if b - a < 1e-11 {
            qc = 0.5 * (a + b);
            break;
        }
        let m = (a * gb - b * ga) / (gb - ga);
        let m = if m > a && m < b { m } else { 0.5 * (a + b) };
        let gm = g(m);
        qc = m;
        if gm.abs() < 1e-13 {
            break;
        }
        if gm > 0.0 {
            (a, ga) = (m, gm);
            if stale == 1 {
                gb *= 0.5;
            }
            stale = 1;
        } else {
            (b, gb) = (m, gm);
            if stale == -1 {
                ga *= 0.5;
            }
            stale = -1;
        }
    }
    qc
}

/// The contact at closure value qc: the point and normal on the feature, inside its boundary,
/// and whether the fingertip or the distal pad touches.
fn contact_at(
    at: &Attempt,
    wrist: &Isometry3<f64>,
    d: Digit,
    target: &Target,
    q0: f64,
    qc: f64,
) -> Result<DigitContact, MissKind> {
    let r = at.hand.fingertip_radius;
    let pts = at.digit_world(wrist, d, qc);
    let shape = &target.region.shape;
    let (_, axis, _) = shape.segment_clearance(&pts[2], &pts[3]);
    let (point, n) = match shape {
        Shape::Plane(plane) => {
            let n = plane.normal.into_inner();
            (plane.project(&(axis - n * r)), n)
        }
        _ => {
            let point = shape.closest(&axis);
            (point, shape.normal_at(&point))
        }
    };
    let boundary_distance = target.region.boundary_distance(&point);
    if boundary_distance < -1e-9 {
        return Err(MissKind::OutsideBoundary);
    }
    let dir3 = (pts[3] - pts[2]).normalize();
    let to_contact = point - pts[3];
    let distal_angle = if to_contact.norm() > 1e-12 {
        dir3.dot(&to_contact.normalize()).clamp(-1.0, 1.0).acos()
    } else {
        dir3.dot(&-n).clamp(-1.0, 1.0).acos()
    };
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
        // Filled in by `complete` once the grasp is valid: most sweeps end in a rejection.
        travel: 0.0,
        path: Vec::new(),
        boundary_distance,
    })
}

/// A reached contact's published trajectory (`trajectory_points` fingertip centres) and the
/// arc length of the fingertip's path.
fn complete(at: &Attempt, wrist: &Isometry3<f64>, c: &mut DigitContact) {
    let (q0, qc, d) = (c.closure_start, c.closure_contact, c.digit);
    let n_path = at.params.trajectory_points;
    c.path = (0..n_path)
        .map(|k| at.digit_world(wrist, d, q0 + (qc - q0) * k as f64 / (n_path - 1) as f64)[3])
        .collect();
    // Arc length by a fine polyline (the path is a smooth curve; 32 chords are within 1e-7 m).
    const ARC: usize = 32;
    let tips: Vec<P3> = (0..=ARC)
        .map(|k| at.digit_world(wrist, d, q0 + (qc - q0) * k as f64 / ARC as f64)[3])
        .collect();
    c.travel = tips.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
}

/// Height shifts tried after the first at which the digits reach but the grasp is not valid.
const INVALID_SHIFTS: usize = 4;

/// The order of aperture-plane shifts tried: none, then down, then up.
pub fn shifts(params: &PlannerParams) -> Vec<f64> {
    let step = params.shift_step();
    let n = (params.max_height_shift / step + 1e-9).floor() as usize;
    let mut v = vec![0.0];
    v.extend((1..=n).map(|k| -(k as f64) * step));
    v.extend((1..=n).map(|k| k as f64 * step));
    v
}

fn targets(targets: [&SurfacePatch; 3]) -> Result<Vec<Target<'_>>, Failure> {
    targets
        .into_iter()
        .map(|p| {
            Ok(Target {
                patch: p,
                region: SurfaceRegion::of(p)?,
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
    let tg = targets(at.targets)?;
    Ok([0, 1, 2].map(|k| {
        let mut c = sweep(at, wrist, Digit::ALL[k], &tg[k])?;
        complete(at, wrist, &mut c);
        Ok(c)
    }))
}

/// Verifies a fitted wrist pose: every digit's sweep must reach its own feature, at the fitted
/// height or at the first aperture-plane shift where all three do.
pub fn verify(at: &Attempt, wrist: &Isometry3<f64>) -> Result<Verified, Failure> {
    let tg = targets(at.targets)?;
    let mut first_miss: Option<(Digit, u32, MissKind)> = None;
    let mut first_invalid: Option<Failure> = None;
    // Where the digits reach but the grasp is not valid, a few more heights may clear it (the
    // palm above a tall object's top, a fingertip below a face's upper edge); more than a few
    // rarely do, and the planner's next thumb position is the better bet.
    let mut invalid_left = INVALID_SHIFTS;
    for dz in shifts(at.params) {
        if first_invalid.is_some() {
            if invalid_left == 0 {
                break;
            }
            invalid_left -= 1;
        }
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
        if let Ok(mut contacts) = <[DigitContact; 3]>::try_from(contacts) {
            match valid(at, &w, &contacts) {
                Ok(()) => {
                    for c in &mut contacts {
                        complete(at, &w, c);
                    }
                    return Ok(Verified {
                        wrist: w,
                        height_shift: dz,
                        contacts,
                    });
                }
                Err(f) => {
                    first_invalid.get_or_insert(f);
                }
            }
        }
    }
    // Where the digits did reach their features, why that grasp is not valid says more.
    if let Some(f) = first_invalid {
        return Err(f);
    }
    let (digit, patch, kind) = first_miss.expect("a failed shift records its miss");
    Err(Failure::Miss {
        digit,
        patch,
        kind,
        max_shift: at.params.max_height_shift,
    })
}

/// Whether reached contacts make a physically valid grasp: each contact inside its patch by the
/// edge margin and backed by measured points of its patch (unless the patch is an inferred side,
/// which has none), and (with range data) the hand clear
/// of everything measured at the approach, through each digit's closure and at the final
/// posture. The first violation, with the digit or palm, the link, the stage and the point.
fn valid(
    at: &Attempt,
    wrist: &Isometry3<f64>,
    contacts: &[DigitContact; 3],
) -> Result<(), Failure> {
    let p = at.params;
    for c in contacts {
        if c.boundary_distance < p.contact_margin() - 1e-9 {
            return Err(Failure::NearEdge {
                digit: c.digit,
                patch: c.patch,
                distance: c.boundary_distance,
                margin: p.contact_margin(),
            });
        }
    }
    let Some(obs) = at.obstacles else {
        return Ok(());
    };
    for c in contacts {
        backed_by_data(at, obs, c)?;
    }
    palm_above_support(at, wrist)?;
    // The cheapest checks, which most invalid grasps fail, first: the final posture, the
    // approach, then each closure step by step.
    for c in contacts {
        grasp_clear(at, obs, wrist, c)?;
    }
    approach_clear(at, obs, wrist)?;
    for c in contacts {
        closure_clear(at, obs, wrist, c)?;
    }
    in_seen_space(at, obs.sight(), wrist, contacts)
}

/// How far beyond its patches' outline an object's own surface is still its own, m: the
/// boundaries' overshoot and a camera's mixed pixels at its silhouette.
const OWN_SURFACE_MARGIN: f64 = 0.004;

/// Whether the hand at `q` is in space no view saw free. A grasp on an inferred side
/// (objects.hidden_faces) rests on the guess that behind the object's seen faces is the box
/// and beyond it free space: those faces hide nothing beyond it, every other surface does.
/// Inside the outline is the box itself, hidden there as ever.
fn unseen(at: &Attempt, sight: &Sight, q: &P3) -> bool {
    let judged = match at.extent {
        Some(e) if !e.holds(q, 0.0) => sight.of_beyond(q, &|p| e.holds(p, OWN_SURFACE_MARGIN)),
        _ => sight.of(q),
    };
    judged == Seen::Hidden
}

/// The hand keeps to space the views saw free, where they judge it: each link's axis every
/// 4 mm (a capsule's skin is within its radius of it, which the collision checks keep clear of
/// every measured point) and the palm box's corners and face centres, over each digit's
/// closure (five steps) and every 20 mm of the approach (along which the links' own samples,
/// 4 mm apart, follow one another).
fn in_seen_space(
    at: &Attempt,
    sight: &Sight,
    wrist: &Isometry3<f64>,
    contacts: &[DigitContact; 3],
) -> Result<(), Failure> {
    if sight.is_empty() {
        return Ok(());
    }
    for c in contacts {
        for k in 0..=4 {
            let q = c.closure_start + (c.closure_contact - c.closure_start) * k as f64 / 4.0;
            let stage = if k == 4 { Stage::Grasp } else { Stage::Closure };
            digit_seen(at, sight, wrist, c.digit, q, stage)?;
        }
    }
    let (d, z) = (at.params.approach_distance, wrist.rotation * V3::z());
    let n = (d / 0.02).ceil().max(1.0) as usize;
    let q0 = at.closure.closure_range().0;
    for k in 1..=n {
        let w = Translation3::from(-z * (d * k as f64 / n as f64)) * wrist;
        for digit in Digit::ALL {
            digit_seen(at, sight, &w, digit, q0, Stage::Approach)?;
        }
        let (lo, hi) = (
            V3::from(at.hand.palm_box_min),
            V3::from(at.hand.palm_box_max),
        );
        let palm = (0..27).map(|i| {
            let f = [i % 3, (i / 3) % 3, i / 9].map(|j| j as f64 / 2.0);
            lo + (hi - lo).component_mul(&V3::from(f))
        });
        if let Some(point) = palm.map(|p| w * P3::from(p)).find(|q| unseen(at, sight, q)) {
            let part = HandPart::Palm;
            return Err(Failure::Unseen {
                stage: Stage::Approach,
                part,
                point,
            });
        }
    }
    Ok(())
}

/// Digit `digit` at closure `q`: no point of its links' axes in space no view saw free.
fn digit_seen(
    at: &Attempt,
    sight: &Sight,
    wrist: &Isometry3<f64>,
    digit: Digit,
    q: f64,
    stage: Stage,
) -> Result<(), Failure> {
    let pts = at.digit_world(wrist, digit, q);
    for (i, l) in Link::ALL.into_iter().enumerate() {
        let (a, b) = (pts[i], pts[i + 1]);
        let n = ((b - a).norm() / 0.004).ceil().max(1.0) as usize;
        let hidden = (0..=n)
            .map(|k| a + (b - a) * (k as f64 / n as f64))
            .find(|p| unseen(at, sight, p));
        if let Some(point) = hidden {
            let part = HandPart::Link(digit, l);
            return Err(Failure::Unseen { stage, part, point });
        }
    }
    Ok(())
}

/// A contact's data: enough measured points of its patch (a piece: on the piece's surface)
/// within the footprint, and the contact normal tilted no more than `max_normal_error` against
/// them. An inferred side (objects.hidden_faces) was seen by no view: it has no points to ask.
fn backed_by_data(at: &Attempt, obs: &Obstacles, c: &DigitContact) -> Result<(), Failure> {
    let p = at.params;
    let patch = at.targets.iter().find(|t| t.id == c.patch).copied();
    if patch.is_some_and(|t| t.inferred) {
        return Ok(());
    }
    let near = obs.points_near(&c.point, p.contact_footprint);
    let on: Option<Vec<P3>> =
        piece_of(at, c).map(|s| near.iter().filter(|q| s.holds(q)).copied().collect());
    let n = match &on {
        Some(on) => on.len(),
        None => obs.count_near(&c.point, p.contact_footprint, c.patch),
    };
    if n < p.min_contact_points {
        return Err(Failure::NoDataAtContact {
            digit: c.digit,
            patch: c.patch,
            points: n,
            min: p.min_contact_points,
            footprint: p.contact_footprint,
        });
    }
    if let Some(on) = &on {
        piece_backed(at, c, on)?;
    }
    match patch {
        Some(patch) => normal_backed_by_data(c, patch, &near, p.max_normal_error),
        None => Ok(()),
    }
}

/// The surface of `c`'s feature when it is a piece of measured surface.
fn piece_of(at: &Attempt, c: &DigitContact) -> Option<PieceSurface> {
    let patch = at.targets.iter().find(|t| t.id == c.patch)?;
    PieceSurface::of(patch)
}

/// A piece is the data's own fit, with no segmented surface behind it: the points `on` it lie
/// around the contact (not all to one side, past the data's edge), and its normal answers to
/// the points' own plane there, to half `max_normal_error` and without the noise allowance
/// (that plane is itself off the surface's normal where a crease or a tight bend lies within
/// the footprint, which the coverage suite's faceted blobs and torus show).
fn piece_backed(at: &Attempt, c: &DigitContact, on: &[P3]) -> Result<(), Failure> {
    let p = at.params;
    if !surrounded(c, on) {
        return Err(Failure::DataOnOneSide {
            digit: c.digit,
            patch: c.patch,
            footprint: p.contact_footprint,
        });
    }
    let max = PIECE_NORMAL_SHARE * p.max_normal_error;
    let angle = principal_axes(on.iter()).map_or(0.0, |(_, [n, ..])| {
        n.dot(&c.normal.normalize()).abs().clamp(0.0, 1.0).acos()
    });
    normal_within(c, angle, max, max)
}

/// `NormalOffData` when the contact normal's `angle` from the data's exceeds `allowed` (which
/// is `max` and what the data's noise adds).
fn normal_within(c: &DigitContact, angle: f64, max: f64, allowed: f64) -> Result<(), Failure> {
    if angle > allowed {
        return Err(Failure::NormalOffData {
            digit: c.digit,
            patch: c.patch,
            angle,
            max,
        });
    }
    Ok(())
}

/// A piece's contact normal answers to the points' plane to this share of
/// `max_normal_error`.
const PIECE_NORMAL_SHARE: f64 = 0.5;

/// Whether points lie in every quarter of the contact's tangent plane around it: a piece's
/// surface is measured beyond the contact on every side, not extrapolated to it.
fn surrounded(c: &DigitContact, on: &[P3]) -> bool {
    let n = c.normal.normalize();
    let u = n
        .cross(&(if n.x.abs() < 0.9 { V3::x() } else { V3::y() }))
        .normalize();
    let v = n.cross(&u);
    let mut seen = [false; 4];
    for q in on {
        let w = q - c.point;
        let (x, y) = (w.dot(&u), w.dot(&v));
        if x.hypot(y) < 1e-4 {
            continue;
        }
        let quarter = ((y.atan2(x) + std::f64::consts::PI) / std::f64::consts::FRAC_PI_2) as usize;
        seen[quarter.min(3)] = true;
    }
    seen.iter().all(|&s| s)
}

/// The contact's normal (its patch's fitted surface there) agrees with the measured points
/// around it: where a plane or quadric was fitted over a free-form surface, its normal can be
/// wrong where the data is not, and μ with it. The points' distances from the fitted surface are
/// regressed on their position in the tangent plane: a surface that fits has no slope there
/// (its curvature is the model's), one tilted against the data by an angle has that slope. The
/// test allows `max` plus two standard errors of the slope, at most half `max` more: noisy
/// data (a depth camera at a grazing angle) cannot tell what it cannot measure.
fn normal_backed_by_data(
    c: &DigitContact,
    patch: &SurfacePatch,
    near: &[P3],
    max: f64,
) -> Result<(), Failure> {
    let Ok(shape) = crate::surface::Shape::of(patch) else {
        return Ok(());
    };
    let residuals: Vec<(P3, f64)> = near.iter().map(|q| (*q, shape.distance(q))).collect();
    let Some((slope, error)) = crate::geometry::residual_slope(&c.point, &c.normal, &residuals)
    else {
        return Ok(());
    };
    normal_within(c, slope.atan(), max, max + (2.0 * error).min(max / 2.0))
}

fn collision(stage: Stage, part: HandPart, hit: Hit) -> Failure {
    Failure::Collision {
        stage,
        part,
        patch: hit.patch,
        point: hit.point,
    }
}

/// Each link's radius: the proximal and middle links' capsules, the fingertip's for the distal.
fn link_radius(at: &Attempt, l: Link) -> f64 {
    match l {
        Link::Distal => at.hand.fingertip_radius,
        _ => at.hand.link_capsule_radius(),
    }
}

/// The palm box stays on the support's side of its plane, and on the room's side of every wall,
/// all along the approach (their points are not among the obstacles, and a side approach
/// carries the palm beside the table, not above it). The swept box is the hull of its two ends,
/// so their corners decide. The digits are kept off these planes by the sweep, from the
/// preshape on; on the approach they lead the palm, so where the palm's ends are clear of a
/// plane and the digits' end at the grasp is, all of it is.
fn palm_above_support(at: &Attempt, wrist: &Isometry3<f64>) -> Result<(), Failure> {
    let planes: Vec<&Plane> = at.support.iter().chain(&at.walls).collect();
    if planes.is_empty() {
        return Ok(());
    }
    let back =
        nalgebra::Translation3::from(-(wrist.rotation * V3::z()) * at.params.approach_distance);
    let (lo, hi) = (at.hand.palm_box_min, at.hand.palm_box_max);
    for w in [*wrist, back * wrist] {
        for k in 0..8 {
            let corner = P3::new(
                if k & 1 == 0 { lo[0] } else { hi[0] },
                if k & 2 == 0 { lo[1] } else { hi[1] },
                if k & 4 == 0 { lo[2] } else { hi[2] },
            );
            let point = w * corner;
            if planes.iter().any(|s| s.signed_distance(&point) < 0.0) {
                return Err(Failure::PalmBelowSupport { point });
            }
        }
    }
    Ok(())
}

/// Points this near the support plane are the table's (its noise band), m: the approach's
/// extra clearance is from the objects; the table is kept off by the planes' own checks.
const TABLE_BAND: f64 = 0.002;

/// The hand at its preshape, moving along +z_palm from `approach_distance` back to the wrist
/// pose: every link swept along the way, and the palm box, touch nothing, and keep
/// `approach_clearance` from everything measured above the table's band.
fn approach_clear(at: &Attempt, obs: &Obstacles, wrist: &Isometry3<f64>) -> Result<(), Failure> {
    let (d, c) = (at.params.approach_distance, at.params.approach_clearance);
    let on_table = |p: &P3, _: u32| {
        at.support
            .as_ref()
            .is_some_and(|s| s.signed_distance(p) < TABLE_BAND)
    };
    let z = wrist.rotation * V3::z();
    let back = -z * d;
    let q0 = at.closure.closure_range().0;
    for digit in Digit::ALL {
        let pts = at.digit_world(wrist, digit, q0);
        for (k, l) in Link::ALL.into_iter().enumerate() {
            let (a, b, r) = (pts[k] + back, pts[k + 1] + back, link_radius(at, l));
            let hit = obs
                .near_swept_segment(&a, &b, &(z * d), r, |_, _| false)
                .or_else(|| {
                    (c > 0.0)
                        .then(|| obs.near_swept_segment(&a, &b, &(z * d), r + c, on_table))
                        .flatten()
                });
            if let Some(hit) = hit {
                return Err(collision(Stage::Approach, HandPart::Link(digit, l), hit));
            }
        }
    }
    let (lo, hi) = (
        V3::from(at.hand.palm_box_min),
        V3::from(at.hand.palm_box_max),
    );
    let hit = obs.in_box(wrist, &lo, &hi, d).or_else(|| {
        let (lo, hi) = (lo.add_scalar(-c), hi.add_scalar(c));
        (c > 0.0)
            .then(|| obs.in_box_where(wrist, &lo, &hi, d, on_table))
            .flatten()
    });
    match hit {
        Some(hit) => Err(collision(Stage::Approach, HandPart::Palm, hit)),
        None => Ok(()),
    }
}

/// The contact posture: every link keeps `clearance` from everything measured, but the distal
/// link from its own feature, which it touches.
fn grasp_clear(
    at: &Attempt,
    obs: &Obstacles,
    wrist: &Isometry3<f64>,
    c: &DigitContact,
) -> Result<(), Failure> {
    let pts = at.digit_world(wrist, c.digit, c.closure_contact);
    let piece = piece_of(at, c);
    links_clear(
        at,
        obs,
        c,
        piece.as_ref(),
        &pts,
        at.params.clearance,
        Stage::Grasp,
    )
}

/// A digit closing from its preshape to its contact: no link touches anything on the way, but
/// the distal link its own feature. The preshape itself is the approach's last position and
/// the contact the grasp check's, so the steps between remain.
fn closure_clear(
    at: &Attempt,
    obs: &Obstacles,
    wrist: &Isometry3<f64>,
    c: &DigitContact,
) -> Result<(), Failure> {
    let (q0, qc) = (c.closure_start, c.closure_contact);
    // Steps that move the fingertip at most 2 mm: a point could stay between two capsules
    // 2 mm apart only 0.07 mm inside their swept volume (8 mm radius). The chord bounds the
    // arc from below; the arc bends little over a closure.
    let chord =
        (at.digit_world(wrist, c.digit, qc)[3] - at.digit_world(wrist, c.digit, q0)[3]).norm();
    let n = ((1.5 * chord / 2e-3).ceil() as usize).clamp(2, 200);
    let piece = piece_of(at, c);
    (1..n).try_for_each(|k| {
        let pts = at.digit_world(wrist, c.digit, q0 + (qc - q0) * k as f64 / n as f64);
        links_clear(at, obs, c, piece.as_ref(), &pts, 0.0, Stage::Closure)
    })
}

/// Digit `c.digit` with its joints at `pts`: no link within its radius plus `clear` of the data
/// (the distal link may touch its own feature, and when that is a `piece`, the points on it).
fn links_clear(
    at: &Attempt,
    obs: &Obstacles,
    c: &DigitContact,
    piece: Option<&PieceSurface>,
    pts: &[P3; 4],
    clear: f64,
    stage: Stage,
) -> Result<(), Failure> {
    for (i, l) in Link::ALL.into_iter().enumerate() {
        let own = |q: &P3, patch: u32| {
            l == Link::Distal
                && (patch == c.patch
                    || at.twins.contains(&(c.patch, patch))
                    || piece.is_some_and(|s| s.holds(q)))
        };
        let r = link_radius(at, l) + clear;
        if let Some(hit) = obs.near_swept_segment(&pts[i], &pts[i + 1], &V3::zeros(), r, own) {
            return Err(collision(stage, HandPart::Link(c.digit, l), hit));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(normal: V3) -> DigitContact {
        DigitContact {
            digit: Digit::Thumb,
            patch: 1,
            point: P3::origin(),
            normal,
            kind: ContactKind::Tip,
            distal_angle: 0.0,
            closure_start: 0.0,
            closure_contact: 0.0,
            travel: 0.0,
            path: Vec::new(),
            boundary_distance: 0.0,
        }
    }

    #[test]
    fn a_contact_at_the_data_edge_is_not_surrounded() {
        // A contact facing +x on the plane x = 0: a 1 mm grid of points over the disc of
        // 4 mm about it lies in all four quarters; the half with z > 0 (the data ends at the
        // contact) leaves two quarters empty, and so does the half with y < 0.
        let grid: Vec<P3> = (-4..=4)
            .flat_map(|i| (-4..=4).map(move |j| P3::new(0.0, i as f64 * 1e-3, j as f64 * 1e-3)))
            .collect();
        let c = contact(V3::x());
        assert!(surrounded(&c, &grid));
        let top: Vec<P3> = grid.iter().filter(|q| q.z > 0.0).copied().collect();
        assert!(!surrounded(&c, &top));
        let side: Vec<P3> = grid.iter().filter(|q| q.y < 0.0).copied().collect();
        assert!(!surrounded(&c, &side));
    }
}
