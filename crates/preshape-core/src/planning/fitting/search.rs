//! The thumb-sample search both fittings share: what a fit is, why a sample fails and the
//! failure's tally, the least-variance placement along the projected trajectories, and the
//! ranking by the useful-decrease rule.

use crate::config::PlannerParams;
use crate::geometry::{P2, P3};
use crate::planning::failure::Failure;
use nalgebra::Isometry3;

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

/// Why a thumb sample gives no placement.
pub(super) enum Reject {
    /// No thumb distance keeps every digit within its travel.
    Interval,
    /// A finger's projected trajectory misses its (curved) surface.
    Misses(usize),
    /// A finger's contact lies outside its patch or within the margin of its edge.
    Outside(usize),
}

/// How the thumb samples fared, for the failure's message.
#[derive(Debug, Default)]
pub(super) struct Tally {
    /// Samples in the thumb feature at a usable height (and, curved, tilt).
    pub(super) samples: usize,
    /// Of those, within the margin of the thumb feature's edge.
    pub(super) edge: usize,
    /// Curved thumb features: grid points outside the height band or the tilt limit.
    pub(super) other: usize,
    pub(super) interval: usize,
    pub(super) miss: [usize; 2],
    pub(super) outside: [usize; 2],
}

impl Tally {
    pub(super) fn count(&mut self, r: Reject) {
        match r {
            Reject::Interval => self.interval += 1,
            Reject::Misses(f) => self.miss[f] += 1,
            Reject::Outside(f) => self.outside[f] += 1,
        }
    }

    /// The failure when no sample was feasible; `no_samples` says why when none was usable.
    pub(super) fn failure(&self, thumb: u32, resolution: f64, no_samples: String) -> Failure {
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
pub(super) struct VarianceForm {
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
    pub(super) fn least(&self, a: [f64; 2], caps: [f64; 3], clearance: f64) -> Option<f64> {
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

    pub(super) fn new(k: [f64; 2]) -> Self {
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

/// A polygon's (u min, u max, v min, v max).
pub(super) fn bounds(vertices: &[P2]) -> (f64, f64, f64, f64) {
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
pub(super) fn rank<T>(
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

/// The margin fitting keeps inside patches: the contact margin and a quarter millimetre more,
/// since the 3-D sweep's contacts may lie a little nearer the edge than the projected model's.
pub(super) fn fit_margin(params: &PlannerParams) -> f64 {
    if params.contact_margin() > 0.0 {
        params.contact_margin() + 2.5e-4
    } else {
        0.0
    }
}
