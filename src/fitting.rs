//! Fitting the preshape to the features (paper §2.3): sample thumb-tip contact positions over the
//! thumb feature from its centre, and for each place the hand along the opposition axis so that
//! the variance of the three distances along the fingertip trajectories' projections into the
//! aperture plane is least; move off the centre only for a useful decrease. The aperture plane's
//! height is bounded to maximise the vertical overlap of the trajectories and their features.
//! This fixes the wrist pose.

use crate::config::PlannerParams;
use crate::failure::Failure;
use crate::geometry::{Plane, P3, V3};
use crate::hand::{Digit, HandModel};
use crate::preshape::PreshapeChoice;
use crate::strategy::Preshape;
use crate::surface::{PatchRegion, SurfacePatch};
use nalgebra::{Isometry3, Translation3};

/// One digit's trajectory at the preshape, in the palm frame.
#[derive(Debug, Clone, Copy)]
pub struct DigitTrajectory {
    /// Fingertip centre at the preshape.
    pub tip: P3,
    /// Unit closing direction of the fingertip's projection into the aperture plane (−o).
    pub closing: V3,
    /// In-plane distance the projection travels from preshape to the end of closure.
    pub capacity: f64,
    /// Lowest and highest fingertip-centre height along the whole closure, relative to the
    /// preshape (planning-frame z, which is −palm z).
    pub z_extent: (f64, f64),
}

/// Samples of the closure used for the trajectories' vertical extents.
const EXTENT_SAMPLES: usize = 64;

pub fn trajectories(hand: &HandModel, preshape: &Preshape) -> [DigitTrajectory; 3] {
    let (q0, q1) = preshape.closure_range();
    let j0 = preshape.joints_at(q0);
    let (r0, h0) = hand.reach(&j0);
    let (r1, _) = hand.reach(&preshape.joints_at(q1));
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for k in 0..=EXTENT_SAMPLES {
        let q = q0 + (q1 - q0) * k as f64 / EXTENT_SAMPLES as f64;
        let (_, h) = hand.reach(&preshape.joints_at(q));
        lo = lo.min(h0 - h);
        hi = hi.max(h0 - h);
    }
    Digit::ALL.map(|d| DigitTrajectory {
        tip: hand.fingertip(d, &j0, preshape.abduction),
        closing: -HandModel::outward(d, preshape.abduction),
        capacity: r0 - r1,
        z_extent: (lo, hi),
    })
}

/// The band of aperture-plane heights (fingertip-centre heights at the preshape) that maximises
/// the summed vertical overlap of each digit's trajectory with its feature.
pub fn height_band(traj: &[DigitTrajectory; 3], targets: [&SurfacePatch; 3]) -> Option<(f64, f64)> {
    let ranges: Vec<((f64, f64), (f64, f64))> = traj
        .iter()
        .zip(targets)
        .map(|(t, p)| (t.z_extent, p.z_range()))
        .collect();
    let total = |z: f64| -> f64 {
        ranges
            .iter()
            .map(|((lo, hi), (slo, shi))| ((z + hi).min(*shi) - (z + lo).max(*slo)).max(0.0))
            .sum()
    };
    // The sum is piecewise linear: its maximum and the ends of its plateau are at breakpoints.
    let mut bps: Vec<f64> = ranges
        .iter()
        .flat_map(|((lo, hi), (slo, shi))| [slo - hi, slo - lo, shi - hi, shi - lo])
        .collect();
    bps.sort_by(f64::total_cmp);
    let best = bps.iter().map(|z| total(*z)).fold(0.0, f64::max);
    if best <= 0.0 {
        return None;
    }
    let on = |z: &&f64| total(**z) >= best - 1e-12;
    Some((*bps.iter().find(on)?, *bps.iter().rev().find(on)?))
}

/// The fitted hand placement for one strategy.
#[derive(Debug, Clone)]
pub struct Fit {
    /// The palm frame's pose in the planning frame.
    pub wrist: Isometry3<f64>,
    /// The thumb's contact point on its feature (the chosen sample).
    pub thumb_contact: P3,
    /// Projected distances from preshape to contact: thumb, finger_1, finger_2.
    pub distances: [f64; 3],
    pub variance: f64,
    /// The vertical band the aperture plane was held to.
    pub band: (f64, f64),
    pub samples: usize,
    pub feasible: usize,
}

