//! Fitting to planar features: each finger's contact an affine function of the thumb sample,
//! so that each of the thousands of samples over the thumb feature costs a few multiply-adds.
//! Sets with a curved feature go to [`super::curved`].

use crate::config::PlannerParams;
use crate::geometry::{PlaneBasis, P2, P3, V2, V3};
use crate::hand::Preshape;
use crate::hand::{Digit, HandModel};
use crate::planning::failure::Failure;
use crate::planning::preshape_choice::PreshapeChoice;
use crate::surface::{PatchRegion, SurfacePatch};
use nalgebra::{Isometry3, Translation3};

use super::curved;
use super::search::{bounds, fit_margin, rank, Fit, Reject, Tally, VarianceForm};
use super::trajectory::{height_band, trajectories, DigitTrajectory};

/// Per-finger constants of the in-plane problem, as affine functions of the thumb sample's
/// plane coordinates (u, v) and the thumb's distance x, so that each sample costs a few
/// multiply-adds.
struct FingerLine<'a> {
    region: &'a PatchRegion,
    /// Distance along the closing ray to the feature (offset by the fingertip radius):
    /// a0 + au u + av v + k x.
    a0: f64,
    au: f64,
    av: f64,
    k: f64,
    /// The contact point in the feature's plane coordinates: q0 + u qu + v qv + x qx.
    q0: P2,
    qu: V2,
    qv: V2,
    qx: V2,
    capacity: f64,
}

/// The least-variance placement for the thumb sample (u, v): (distances, variance), the
/// distances being the thumb's and each finger's along their projected trajectories.
/// `q_row` holds each finger's contact-point offset for the row (q0 + v qv).
fn place(
    u: f64,
    v: f64,
    q_row: &[P2; 2],
    cap_t: f64,
    fingers: &[FingerLine; 2],
    form: &VarianceForm,
    (clearance, margin): (f64, f64),
) -> Result<([f64; 3], f64), Reject> {
    let a = [0, 1].map(|i| fingers[i].a0 + fingers[i].au * u + fingers[i].av * v);
    let caps = [cap_t, fingers[0].capacity, fingers[1].capacity];
    let x = form.least(a, caps, clearance).ok_or(Reject::Interval)?;
    let dist = [x, a[0] + fingers[0].k * x, a[1] + fingers[1].k * x];
    for (i, f) in fingers.iter().enumerate() {
        let q = q_row[i] + f.qu * u + f.qx * x;
        if !f.region.polygon.inside_by(&q, margin) {
            return Err(Reject::Outside(i));
        }
    }
    let m = (dist[0] + dist[1] + dist[2]) / 3.0;
    let var = ((dist[0] - m).powi(2) + (dist[1] - m).powi(2) + (dist[2] - m).powi(2)) / 3.0;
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
    let mut best = fit_ranked(hand, preshape, choice, targets, params, 1)?;
    Ok(best.remove(0))
}

/// [`fit`]'s choice first, then up to `candidates − 1` other feasible thumb positions, by
/// variance.
pub fn fit_ranked(
    hand: &HandModel,
    preshape: &Preshape,
    choice: &PreshapeChoice,
    targets: [&SurfacePatch; 3],
    params: &PlannerParams,
    candidates: usize,
) -> Result<Vec<Fit>, Failure> {
    let r = hand.fingertip_radius;
    let traj = trajectories(hand, preshape);
    let band = height_band(&traj, targets).ok_or(Failure::NoVerticalOverlap)?;
    let thumb = targets[0];
    let Some(thumb_plane) = thumb.plane() else {
        return curved::fit_ranked(hand, &traj, band, choice, targets, params, candidates);
    };
    let thumb_region = PatchRegion::of(thumb);
    let tb = &thumb_region.basis;
    // Thumb-tip centre at contact: c0 + u e_u + v e_v.
    let c0 = tb.origin + thumb_plane.normal.into_inner() * r;
    let regions: Vec<PatchRegion> = targets[1..].iter().map(|p| PatchRegion::of(p)).collect();
    let Some(fingers) = finger_lines(r, choice, &traj, targets, &regions, tb, c0, params)? else {
        return curved::fit_ranked(hand, &traj, band, choice, targets, params, candidates);
    };
    let (mut feasible, tally) = sample_thumb(
        hand,
        params,
        &thumb_region,
        c0,
        band,
        &fingers,
        traj[0].capacity,
    );
    if feasible.is_empty() {
        let no_samples = format!(
            "the thumb feature has no point at heights {:.4}..{:.4} m",
            band.0, band.1
        );
        return Err(tally.failure(thumb.id, params.sampling_resolution, no_samples));
    }
    let samples = tally.samples;
    // The useful-decrease rule: the position nearest the centre whose variance is within
    // `useful_decrease` of the least found. The centre itself stays unless moving gains more.
    // The others follow by variance, then distance from the centre: where the chosen one's
    // grasp collides, the planner tries them in turn.
    let n_feasible = feasible.len();
    rank(
        &mut feasible,
        |f| (f.0, f.1),
        params.useful_decrease,
        candidates,
    );
    let rot = choice.axes.rotation();
    let d = choice.axes.x;
    let fits = feasible
        .iter()
        .take(candidates.max(1))
        .map(|&(_, variance, u, v, distances)| {
            let s = tb.to_3d(&P2::new(u, v));
            let c_t = s + thumb_plane.normal.into_inner() * r;
            let thumb_tip = c_t - d * distances[0];
            let origin = thumb_tip - rot * traj[0].tip.coords;
            let wrist =
                Isometry3::from_parts(Translation3::from(origin.coords), choice.axes.quaternion());
            Fit {
                wrist,
                thumb_contact: s,
                distances,
                variance,
                band,
                samples,
                feasible: n_feasible,
            }
        })
        .collect();
    Ok(fits)
}

