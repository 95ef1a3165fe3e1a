//! Fitting the preshape to the features (paper §2.3): sample thumb-tip contact positions over the
//! thumb feature from its centre, and for each place the hand along the opposition axis so that
//! the variance of the three distances along the fingertip trajectories' projections into the
//! aperture plane is least; move off the centre only for a useful decrease. The aperture plane's
//! height is bounded to maximise the vertical overlap of the trajectories and their features.
//! This fixes the wrist pose.

use crate::config::PlannerParams;
use crate::geometry::{P2, P3, V2, V3};
use crate::hand::Preshape;
use crate::hand::{Digit, HandModel};
use crate::planning::failure::Failure;
use crate::planning::preshape_choice::PreshapeChoice;
use crate::surface::{PatchRegion, SurfacePatch};
use nalgebra::{Isometry3, Translation3};

mod curved;
pub use curved::refine_abduction;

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

/// Each digit's fingertip trajectory from the preshape as fitting projects it (thumb, finger_1,
/// finger_2).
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

/// [`trajectories`] without the vertical extents (zero): where each digit starts and closes
/// in the aperture plane, and how far it can travel.
fn trajectories_at_preshape(hand: &HandModel, preshape: &Preshape) -> [DigitTrajectory; 3] {
    let (q0, q1) = preshape.closure_range();
    let j0 = preshape.joints_at(q0);
    let (r0, _) = hand.reach(&j0);
    let (r1, _) = hand.reach(&preshape.joints_at(q1));
    Digit::ALL.map(|d| DigitTrajectory {
        tip: hand.fingertip(d, &j0, preshape.abduction),
        closing: -HandModel::outward(d, preshape.abduction),
        capacity: r0 - r1,
        z_extent: (0.0, 0.0),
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
    /// Variance of those distances, m² (the paper's fitting metric).
    pub variance: f64,
    /// The vertical band the aperture plane was held to.
    pub band: (f64, f64),
    /// Thumb samples tried.
    pub samples: usize,
    /// Samples from which every projected trajectory reaches its feature.
    pub feasible: usize,
}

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

/// Why a thumb sample gives no placement.
enum Reject {
    /// No thumb distance keeps every digit within its travel.
    Interval,
    /// A finger's projected trajectory misses its (curved) surface.
    Misses(usize),
    /// A finger's contact lies outside its patch or within the margin of its edge.
    Outside(usize),
}

/// How the thumb samples fared, for the failure's message.
#[derive(Debug, Default)]
struct Tally {
    /// Samples in the thumb feature at a usable height (and, curved, tilt).
    samples: usize,
    /// Of those, within the margin of the thumb feature's edge.
    edge: usize,
    /// Curved thumb features: grid points outside the height band or the tilt limit.
    other: usize,
    interval: usize,
    miss: [usize; 2],
    outside: [usize; 2],
}

impl Tally {
    fn count(&mut self, r: Reject) {
        match r {
            Reject::Interval => self.interval += 1,
            Reject::Misses(f) => self.miss[f] += 1,
            Reject::Outside(f) => self.outside[f] += 1,
        }
    }

    /// The failure when no sample was feasible; `no_samples` says why when none was usable.
    fn failure(&self, thumb: u32, resolution: f64, no_samples: String) -> Failure {
        let why = if self.samples == 0 {
            no_samples
        } else {
            let miss = if self.miss == [0, 0] {
                String::new()
            } else {
                format!(
                    "{} / {} with finger_1 / finger_2 missing its surface, ",
                    self.miss[0], self.miss[1]
                )
            };
            format!(
                "{} within edge_margin + boundary_overshoot of the thumb feature's edge, {} out of travel range, {miss}{} / {} with finger_1 / finger_2 outside its patch or within the margin of its edge",
                self.edge, self.interval, self.outside[0], self.outside[1]
            )
        };
        Failure::NoFeasibleFit {
            thumb,
            samples: self.samples,
            resolution,
            why,
        }
    }
}

/// Constants of the variance minimisation over the thumb distance x: the three distances are
/// (x, a1 + k1 x, a2 + k2 x) with fixed slopes, so the quadratic's curvature is fixed too.
struct VarianceForm {
    /// k_i − mean(1, k1, k2), for the two fingers.
    wc: [f64; 2],
    /// Σ (w_j − mean)², the quadratic's curvature (×3).
    ww: f64,
    inv_ww: f64,
    inv_k: [f64; 2],
}

impl VarianceForm {
    /// The thumb distance x of least variance of (x, a1 + k1 x, a2 + k2 x) among those where
    /// every digit keeps at least `clearance` to travel (the hand descends beside the object)
    /// and no more than its trajectory's in-plane reach: c ≤ x ≤ cap_t, c ≤ a_i + k_i x ≤
    /// cap_i. `None` when no x is.
    #[inline]
    fn least(&self, a: [f64; 2], caps: [f64; 3], clearance: f64) -> Option<f64> {
        let (mut lo, mut hi) = (clearance, caps[0]);
        for i in 0..2 {
            let cap = caps[i + 1];
            if self.inv_k[i] == 0.0 {
                if a[i] < clearance || a[i] > cap {
                    return None;
                }
            } else {
                // Inputs are finite here, so plain comparisons do (f64::max/min also handle NaN).
                let (p, q) = (
                    (clearance - a[i]) * self.inv_k[i],
                    (cap - a[i]) * self.inv_k[i],
                );
                let (p, q) = if p < q { (p, q) } else { (q, p) };
                if p > lo {
                    lo = p;
                }
                if q < hi {
                    hi = q;
                }
            }
        }
        if lo > hi {
            return None;
        }
        // A quadratic in x (the thumb's intercept is 0).
        let x = if self.ww > 1e-18 {
            -(self.wc[0] * a[0] + self.wc[1] * a[1]) * self.inv_ww
        } else {
            0.5 * (lo + hi)
        };
        Some(if x < lo {
            lo
        } else if x > hi {
            hi
        } else {
            x
        })
    }

    fn new(k: [f64; 2]) -> Self {
        let w = [1.0, k[0], k[1]];
        let m = (w[0] + w[1] + w[2]) / 3.0;
        let ww: f64 = w.iter().map(|v| (v - m) * (v - m)).sum();
        VarianceForm {
            wc: [w[1] - m, w[2] - m],
            ww,
            inv_ww: if ww > 1e-18 { 1.0 / ww } else { 0.0 },
            inv_k: k.map(|k| if k.abs() < 1e-12 { 0.0 } else { 1.0 / k }),
        }
    }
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

/// A polygon's (u min, u max, v min, v max).
fn bounds(vertices: &[P2]) -> (f64, f64, f64, f64) {
    vertices.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, e), q| (a.min(q.x), b.max(q.x), c.min(q.y), e.max(q.y)),
    )
}

/// Puts the best `candidates` of `feasible` first, in order: by the useful-decrease rule, the
/// position nearest the centre whose variance is within `useful_decrease` of the least found
/// leads; the others follow by variance, then distance from the centre. `key` gives (squared
/// distance from the centre, variance).
fn rank<T>(
    feasible: &mut [T],
    key: impl Fn(&T) -> (f64, f64),
    useful_decrease: f64,
    candidates: usize,
) {
    let best = feasible
        .iter()
        .map(|f| key(f).1)
        .fold(f64::INFINITY, f64::min);
    let useful = |f: &T| key(f).1 <= best + useful_decrease;
    let order = |a: &T, b: &T| {
        let ((da, va), (db, vb)) = (key(a), key(b));
        useful(b).cmp(&useful(a)).then(if useful(a) {
            da.total_cmp(&db).then(va.total_cmp(&vb))
        } else {
            va.total_cmp(&vb).then(da.total_cmp(&db))
        })
    };
    let n = feasible.len();
    if n == 0 {
        return;
    }
    let k = candidates.clamp(1, n);
    if k < n {
        feasible.select_nth_unstable_by(k - 1, order);
    }
    feasible[..k].sort_by(order);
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
    let rot = choice.axes.rotation();
    let traj = trajectories(hand, preshape);
    let band = height_band(&traj, targets).ok_or(Failure::NoVerticalOverlap)?;
    let thumb = targets[0];
    let Some(thumb_plane) = thumb.plane() else {
        return curved::fit_ranked(hand, preshape, choice, targets, params, candidates);
    };
    let thumb_region = PatchRegion::of(thumb);
    let tb = &thumb_region.basis;
    let d = choice.axes.x;
    // Thumb-tip centre at contact: c0 + u e_u + v e_v.
    let c0 = tb.origin + thumb_plane.normal.into_inner() * r;
    let regions: Vec<PatchRegion> = targets[1..].iter().map(|p| PatchRegion::of(p)).collect();
    let mut fingers = Vec::with_capacity(2);
    for i in 0..2 {
        let p = targets[i + 1];
        let Some(plane) = p.plane() else {
            return curved::fit_ranked(hand, preshape, choice, targets, params, candidates);
        };
        let n = plane.normal.into_inner();
        let closing = rot * traj[i + 1].closing;
        let offset = rot * (traj[i + 1].tip - traj[0].tip);
        let den = n.dot(&closing);
        if den > -1e-9 {
            return Err(Failure::NoFeasibleFit {
                thumb: thumb.id,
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
    let fingers: [FingerLine; 2] = fingers.try_into().ok().expect("two fingers");
    let form = VarianceForm::new([fingers[0].k, fingers[1].k]);

    // Grid over the thumb feature in its plane, centred on its centroid.
    let res = params.sampling_resolution;
    let (umin, umax, vmin, vmax) = bounds(&thumb_region.polygon.vertices);
    let (i0, i1) = ((umin / res).ceil() as i64, (umax / res).floor() as i64);
    let (j0, j1) = ((vmin / res).ceil() as i64, (vmax / res).floor() as i64);
    // The leeway, less a hair so that an exactly centred fit (every distance = leeway) stays in.
    let clearance = hand.leeway * (1.0 - 1e-9);
    let (zlo, zhi) = (band.0 - 0.5 * res, band.1 + 0.5 * res);
    let mut tally = Tally::default();
    // (distance² from the centre, variance, u, v, distances)
    let mut feasible: Vec<(f64, f64, f64, f64, [f64; 3])> = Vec::with_capacity(4096);
    // Contacts keep the edge margin inside their patches. The fitted contacts are the projected
    // model's; the 3-D sweep's may lie a little nearer the edge, so fitting keeps a quarter
    // millimetre more (verification checks the margin itself).
    let margin = if params.contact_margin() > 0.0 {
        params.contact_margin() + 2.5e-4
    } else {
        0.0
    };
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
                match place(
                    u,
                    v,
                    &q_row,
                    traj[0].capacity,
                    &fingers,
                    &form,
                    (clearance, margin),
                ) {
                    Ok((dist, var)) => feasible.push((u * u + v * v, var, u, v, dist)),
                    Err(r) => tally.count(r),
                }
            }
        }
    }
    if feasible.is_empty() {
        let no_samples = format!(
            "the thumb feature has no point at heights {:.4}..{:.4} m",
            band.0, band.1
        );
        return Err(tally.failure(thumb.id, res, no_samples));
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