/// Per-finger constants of the in-plane problem.
struct FingerLine<'a> {
    plane: Plane,
    region: &'a PatchRegion,
    closing: V3,
    /// Offset of the fingertip from the thumb tip at the preshape, planning frame.
    offset: V3,
    capacity: f64,
}

enum Reject {
    Interval,
    Outside(usize),
    Parallel(usize),
}

/// The least-variance placement for one thumb contact sample `s`: returns
/// (thumb distance, distances, variance).
fn place(
    c_t: &P3,
    d: &V3,
    cap_t: f64,
    fingers: &[FingerLine; 2],
    r: f64,
    clearance: f64,
) -> Result<([f64; 3], f64), Reject> {
    // Finger i's distance to its feature (offset by r) along its closing ray is a_i + k_i x,
    // x being the thumb's distance: the hand slides along d as x grows.
    let mut a = [0.0; 2];
    let mut k = [0.0; 2];
    for (i, f) in fingers.iter().enumerate() {
        let den = f.plane.normal.dot(&f.closing);
        if den > -1e-9 {
            return Err(Reject::Parallel(i));
        }
        let origin = c_t + f.offset;
        a[i] = (f.plane.offset + r - f.plane.normal.dot(&origin.coords)) / den;
        k[i] = f.plane.normal.dot(d) / den;
    }
    // Feasible x: every digit keeps at least `clearance` to travel (the hand descends beside the
    // object) and no more than its trajectory's in-plane reach: c ≤ x ≤ cap_t, c ≤ a_i + k_i x ≤ cap_i.
    let (mut lo, mut hi) = (clearance, cap_t);
    for i in 0..2 {
        let cap = fingers[i].capacity;
        if k[i].abs() < 1e-12 {
            if a[i] < clearance || a[i] > cap {
                return Err(Reject::Interval);
            }
        } else {
            let (u, v) = ((clearance - a[i]) / k[i], (cap - a[i]) / k[i]);
            lo = lo.max(u.min(v));
            hi = hi.min(u.max(v));
        }
    }
    if lo > hi {
        return Err(Reject::Interval);
    }
    let w = [1.0, k[0], k[1]];
    let b = [0.0, a[0], a[1]];
    let wm = (w[0] + w[1] + w[2]) / 3.0;
    let bm = (b[0] + b[1] + b[2]) / 3.0;
    let (mut ww, mut wb) = (0.0, 0.0);
    for j in 0..3 {
        ww += (w[j] - wm) * (w[j] - wm);
        wb += (w[j] - wm) * (b[j] - bm);
    }
    let x = if ww > 1e-18 { -wb / ww } else { 0.5 * (lo + hi) }.clamp(lo, hi);
    let dist = [x, a[0] + k[0] * x, a[1] + k[1] * x];
    for (i, f) in fingers.iter().enumerate() {
        let contact = c_t + f.offset - d * x + f.closing * dist[i + 1] - f.plane.normal.into_inner() * r;
        if !f.region.contains(&contact, 1e-9) {
            return Err(Reject::Outside(i));
        }
    }
    let m = (dist[0] + dist[1] + dist[2]) / 3.0;
    let var = dist.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / 3.0;
    Ok((dist, var))
}

