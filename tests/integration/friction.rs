//! The exact least-friction computation against analytic cases and an independent LP peer
//! (bisection on μ with a feasibility LP from microlp).

use crate::common::lp_min_friction;
use preshape_core::geometry::{P2, V2};
use preshape_core::planning::quality::{min_friction, PlanarContact};

fn c(x: f64, y: f64, nx: f64, ny: f64) -> PlanarContact {
    PlanarContact {
        point: P2::new(x, y),
        push: V2::new(nx, ny).normalize(),
    }
}

#[test]
fn antipodal_pair_needs_tan_beta() {
    for beta_deg in [0.0f64, 10.0, 25.0, 40.0, 60.0] {
        let b = beta_deg.to_radians();
        // Parallel opposed normals along x; the contact line makes angle β with them.
        let pair = [c(0.0, 0.0, 1.0, 0.0), c(0.05, 0.05 * b.tan(), -1.0, 0.0)];
        let mu = min_friction(&pair).unwrap();
        assert!((mu - b.tan()).abs() < 1e-9, "β = {beta_deg}°: μ = {mu}");
        // The same with the contact line along x and the normals tilted by β.
        let pair = [
            c(0.0, 0.0, b.cos(), b.sin()),
            c(0.03, 0.0, -b.cos(), b.sin()),
        ];
        let mu = min_friction(&pair).unwrap();
        assert!(
            (mu - b.tan()).abs() < 1e-9,
            "β = {beta_deg}° (tilted): μ = {mu}"
        );
    }
}

#[test]
fn equilateral_midline_contacts_need_no_friction() {
    // An equilateral triangle of side 60 mm; contacts at the midpoints of its sides, pushing
    // along the inward normals: the three lines of action meet at the centroid.
    let h = 0.06 * 3f64.sqrt() / 2.0;
    let verts = [
        P2::new(-h / 3.0, -0.03),
        P2::new(2.0 * h / 3.0, 0.0),
        P2::new(-h / 3.0, 0.03),
    ];
    let contacts: Vec<PlanarContact> = (0..3)
        .map(|i| {
            let (a, b) = (verts[i], verts[(i + 1) % 3]);
            let e = b - a;
            let m = nalgebra::center(&a, &b);
            c(m.x, m.y, -e.y, e.x) // inward for a counter-clockwise triangle
        })
        .collect();
    let mu = min_friction(&contacts).unwrap();
    assert!(mu.abs() < 1e-9, "{mu}");
}

#[test]
fn no_equilibrium_when_every_push_points_one_way() {
    // Identical push directions: every force has a positive x component below any μ < ∞.
    let same = [
        c(0.0, 0.0, 1.0, 0.0),
        c(0.0, 0.02, 1.0, 0.0),
        c(0.01, -0.02, 1.0, 0.0),
    ];
    assert_eq!(min_friction(&same), None);
    assert_eq!(lp_min_friction(&same, 1e3), None);
}

#[test]
fn three_contacts_agree_with_the_lp_peer() {
    // A small deterministic generator (xorshift) so the cases are fixed.
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut compared = 0;
    for _ in 0..150 {
        let contacts: Vec<PlanarContact> = (0..3)
            .map(|k| {
                // Points around a circle, pushing roughly inward (±60°).
                let ang = k as f64 * 2.1 + rnd() * 1.2;
                let (x, y) = (0.04 * ang.cos(), 0.04 * ang.sin());
                let dev = (rnd() - 0.5) * 2.1;
                let d = ang + std::f64::consts::PI + dev;
                c(x, y, d.cos(), d.sin())
            })
            .collect();
        let exact = min_friction(&contacts);
        let peer = lp_min_friction(&contacts, 50.0);
        match (exact, peer) {
            (Some(a), Some(b)) => {
                // microlp accepts constraints violated by about 1e-6 (its feasibility tolerance),
                // so the bisection can land a little below the exact optimum.
                assert!(
                    (a - b).abs() < 2e-5 * (1.0 + b),
                    "exact {a} vs LP {b} for {contacts:?}"
                );
                compared += 1;
            }
            (None, None) => {}
            (Some(a), None) => assert!(a > 49.0, "exact {a} but LP infeasible at 50"),
            (None, Some(b)) => panic!("exact none, LP {b} for {contacts:?}"),
        }
    }
    assert!(compared > 50, "only {compared} comparable cases");
}
