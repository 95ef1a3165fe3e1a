//! Fitting on curved features (paper §2.2 on curves, §2.3): the same variance-of-projected-
//! distances metric and useful-decrease rule, with thumb contacts sampled over the curved patch
//! in its chart and the distances measured to the true curved traces, not to chords. Where the
//! thumb's feature is curved, the palm turns with each sample, so that the thumb's projected
//! trajectory stays normal to its trace at its contact.
//!
//! Each finger's projected trajectory is a horizontal ray from its fingertip at the preshape;
//! its distance to the feature is where a sphere of the fingertip's radius moving along it first
//! touches the surface. That distance is no longer affine in the thumb's, so the least-variance
//! placement is found by Newton steps on its linearisation (exact in one step on planes).

use super::search::{bounds, fit_margin, rank, Fit, Reject, Tally, VarianceForm};
use super::trajectory::{height_band, trajectories, trajectories_at_preshape, DigitTrajectory};
use crate::config::PlannerParams;
use crate::geometry::{horizontal_direction, P2, P3, V3};
use crate::hand::{HandModel, Preshape, Strategy};
use crate::planning::failure::Failure;
use crate::planning::preshape_choice::{self, PalmAxes, PreshapeChoice};
use crate::surface::{SurfacePatch, SurfaceRegion};
use nalgebra::{Isometry3, Translation3};

/// A thumb contact: the surface point, its outward normal, the palm axes it implies and its
/// chart coordinates (its distance from the patch centre is their length).
#[derive(Debug, Clone, Copy)]
struct ThumbSample {
    s: P3,
    n: V3,
    axes: PalmAxes,
    q: P2,
}

/// The least-variance placement for one thumb sample.
#[derive(Debug, Clone, Copy)]
struct Placement {
    distances: [f64; 3],
    variance: f64,
    thumb_tip: P3,
    /// Outward normals at the fingers' contacts.
    normals: [V3; 2],
}

/// Newton steps on the thumb's distance; 1e-7 m is far below the sampling.
const NEWTON_STEPS: usize = 6;

/// About how many samples the coarse grid over a thumb feature has.
const COARSE_SAMPLES: f64 = 128.0;

/// The coarsest grid spacing, in sampling_resolution steps.
const MAX_STRIDE: i64 = 16;

/// The fingers' regions and the per-finger constants of one preshape.
struct Fingers<'a> {
    regions: [&'a SurfaceRegion; 2],
    traj: &'a [DigitTrajectory; 3],
    r: f64,
}

