//! The fingertip trajectories at a preshape, and the band of heights where they and their
//! features overlap most.

use crate::geometry::{P3, V3};
use crate::hand::Preshape;
use crate::hand::{Digit, HandModel};
use crate::surface::SurfacePatch;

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
pub(super) const EXTENT_SAMPLES: usize = 64;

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
pub(super) fn trajectories_at_preshape(
    hand: &HandModel,
    preshape: &Preshape,
) -> [DigitTrajectory; 3] {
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
