//! Ferrari & Canny's ε (1992): the radius of the largest ball about the origin inside the grasp
//! wrench space, the set of net wrenches the contacts can apply with bounded forces. ε > 0 is 3-D
//! force closure (any disturbing wrench, out of the aperture plane too, can be resisted); its
//! size says how much wrench the weakest direction takes for a unit of contact force.
//!
//! Each contact pushes along its inward normal with Coulomb friction μ: its cone is linearised by
//! `cone_edges` forces of unit normal component, `d + μ (cos φ t₁ + sin φ t₂)`. The pyramid lies
//! inside the circular cone and contains the cone of friction μ·cos(π/edges), so the ε here lies
//! between the true ε at those two coefficients (8 edges: μ·0.924). Torques are taken about the
//! object's centre and divided by its radius ([`WrenchFrame`]), so a force and a torque of one
//! unit weigh the same and ε has no unit.
//!
//! The L1 ε (the sum of the contacts' normal forces at most 1) is over the hull of every
//! contact's edge wrenches. The L∞ ε (each contact's normal force at most 1, independently: what
//! a hand whose digits each push up to their own limit can do) is over the Minkowski sum of the
//! contacts' cones cut at unit normal force, the hull of every sum of one point per contact
//! (the origin or an edge wrench): (edges + 1)^contacts points, 125 for three contacts at 4
//! edges. Its set holds the L1 one and lies inside n times it, so L1 ≤ L∞ ≤ n · L1. Its hull
//! costs about 600 times the L1 one's (docs/PERFORMANCE.md), so a grasp's published ε is L1.

use super::hull::{origin_depth, W};
pub use crate::config::MAX_CONE_EDGES;
use crate::geometry::{P3, V3};

/// The most contacts: the hull's facets grow fast with the wrenches (a hand's three digits
/// give 24).
pub const MAX_CONTACTS: usize = 4;

/// A contact: where, and the surface's outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchContact {
    /// On the object's surface, m.
    pub point: P3,
    /// Outward unit normal of the surface; the digit pushes along its reverse.
    pub normal: V3,
}

/// Where torques are taken and how they are scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchFrame {
    /// The object's centre, m.
    pub origin: P3,
    /// The object's radius about it, m: a torque is divided by it.
    pub radius: f64,
}

/// Each contact's edge wrenches (force, torque / radius).
pub fn edge_wrenches(
    contacts: &[WrenchContact],
    frame: &WrenchFrame,
    friction: f64,
    edges: usize,
) -> Vec<Vec<W>> {
    contacts
        .iter()
        .map(|c| {
            let push = -c.normal.normalize();
            let (t1, t2) = tangents(&push);
            let arm = (c.point - frame.origin) / frame.radius;
            (0..edges)
                .map(|j| {
                    let phi = std::f64::consts::TAU * j as f64 / edges as f64;
                    let f = push + friction * (phi.cos() * t1 + phi.sin() * t2);
                    let t = arm.cross(&f);
                    [f.x, f.y, f.z, t.x, t.y, t.z]
                })
                .collect()
        })
        .collect()
}

/// ε (L1) of up to [`MAX_CONTACTS`] `contacts` with friction coefficient `friction` and `edges`
/// cone edges each (3 to [`MAX_CONE_EDGES`]); 0 without 3-D force closure. `None` for inputs
/// outside those ranges, and when the hull cannot be oriented ([`origin_depth`]).
pub fn epsilon_l1(
    contacts: &[WrenchContact],
    frame: &WrenchFrame,
    friction: f64,
    edges: usize,
) -> Option<f64> {
    origin_depth(&wrenches(contacts, frame, friction, edges)?.concat())
}

/// The most points the L∞ set is built from: three contacts at up to 6 edges (343), four at 3.
pub const MAX_LINF_POINTS: usize = 343;

/// ε (L∞) of `contacts`, as [`epsilon_l1`] takes them; `None` also when the set would have more
/// than [`MAX_LINF_POINTS`] points.
pub fn epsilon_linf(
    contacts: &[WrenchContact],
    frame: &WrenchFrame,
    friction: f64,
    edges: usize,
) -> Option<f64> {
    let per_contact = wrenches(contacts, frame, friction, edges)?;
    let n: usize = per_contact.iter().map(|w| w.len() + 1).product();
    if n > MAX_LINF_POINTS {
        return None;
    }
    let mut sums: Vec<W> = vec![[0.0; 6]];
    for edge_wrenches in &per_contact {
        sums = sums
            .iter()
            .flat_map(|s| {
                let moved = edge_wrenches
                    .iter()
                    .map(|w| std::array::from_fn(|k| s[k] + w[k]));
                std::iter::once(*s).chain(moved)
            })
            .collect();
    }
    origin_depth(&sums)
}

/// The edge wrenches, or `None` for a frame, friction or cone nothing can be computed in.
fn wrenches(
    contacts: &[WrenchContact],
    frame: &WrenchFrame,
    friction: f64,
    edges: usize,
) -> Option<Vec<Vec<W>>> {
    let ok = frame.radius.is_finite() && frame.radius > 0.0 && friction.is_finite();
    (ok && (3..=MAX_CONE_EDGES).contains(&edges) && (1..=MAX_CONTACTS).contains(&contacts.len()))
        .then(|| edge_wrenches(contacts, frame, friction.max(0.0), edges))
}

/// Two unit vectors completing `n` to an orthonormal basis.
fn tangents(n: &V3) -> (V3, V3) {
    let helper = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let t1 = n.cross(&helper).normalize();
    (t1, n.cross(&t1))
}