impl Fingers<'_> {
    /// The thumb's distance minimising the variance of the three projected distances, and the
    /// placement there; fingers' contacts inside their patches by `margin`. With `clearance`,
    /// every distance at least that and within the digit's travel; without, unbounded.
    fn place(
        &self,
        t: &ThumbSample,
        clearance: Option<f64>,
        margin: f64,
    ) -> Result<Placement, Reject> {
        let bounded = clearance.is_some();
        let clearance = clearance.unwrap_or(f64::NEG_INFINITY);
        let traj = self.traj;
        let rot = t.axes.rotation();
        let x = t.axes.x;
        let c_t = t.s + t.n * self.r;
        let delta = [1, 2].map(|i| rot * (traj[i].tip - traj[0].tip));
        let dirs = [1, 2].map(|i| rot * traj[i].closing);
        let cap = if bounded {
            [traj[1].capacity, traj[2].capacity]
        } else {
            [f64::INFINITY; 2]
        };
        let cap_t = if bounded {
            traj[0].capacity
        } else {
            f64::INFINITY
        };
        let mut d = 0.5 * traj[0].capacity;
        let (mut a, mut normals, mut hits) = ([0.0; 2], [V3::zeros(); 2], [P3::origin(); 2]);
        let mut converged = false;
        for step in 0..NEWTON_STEPS {
            let k;
            (a, k, normals, hits) = self.touches(c_t - x * d, &delta, &dirs, &x)?;
            if converged || step == NEWTON_STEPS - 1 {
                break;
            }
            // The linearised distances a_i + k_i (d' − d): feasible d' and the least variance.
            let b = [a[0] - k[0] * d, a[1] - k[1] * d];
            let dn = VarianceForm::new(k)
                .least(b, [cap_t, cap[0], cap[1]], clearance)
                .ok_or(Reject::Interval)?;
            // Evaluated once more at the new d, so that the distances are the placement's.
            converged = (dn - d).abs() < 1e-7;
            d = dn;
        }
        let dist = [d, a[0], a[1]];
        let caps = [cap_t, cap[0], cap[1]];
        // The placement's own distances, not the linearisation's, must be in range.
        if dist
            .iter()
            .zip(caps)
            .any(|(v, c)| *v < clearance - 1e-9 || *v > c + 1e-9)
        {
            return Err(Reject::Interval);
        }
        for (i, (region, hit)) in self.regions.iter().zip(&hits).enumerate() {
            if !region.inside_by(&region.shape.closest(hit), margin) {
                return Err(Reject::Outside(i));
            }
        }
        let m = dist.iter().sum::<f64>() / 3.0;
        let variance = dist.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 3.0;
        Ok(Placement {
            distances: dist,
            variance,
            thumb_tip: c_t - x * d,
            normals,
        })
    }

    /// Where each finger's fingertip, its trajectory starting at `tip` + δ_i along `dirs[i]`,
    /// touches its surface: the distance a_i, the rate k_i at which the touch moves as the hand
    /// moves back along x, the normal and the point there.
    #[allow(clippy::type_complexity)]
    fn touches(
        &self,
        tip: P3,
        delta: &[V3; 2],
        dirs: &[V3; 2],
        x: &V3,
    ) -> Result<([f64; 2], [f64; 2], [V3; 2], [P3; 2]), Reject> {
        let (mut a, mut k) = ([0.0; 2], [0.0; 2]);
        let (mut normals, mut hits) = ([V3::zeros(); 2], [P3::origin(); 2]);
        for i in 0..2 {
            let o = tip + delta[i];
            let shape = &self.regions[i].shape;
            let ti = shape
                .offset_hit(&o, &dirs[i], self.r)
                .ok_or(Reject::Misses(i))?;
            let h = o + dirs[i] * ti;
            let n = shape.normal_at(&h);
            let den = n.dot(&dirs[i]);
            if den > -1e-6 {
                return Err(Reject::Misses(i));
            }
            // Moving the hand back by δ along x moves the touch by δ (n·x)/(n·dir).
            (a[i], k[i], normals[i], hits[i]) = (ti, n.dot(x) / den, n, h);
        }
        Ok((a, k, normals, hits))
    }
}

/// The thumb contact at chart point `q` of its region, or why none is there: outside its patch
/// by the margin, too steep for the aperture plane, or not in the height band.
fn thumb_sample(
    region: &SurfaceRegion,
    fixed_axes: Option<&PalmAxes>,
    q: P2,
    r: f64,
    band: (f64, f64),
    max_tilt: f64,
) -> Option<ThumbSample> {
    let s = region.point_at(&q);
    let n = region.shape.normal_at(&s);
    let zc = s.z + n.z * r;
    if zc < band.0 || zc > band.1 {
        return None;
    }
    if n.z.clamp(-1.0, 1.0).asin().abs() > max_tilt {
        return None;
    }
    let axes = match fixed_axes {
        Some(a) => *a,
        None => PalmAxes::from_opposition(-horizontal_direction(&n)?),
    };
    Some(ThumbSample { s, n, axes, q })
}

fn regions(targets: [&SurfacePatch; 3]) -> Result<[SurfaceRegion; 3], Failure> {
    let [a, b, c] = targets.map(SurfaceRegion::of);
    Ok([a?, b?, c?])
}

