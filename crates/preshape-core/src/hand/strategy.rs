//! The two grasp strategy sets (DESIGN.md §3, the paper's Figure 1 table).
//!
//! All digits flex identically; a preshape has two parameters, the flexion parameter θ0 and the
//! abduction α0, and closure is one variable per digit:
//!
//! | set | preshape | closure |
//! | --- | --- | --- |
//! | P1 "clasping" | π/12 < θ0 < π/2, φ0 = π/4, ψ0 = π/6 | θ from θ0 towards π/2 |
//! | P2 "grabbing" | 0 < θ0 < π/2, φ0 = 3π/10 − 3θ0/5, ψ0 = 2φ0/3 | φ from φ0 towards π/2, ψ = 2φ/3 |
//!
//! Closure stops at the trajectory's end or where β3 would pass π.

use crate::hand::{Digit, DigitJoints, HandModel, HandPosture};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, FRAC_PI_6, PI};

/// The paper's two grasp strategy sets (DESIGN.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Strategy {
    /// Closure by the proximal joint ("clasping"): tends to tip contacts.
    P1,
    /// Closure by the middle and distal joints ("grabbing"): wider objects, lateral contacts.
    P2,
}

/// Keeps the solved θ0 strictly inside the table's open intervals.
const OPEN_MARGIN: f64 = 1e-6;

impl Strategy {
    /// P1, then P2.
    pub const ALL: [Strategy; 2] = [Strategy::P1, Strategy::P2];

    /// The message constant (`STRATEGY_P1 = 1`, `STRATEGY_P2 = 2`).
    pub fn code(self) -> u8 {
        match self {
            Strategy::P1 => 1,
            Strategy::P2 => 2,
        }
    }

    /// `P1` or `P2`.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::P1 => "P1",
            Strategy::P2 => "P2",
        }
    }

    /// The open interval of the flexion parameter θ0.
    pub fn theta0_range(self) -> (f64, f64) {
        match self {
            Strategy::P1 => (PI / 12.0, FRAC_PI_2),
            Strategy::P2 => (0.0, FRAC_PI_2),
        }
    }

    /// The preshape joints of every digit for flexion parameter θ0.
    pub fn preshape_joints(self, theta0: f64) -> DigitJoints {
        match self {
            Strategy::P1 => DigitJoints {
                theta: theta0,
                phi: FRAC_PI_4,
                psi: FRAC_PI_6,
            },
            Strategy::P2 => {
                let phi = 3.0 * PI / 10.0 - 3.0 * theta0 / 5.0;
                DigitJoints {
                    theta: theta0,
                    phi,
                    psi: 2.0 * phi / 3.0,
                }
            }
        }
    }

    /// The closure variable's value at the preshape (θ0 for P1, φ0 for P2).
    pub fn closure_start(self, theta0: f64) -> f64 {
        match self {
            Strategy::P1 => theta0,
            Strategy::P2 => self.preshape_joints(theta0).phi,
        }
    }

    /// Where closure stops: π/2, or earlier where β3 would pass π.
    pub fn closure_end(self, theta0: f64) -> f64 {
        match self {
            // β3 = θ + 5π/12 reaches π only at θ = 7π/12 > π/2.
            Strategy::P1 => FRAC_PI_2,
            // β3 = θ0 + 5φ/3 = π at φ = 3(π − θ0)/5.
            Strategy::P2 => FRAC_PI_2.min(3.0 * (PI - theta0) / 5.0),
        }
    }

    /// A digit's joints at closure variable `q` (θ for P1, φ for P2).
    pub fn joints_at(self, theta0: f64, q: f64) -> DigitJoints {
        match self {
            Strategy::P1 => DigitJoints {
                theta: q,
                phi: FRAC_PI_4,
                psi: FRAC_PI_6,
            },
            Strategy::P2 => DigitJoints {
                theta: theta0,
                phi: q,
                psi: 2.0 * q / 3.0,
            },
        }
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A chosen preshape: strategy, flexion parameter and abduction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Preshape {
    /// Whose preshape range and coupling.
    pub strategy: Strategy,
    /// The flexion parameter θ0, rad.
    pub theta0: f64,
    /// The fingers' abduction α0, rad.
    pub abduction: f64,
}

impl Preshape {
    /// The preshape's joint values.
    pub fn posture(&self) -> HandPosture {
        let j = self.strategy.preshape_joints(self.theta0);
        HandPosture {
            abduction: self.abduction,
            thumb: j,
            finger_1: j,
            finger_2: j,
        }
    }

    /// The closure variable's range, preshape to end of trajectory.
    pub fn closure_range(&self) -> (f64, f64) {
        (
            self.strategy.closure_start(self.theta0),
            self.strategy.closure_end(self.theta0),
        )
    }

    /// Every digit's joints at closure value `q` of this strategy.
    pub fn joints_at(&self, q: f64) -> DigitJoints {
        self.strategy.joints_at(self.theta0, q)
    }

    /// The posture with each digit at its own closure value (thumb, finger_1, finger_2).
    pub fn posture_at(&self, q: [f64; 3]) -> HandPosture {
        HandPosture {
            abduction: self.abduction,
            thumb: self.joints_at(q[0]),
            finger_1: self.joints_at(q[1]),
            finger_2: self.joints_at(q[2]),
        }
    }
}

/// A preshape closed along one strategy's finger trajectories: normally its own, but the paper's
/// Figure 4(d) closes P1's preshape along P2's (middle and distal joints actuated) to show that
/// the trajectories, not the preshape alone, decide whether a grasp reaches the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closure {
    /// The preshape the digits start from.
    pub preshape: Preshape,
    /// The strategy whose closure rule moves the digits.
    pub by: Strategy,
}

