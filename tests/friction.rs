//! The exact least-friction computation against analytic cases and an independent LP peer
//! (bisection on μ with a feasibility LP from microlp).

use microlp::{ComparisonOp, OptimizationDirection, Problem};
use preshape::geometry::{P2, V2};
use preshape::quality::{min_friction, PlanarContact};

fn c(x: f64, y: f64, nx: f64, ny: f64) -> PlanarContact {
    PlanarContact {
        point: P2::new(x, y),
        push: V2::new(nx, ny).normalize(),
    }
}

/// Feasibility of frictional equilibrium at μ, as a linear programme.
fn feasible(contacts: &[PlanarContact], mu: f64) -> bool {
    let mut p = Problem::new(OptimizationDirection::Minimize);
    let cs: Vec<_> = contacts
        .iter()
        .map(|_| p.add_var(0.0, (0.0, f64::INFINITY)))
        .collect();
    let ss: Vec<_> = contacts
        .iter()
        .map(|_| p.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY)))
        .collect();
    let mut fx = vec![];
    let mut fy = vec![];
    let mut m = vec![];
    // Moments about the first contact, in units of the grasp's size, so that the solver's
    // tolerances are relative.
    let o = contacts[0].point;
    let size = contacts
        .iter()
        .map(|k| (k.point - o).norm())
        .fold(1e-9, f64::max);
    for (i, k) in contacts.iter().enumerate() {
        let r = (k.point - o) / size;
        let t = V2::new(-k.push.y, k.push.x);
        fx.push((cs[i], k.push.x));
        fx.push((ss[i], t.x));
        fy.push((cs[i], k.push.y));
        fy.push((ss[i], t.y));
        m.push((cs[i], r.x * k.push.y - r.y * k.push.x));
        m.push((ss[i], r.x * t.y - r.y * t.x));
        p.add_constraint([(ss[i], 1.0), (cs[i], -mu)], ComparisonOp::Le, 0.0);
        p.add_constraint([(ss[i], -1.0), (cs[i], -mu)], ComparisonOp::Le, 0.0);
    }
    p.add_constraint(fx, ComparisonOp::Eq, 0.0);
    p.add_constraint(fy, ComparisonOp::Eq, 0.0);
    p.add_constraint(m, ComparisonOp::Eq, 0.0);
    p.add_constraint(
        cs.iter().map(|v| (*v, 1.0)).collect::<Vec<_>>(),
        ComparisonOp::Eq,
        1.0,
    );
    p.solve().is_ok()
}

fn lp_min_friction(contacts: &[PlanarContact], max: f64) -> Option<f64> {
    if !feasible(contacts, max) {
        return None;
    }
    if feasible(contacts, 0.0) {
        return Some(0.0);
    }
    let (mut lo, mut hi) = (0.0, max);
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if feasible(contacts, m) {
            hi = m;
        } else {
            lo = m;
        }
    }
    Some(hi)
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