/// [`super::fit_ranked`](super::planar::fit_ranked) for candidate sets with a curved feature.
/// `traj` and `band` are the preshape's trajectories and their height band, as the caller
/// found them.
pub(super) fn fit_ranked(
    hand: &HandModel,
    traj: &[DigitTrajectory; 3],
    band: (f64, f64),
    choice: &PreshapeChoice,
    targets: [&SurfacePatch; 3],
    params: &PlannerParams,
    candidates: usize,
) -> Result<Vec<Fit>, Failure> {
    let r = hand.fingertip_radius;
    let regions = regions(targets)?;
    let fingers = Fingers {
        regions: [&regions[1], &regions[2]],
        traj,
        r,
    };
    let res = params.sampling_resolution;
    let mut search = Search {
        thumb: &regions[0],
        fingers: &fingers,
        fixed_axes: targets[0].is_planar().then_some(&choice.axes),
        res,
        r,
        zband: (band.0 - 0.5 * res, band.1 + 0.5 * res),
        max_tilt: params.max_normal_tilt,
        clearance: hand.leeway * (1.0 - 1e-9),
        margin: fit_margin(params),
        tally: Tally::default(),
        feasible: Vec::new(),
        seen: std::collections::HashSet::new(),
    };
    search.coarse_to_fine(params.useful_decrease);
    let Search {
        tally,
        mut feasible,
        ..
    } = search;
    if feasible.is_empty() {
        let no_samples = format!(
            "no point of the thumb feature faces the aperture plane within max_normal_tilt at heights {:.4}..{:.4} m ({} outside)",
            band.0, band.1, tally.other
        );
        return Err(tally.failure(targets[0].id, res, no_samples));
    }
    let samples = tally.samples;
    let n_feasible = feasible.len();
    rank(
        &mut feasible,
        Search::key,
        params.useful_decrease,
        candidates,
    );
    Ok(feasible
        .iter()
        .take(candidates.max(1))
        .map(|(_, t, p)| {
            let origin = p.thumb_tip - t.axes.rotation() * traj[0].tip.coords;
            Fit {
                wrist: Isometry3::from_parts(
                    Translation3::from(origin.coords),
                    t.axes.quaternion(),
                ),
                thumb_contact: t.s,
                distances: p.distances,
                variance: p.variance,
                band,
                samples,
                feasible: n_feasible,
            }
        })
        .collect())
}

/// A feasible thumb sample: its grid cell, the sample and the placement there.
type Candidate = ((i64, i64), ThumbSample, Placement);

/// The thumb samples of a curved fit: which grid cells were tried, the feasible ones, and
/// how the others failed.
struct Search<'a> {
    thumb: &'a SurfaceRegion,
    fingers: &'a Fingers<'a>,
    fixed_axes: Option<&'a PalmAxes>,
    res: f64,
    r: f64,
    zband: (f64, f64),
    max_tilt: f64,
    clearance: f64,
    margin: f64,
    tally: Tally,
    feasible: Vec<Candidate>,
    seen: std::collections::HashSet<(i64, i64)>,
}