/// A preshape whose joints are not on another strategy's trajectories.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{by} trajectories cannot start from a {from} preshape: its joints are not on them")]
pub struct IncompatibleClosure {
    /// The preshape's strategy.
    pub from: Strategy,
    /// The strategy asked to close it.
    pub by: Strategy,
}

impl Closure {
    /// `by`'s trajectories from `preshape`. They must pass through the preshape's joints: P1's
    /// keep φ = π/4, ψ = π/6; P2's keep θ and ψ = 2φ/3 (which P1's preshape satisfies too).
    pub fn new(preshape: Preshape, by: Strategy) -> Result<Self, IncompatibleClosure> {
        let j = preshape.strategy.preshape_joints(preshape.theta0);
        let on = match by {
            Strategy::P1 => (j.phi - FRAC_PI_4).abs() < 1e-12 && (j.psi - FRAC_PI_6).abs() < 1e-12,
            Strategy::P2 => (j.psi - 2.0 * j.phi / 3.0).abs() < 1e-12,
        };
        if on {
            Ok(Closure { preshape, by })
        } else {
            Err(IncompatibleClosure {
                from: preshape.strategy,
                by,
            })
        }
    }

    /// The preshape closed along its own strategy's trajectories.
    pub fn own(preshape: Preshape) -> Self {
        Closure {
            preshape,
            by: preshape.strategy,
        }
    }

    /// The fingers' abduction, rad (fixed during closure).
    pub fn abduction(&self) -> f64 {
        self.preshape.abduction
    }

    /// The closure variable's range (θ for P1's rule, φ for P2's), preshape to end of
    /// trajectory, where β3 would pass π or the variable reaches π/2.
    pub fn closure_range(&self) -> (f64, f64) {
        let t0 = self.preshape.theta0;
        let j = self.preshape.strategy.preshape_joints(t0);
        let start = match self.by {
            Strategy::P1 => j.theta,
            Strategy::P2 => j.phi,
        };
        (start, self.by.closure_end(t0))
    }

    /// Every digit's joints at closure value `q` of the `by` strategy.
    pub fn joints_at(&self, q: f64) -> DigitJoints {
        self.by.joints_at(self.preshape.theta0, q)
    }
}

/// The preshape aperture: thumb-tip centre to the midpoint of the two fingertip centres.
pub fn aperture(hand: &HandModel, strategy: Strategy, theta0: f64, abduction: f64) -> f64 {
    let j = strategy.preshape_joints(theta0);
    let t = hand.fingertip(Digit::Thumb, &j, abduction);
    let f1 = hand.fingertip(Digit::Finger1, &j, abduction);
    let f2 = hand.fingertip(Digit::Finger2, &j, abduction);
    (nalgebra::center(&f1, &f2) - t).norm()
}