/// Fits `preshape` to the thumb feature and the fingers' features (`targets` = thumb, finger_1,
/// finger_2; the finger patches may be the same).
pub fn fit(
    hand: &HandModel,
    preshape: &Preshape,
    choice: &PreshapeChoice,
    targets: [&SurfacePatch; 3],
    params: &PlannerParams,
) -> Result<Fit, Failure> {
    let r = hand.fingertip_radius;
    let rot = choice.axes.rotation();
    let traj = trajectories(hand, preshape);
    let band = height_band(&traj, targets).ok_or(Failure::NoVerticalOverlap)?;
    let thumb = targets[0];
    let thumb_plane = thumb.plane().ok_or(Failure::Unsupported {
        patch: thumb.id,
        what: "quadric",
    })?;
    let regions: Vec<PatchRegion> = targets[1..].iter().map(|p| PatchRegion::of(p)).collect();
    let mut fingers = Vec::with_capacity(2);
    for i in 0..2 {
        let p = targets[i + 1];
        fingers.push(FingerLine {
            plane: p.plane().ok_or(Failure::Unsupported {
                patch: p.id,
                what: "quadric",
            })?,
            region: &regions[i],
            closing: rot * traj[i + 1].closing,
            offset: rot * (traj[i + 1].tip - traj[0].tip),
            capacity: traj[i + 1].capacity,
        });
    }
    let fingers: [FingerLine; 2] = fingers.try_into().ok().expect("two fingers");
    let d = choice.axes.x;
    let thumb_region = PatchRegion::of(thumb);

    // Grid over the thumb feature in its plane, centred on its centroid.
    let res = params.sampling_resolution;
    let (umin, umax, vmin, vmax) = thumb_region.polygon.iter().fold(
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
        |(a, b, c, e), q| (a.min(q.x), b.max(q.x), c.min(q.y), e.max(q.y)),
    );
    let (i0, i1) = ((umin / res).ceil() as i64, (umax / res).floor() as i64);
    let (j0, j1) = ((vmin / res).ceil() as i64, (vmax / res).floor() as i64);
    let lift = r * thumb_plane.normal.z;
    // The leeway, less a hair so that an exactly centred fit (every distance = leeway) stays in.
    let clearance = hand.leeway * (1.0 - 1e-9);
    let (zlo, zhi) = (band.0 - 0.5 * res, band.1 + 0.5 * res);
    let mut samples = 0usize;
    let mut feasible: Vec<(f64, f64, P3, [f64; 3])> = Vec::new(); // (dist² from centre, var, s, dists)
    let (mut n_interval, mut n_outside, mut n_parallel) = (0usize, [0usize; 2], [0usize; 2]);
    for j in j0..=j1 {
        let v = j as f64 * res;
        for i in i0..=i1 {
            let u = i as f64 * res;
            let q = nalgebra::Point2::new(u, v);
            if !crate::geometry::point_in_polygon_2d(&q, &thumb_region.polygon, 1e-12) {
                continue;
            }
            let s = thumb_region.basis.to_3d(&q);
            let zc = s.z + lift;
            if zc < zlo || zc > zhi {
                continue;
            }
            samples += 1;
            let c_t = s + thumb_plane.normal.into_inner() * r;
            match place(&c_t, &d, traj[0].capacity, &fingers, r, clearance) {
                Ok((dist, var)) => feasible.push((u * u + v * v, var, s, dist)),
                Err(Reject::Interval) => n_interval += 1,
                Err(Reject::Outside(f)) => n_outside[f] += 1,
                Err(Reject::Parallel(f)) => n_parallel[f] += 1,
            }
        }
    }
    if feasible.is_empty() {
        let why = if samples == 0 {
            format!(
                "the thumb feature has no point at heights {:.4}..{:.4} m",
                band.0, band.1
            )
        } else {
            format!(
                "{n_interval} out of travel range, {} / {} with finger_1 / finger_2 outside its patch, {} / {} closing away from it",
                n_outside[0], n_outside[1], n_parallel[0], n_parallel[1]
            )
        };
        return Err(Failure::NoFeasibleFit {
            thumb: thumb.id,
            samples,
            resolution: res,
            why,
        });
    }
    // The useful-decrease rule: the position nearest the centre whose variance is within
    // `useful_decrease` of the least found. The centre itself stays unless moving gains more.
    let best = feasible.iter().map(|f| f.1).fold(f64::INFINITY, f64::min);
    let chosen = feasible
        .iter()
        .filter(|f| f.1 <= best + params.useful_decrease)
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)))
        .expect("the best sample qualifies");
    let (_, variance, s, distances) = *chosen;
    let c_t = s + thumb_plane.normal.into_inner() * r;
    let thumb_tip = c_t - d * distances[0];
    let origin = thumb_tip - rot * traj[0].tip.coords;
    let wrist = Isometry3::from_parts(
        Translation3::from(origin.coords),
        choice.axes.quaternion(),
    );
    Ok(Fit {
        wrist,
        thumb_contact: s,
        distances,
        variance,
        band,
        samples,
        feasible: feasible.len(),
    })
}