impl Search<'_> {
    /// Ranking: nearest the chart's centre, then least variance.
    fn key(f: &Candidate) -> (f64, f64) {
        (f.1.q.coords.norm_squared(), f.2.variance)
    }

    fn try_at(&mut self, i: i64, j: i64) {
        if !self.seen.insert((i, j)) {
            return;
        }
        let q = P2::new(i as f64 * self.res, j as f64 * self.res);
        if !self.thumb.polygon.contains(&q, 0.0) {
            return;
        }
        let sample = thumb_sample(
            self.thumb,
            self.fixed_axes,
            q,
            self.r,
            self.zband,
            self.max_tilt,
        );
        let Some(t) = sample else {
            self.tally.other += 1;
            return;
        };
        self.tally.samples += 1;
        if !self.thumb.polygon.inside_by(&q, self.margin) {
            self.tally.edge += 1;
            return;
        }
        match self.fingers.place(&t, Some(self.clearance), self.margin) {
            Ok(p) => self.feasible.push(((i, j), t, p)),
            Err(r) => self.tally.count(r),
        }
    }

    /// Coarse to fine: the grid at a stride that gives about COARSE_SAMPLES samples, halved
    /// until something is feasible (a small patch, a feasible strip narrower than the stride);
    /// then, the stride halving again down to the full grid, the eight neighbours of the best
    /// so far. The variance varies smoothly over a patch, so this finds what the full grid
    /// would at a fraction of the samples.
    fn coarse_to_fine(&mut self, useful_decrease: f64) {
        let res = self.res;
        let (umin, umax, vmin, vmax) = bounds(&self.thumb.polygon.vertices);
        let (i0, i1) = ((umin / res).ceil() as i64, (umax / res).floor() as i64);
        let (j0, j1) = ((vmin / res).ceil() as i64, (vmax / res).floor() as i64);
        let cells = ((i1 - i0 + 1).max(1) * (j1 - j0 + 1).max(1)) as f64;
        let mut stride: i64 = 1;
        while stride < MAX_STRIDE && cells / ((stride * stride) as f64) > COARSE_SAMPLES {
            stride *= 2;
        }
        loop {
            let on = |k: i64| k.rem_euclid(stride) == 0;
            for j in (j0..=j1).filter(|j| on(*j)) {
                for i in (i0..=i1).filter(|i| on(*i)) {
                    self.try_at(i, j);
                }
            }
            if !self.feasible.is_empty() || stride == 1 {
                break;
            }
            stride /= 2;
        }
        while stride > 1 && !self.feasible.is_empty() {
            stride /= 2;
            rank(&mut self.feasible, Self::key, useful_decrease, 1);
            let (ci, cj) = self.feasible[0].0;
            for dj in [-stride, 0, stride] {
                for di in [-stride, 0, stride] {
                    self.try_at(ci + di, cj + dj);
                }
            }
        }
    }
}

/// Abduction for curved finger features (paper §2.2: "the fingers spread around the curve"):
/// where each finger meets its feature depends on the abduction itself, so the choice's
/// normal-driven abduction is iterated to a fixed point at the nominal placement (the thumb at
/// the usable point of its feature nearest the centre, the hand at least variance): each round
/// takes the mean of the angles at which the fingers would meet their contacts' normals. For
/// planar finger features it is the choice's unchanged.
pub fn refine_abduction(
    hand: &HandModel,
    strategy: Strategy,
    choice: &PreshapeChoice,
    targets: [&SurfacePatch; 3],
    params: &PlannerParams,
) -> Result<(PreshapeChoice, Preshape), Failure> {
    let ch = choice.clone();
    let pre = preshape_choice::for_strategy(&ch, strategy, hand)?;
    if targets[1..].iter().all(|p| p.is_planar()) {
        return Ok((ch, pre));
    }
    let regions = regions(targets)?;
    let r = hand.fingertip_radius;
    let fixed_axes = targets[0].is_planar().then_some(&choice.axes);
    let [lo, hi] = hand.joint_limits.abduction;
    // The nominal thumb contact, at the first preshape's height band: the abduction moves the
    // band little, and where the fingers meet their curves not at all on a vertical surface.
    let traj = trajectories(hand, &pre);
    let Some(band) = height_band(&traj, targets) else {
        return Ok((ch, pre));
    };
    let Some(t) = nominal_sample(&regions[0], fixed_axes, r, band, params) else {
        return Ok((ch, pre));
    };
    // h(α) = (the abduction at which the fingers would meet their contacts' normals) − α, its
    // root by secant steps from a first fixed-point step; each evaluation costs a preshape and
    // one placement (the trajectories' extents are not needed here).
    let eval = |alpha: f64| -> Option<Abduction> {
        let mut c = ch.clone();
        c.abduction = alpha;
        let p = preshape_choice::for_strategy(&c, strategy, hand).ok()?;
        let traj = trajectories_at_preshape(hand, &p);
        let fingers = Fingers {
            regions: [&regions[1], &regions[2]],
            traj: &traj,
            r,
        };
        // Where the fingers meet their curves, whether or not the preshape's travel suffices
        // there: fitting decides that.
        let pl = fingers.place(&t, None, 0.0).ok()?;
        let angle =
            |n: &V3| horizontal_direction(n).map(|h| h.dot(&t.axes.y).atan2(h.dot(&t.axes.x)));
        let ideal = [angle(&pl.normals[0])?, -angle(&pl.normals[1])?];
        Some((0.5 * (ideal[0] + ideal[1]) - alpha, ideal, c, p))
    };
    let Some(cur) = eval(ch.abduction) else {
        return Ok((ch, pre));
    };
    let (_, mut ch, pre, ideal) = secant(&eval, cur, lo, hi);
    ch.finger_angle_error = [
        (ideal[0] - ch.abduction).abs(),
        (ideal[1] - ch.abduction).abs(),
    ];
    ch.ideal_abduction = ideal;
    Ok((ch, pre))
}