/// An aperture the strategy cannot open to at this abduction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{strategy} cannot open to an aperture of {aperture:.4} m at abduction {abduction:.3} rad: its range there is [{min:.4}, {max:.4}] m")]
pub struct ApertureOutOfRange {
    /// The strategy.
    pub strategy: Strategy,
    /// The aperture asked for, m.
    pub aperture: f64,
    /// At this abduction, rad.
    pub abduction: f64,
    /// The smallest aperture the strategy reaches there, m.
    pub min: f64,
    /// The largest, m.
    pub max: f64,
}

/// Solves the flexion parameter θ0 that opens the hand to `target` aperture. The aperture falls
/// strictly as θ0 rises over either strategy's range (every link swings inward), so the root is
/// unique and bisection finds it to machine precision.
pub fn flexion_for_aperture(
    hand: &HandModel,
    strategy: Strategy,
    abduction: f64,
    target: f64,
) -> Result<f64, ApertureOutOfRange> {
    let (lo, hi) = strategy.theta0_range();
    let (lo, hi) = (lo + OPEN_MARGIN, hi - OPEN_MARGIN);
    let f = |t: f64| aperture(hand, strategy, t, abduction) - target;
    let (flo, fhi) = (f(lo), f(hi));
    if !(target.is_finite() && flo >= 0.0 && fhi <= 0.0) {
        return Err(ApertureOutOfRange {
            strategy,
            aperture: target,
            abduction,
            min: fhi + target,
            max: flo + target,
        });
    }
    // Safeguarded Newton (secant derivative): converges in a few steps, falls back to bisection
    // whenever a step leaves the bracket.
    let (mut a, mut b) = (lo, hi);
    let mut t = 0.5 * (a + b);
    for _ in 0..100 {
        let ft = f(t);
        if ft.abs() < 1e-15 {
            return Ok(t);
        }
        if ft > 0.0 {
            a = t;
        } else {
            b = t;
        }
        let h = 1e-7;
        let slope = (f(t + h) - ft) / h;
        let next = t - ft / slope;
        t = if slope < 0.0 && next > a && next < b {
            next
        } else {
            0.5 * (a + b)
        };
        if b - a < 1e-14 {
            break;
        }
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p1_lower_bound_and_p2_coupling_give_a_vertical_distal_link() {
        let b = Strategy::P1.preshape_joints(PI / 12.0).betas();
        assert!((b[2] - FRAC_PI_2).abs() < 1e-12);
        for t in [0.1, 0.5, 1.0, 1.5] {
            let b = Strategy::P2.preshape_joints(t).betas();
            assert!((b[2] - FRAC_PI_2).abs() < 1e-12, "θ0 = {t}: β3 = {}", b[2]);
        }
    }

    #[test]
    fn closure_stops_where_beta3_would_pass_pi() {
        // P2 with θ0 = 1.2: β3 = 1.2 + 5φ/3 = π at φ = 3(π − 1.2)/5 = 1.16496 < π/2.
        let end = Strategy::P2.closure_end(1.2);
        assert!((end - 3.0 * (PI - 1.2) / 5.0).abs() < 1e-12);
        let b = Strategy::P2.joints_at(1.2, end).betas();
        assert!((b[2] - PI).abs() < 1e-12);
        // θ0 = 0.3 ≤ π/6: φ reaches π/2 first.
        assert_eq!(Strategy::P2.closure_end(0.3), FRAC_PI_2);
        assert_eq!(Strategy::P1.closure_end(0.5), FRAC_PI_2);
    }

    #[test]
    fn aperture_matches_hand_computation_and_inverts() {
        let hand = HandModel::default();
        // P1, θ0 = π/4, α = 0: r = 0.045 cos45° + 0.028 cos90° + 0.020 cos120°
        //   = 0.0318198 + 0 − 0.010 = 0.0218198; aperture = 0.060 + 2r = 0.1036396.
        let a = aperture(&hand, Strategy::P1, FRAC_PI_4, 0.0);
        assert!((a - 0.103_639_6).abs() < 1e-6, "{a}");
        let t = flexion_for_aperture(&hand, Strategy::P1, 0.0, a).unwrap();
        assert!((t - FRAC_PI_4).abs() < 1e-9);
        // P2 cannot open beyond θ0 → 0: r = 0.045 + 0.028 cos54° = 0.0614580, aperture 0.182916.
        let e = flexion_for_aperture(&hand, Strategy::P2, 0.0, 0.19).unwrap_err();
        assert!((e.max - 0.182_916).abs() < 1e-5, "{e}");
        assert!(e.to_string().contains("P2 cannot open"));
    }
}