/// A feasible thumb sample: (distance² from the centre, variance, u, v, distances).
type Sample = (f64, f64, f64, f64, [f64; 3]);

/// Each finger's line, as affine functions of the thumb sample; `None` when a finger's
/// feature is curved (the curved fitting takes the set), the failure when a finger closes
/// parallel to or away from its feature.
#[allow(clippy::too_many_arguments)]
fn finger_lines<'a>(
    r: f64,
    choice: &PreshapeChoice,
    traj: &[DigitTrajectory; 3],
    targets: [&SurfacePatch; 3],
    regions: &'a [PatchRegion],
    tb: &PlaneBasis,
    c0: P3,
    params: &PlannerParams,
) -> Result<Option<[FingerLine<'a>; 2]>, Failure> {
    let rot = choice.axes.rotation();
    let d = choice.axes.x;
    let mut fingers = Vec::with_capacity(2);
    for i in 0..2 {
        let p = targets[i + 1];
        let Some(plane) = p.plane() else {
            return Ok(None);
        };
        let n = plane.normal.into_inner();
        let closing = rot * traj[i + 1].closing;
        let offset = rot * (traj[i + 1].tip - traj[0].tip);
        let den = n.dot(&closing);
        if den > -1e-9 {
            return Err(Failure::NoFeasibleFit {
                thumb: targets[0].id,
                samples: 0,
                resolution: params.sampling_resolution,
                why: format!(
                    "{} closes parallel to or away from patch {}",
                    Digit::ALL[i + 1],
                    p.id
                ),
            });
        }
        let a0 = (plane.offset + r - n.dot(&(c0 + offset).coords)) / den;
        let (au, av, k) = (-n.dot(&tb.u) / den, -n.dot(&tb.v) / den, n.dot(&d) / den);
        let rb = &regions[i].basis;
        let to2 = |w: V3| V2::new(w.dot(&rb.u), w.dot(&rb.v));
        fingers.push(FingerLine {
            region: &regions[i],
            a0,
            au,
            av,
            k,
            q0: rb.to_2d(&(c0 + offset - n * r + closing * a0)),
            qu: to2(tb.u + closing * au),
            qv: to2(tb.v + closing * av),
            qx: to2(-d + closing * k),
            capacity: traj[i + 1].capacity,
        });
    }
    Ok(Some(fingers.try_into().ok().expect("two fingers")))
}

/// Every thumb sample on a grid over the thumb feature in its plane, centred on its centroid:
/// the feasible ones, and how the others failed.
fn sample_thumb(
    hand: &HandModel,
    params: &PlannerParams,
    thumb_region: &PatchRegion,
    c0: P3,
    band: (f64, f64),
    fingers: &[FingerLine; 2],
    thumb_capacity: f64,
) -> (Vec<Sample>, Tally) {
    let tb = &thumb_region.basis;
    let form = VarianceForm::new([fingers[0].k, fingers[1].k]);
    let res = params.sampling_resolution;
    let (umin, umax, vmin, vmax) = bounds(&thumb_region.polygon.vertices);
    let (i0, i1) = ((umin / res).ceil() as i64, (umax / res).floor() as i64);
    let (j0, j1) = ((vmin / res).ceil() as i64, (vmax / res).floor() as i64);
    // The leeway, less a hair so that an exactly centred fit (every distance = leeway) stays in.
    let clearance = hand.leeway * (1.0 - 1e-9);
    let (zlo, zhi) = (band.0 - 0.5 * res, band.1 + 0.5 * res);
    let mut tally = Tally::default();
    let mut feasible: Vec<Sample> = Vec::with_capacity(4096);
    // Contacts keep the edge margin inside their patches (verification checks the margin
    // itself).
    let margin = fit_margin(params);
    // u is horizontal, so a row of samples (fixed v) shares one height: the band and the thumb
    // feature's boundary are tested once per row.
    for j in j0..=j1 {
        let v = j as f64 * res;
        let zc = c0.z + v * tb.v.z;
        if zc < zlo || zc > zhi {
            continue;
        }
        let q_row = [0, 1].map(|f| fingers[f].q0 + fingers[f].qv * v);
        // The row's samples inside the thumb feature, and those of them the edge margin keeps.
        let in_span = |&(ulo, uhi): &(f64, f64)| {
            let (ia, ib) = ((ulo / res).ceil() as i64, (uhi / res).floor() as i64);
            ia.max(i0)..=ib.min(i1)
        };
        let row = thumb_region.polygon.row_spans(v);
        let kept = thumb_region.polygon.row_spans_inside_by(v, margin);
        let n_row: usize = row.iter().map(|s| in_span(s).count()).sum();
        let n_kept: usize = kept.iter().map(|s| in_span(s).count()).sum();
        tally.samples += n_row;
        tally.edge += n_row.saturating_sub(n_kept);
        for span in &kept {
            for i in in_span(span) {
                let u = i as f64 * res;
                let limits = (clearance, margin);
                match place(u, v, &q_row, thumb_capacity, fingers, &form, limits) {
                    Ok((dist, var)) => feasible.push((u * u + v * v, var, u, v, dist)),
                    Err(r) => tally.count(r),
                }
            }
        }
    }
    (feasible, tally)
}