/// h(α) (the abduction at which the fingers would meet their contacts' normals, less α), the
/// fingers' ideal abductions, and the choice and preshape at α.
type Abduction = (f64, [f64; 2], PreshapeChoice, Preshape);

/// The root of h by secant steps from a first fixed-point step, at most eight, within the
/// abduction's limits: the best evaluation as (|h|, choice, preshape, ideal abductions).
fn secant(
    eval: &dyn Fn(f64) -> Option<Abduction>,
    mut cur: Abduction,
    lo: f64,
    hi: f64,
) -> (f64, PreshapeChoice, Preshape, [f64; 2]) {
    let mut prev: Option<(f64, f64)> = None;
    let mut best = (cur.0.abs(), cur.2.clone(), cur.3, cur.1);
    for _ in 0..8 {
        let (h, alpha) = (cur.0, cur.2.abduction);
        if h.abs() < 1e-4 {
            break;
        }
        let next = match prev {
            Some((pa, ph)) if (h - ph).abs() > 1e-12 => alpha - h * (alpha - pa) / (h - ph),
            _ => alpha + h,
        }
        .clamp(lo, hi);
        if (next - alpha).abs() < 1e-6 {
            break;
        }
        let Some(e) = eval(next) else {
            break;
        };
        prev = Some((alpha, h));
        cur = e;
        if cur.0.abs() < best.0 {
            best = (cur.0.abs(), cur.2.clone(), cur.3, cur.1);
        }
    }
    best
}

/// The usable thumb sample nearest the thumb feature's centre, on a 2 mm grid, searched in
/// square rings outwards until no nearer one can follow.
fn nominal_sample(
    region: &SurfaceRegion,
    fixed_axes: Option<&PalmAxes>,
    r: f64,
    band: (f64, f64),
    params: &PlannerParams,
) -> Option<ThumbSample> {
    const STEP: f64 = 2e-3;
    let margin = params.contact_margin();
    let mut best: Option<ThumbSample> = None;
    let reach = region
        .polygon
        .vertices
        .iter()
        .map(|v| v.coords.norm())
        .fold(0.0, f64::max);
    let n = (reach / STEP).ceil() as i64;
    for k in 0..=n {
        // Every point of ring k is at least k steps from the centre.
        if best.is_some_and(|b| b.q.coords.norm() <= k as f64 * STEP) {
            break;
        }
        for j in -k..=k {
            for i in -k..=k {
                if i.abs() != k && j.abs() != k {
                    continue;
                }
                let q = P2::new(i as f64 * STEP, j as f64 * STEP);
                if best.is_some_and(|b| b.q.coords.norm_squared() <= q.coords.norm_squared())
                    || !region.polygon.inside_by(&q, margin)
                {
                    continue;
                }
                if let Some(t) =
                    thumb_sample(region, fixed_axes, q, r, band, params.max_normal_tilt)
                {
                    best = Some(t);
                }
            }
        }
    }
    best
}
