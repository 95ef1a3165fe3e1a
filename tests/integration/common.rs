//! Independent peers shared by the integration tests: an LP for the least friction coefficient
//! (microlp), and forward kinematics written from DESIGN.md §2 alone.

use microlp::{ComparisonOp, OptimizationDirection, Problem};
use preshape_core::geometry::{P3, V2, V3};
use preshape_core::planning::quality::PlanarContact;

/// Feasibility of frictional equilibrium at μ, as a linear programme.
pub fn feasible(contacts: &[PlanarContact], mu: f64) -> bool {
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

pub fn lp_min_friction(contacts: &[PlanarContact], max: f64) -> Option<f64> {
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

/// DESIGN.md §2: base, middle joint, distal joint and fingertip centre of one digit in the palm
/// frame. `digit` is 0 thumb, 1 finger_1, 2 finger_2; `j` = (θ, φ, ψ).
pub fn digit_points(digit: usize, j: [f64; 3], alpha: f64) -> [P3; 4] {
    let base = [
        P3::new(-0.030, 0.0, 0.0),
        P3::new(0.030, 0.012, 0.0),
        P3::new(0.030, -0.012, 0.0),
    ][digit];
    let o = [
        V3::new(-1.0, 0.0, 0.0),
        V3::new(alpha.cos(), alpha.sin(), 0.0),
        V3::new(alpha.cos(), -alpha.sin(), 0.0),
    ][digit];
    let l = [0.045, 0.028, 0.020];
    let b = [j[0], j[0] + j[1], j[0] + j[1] + j[2]];
    let mut p = [base; 4];
    for k in 0..3 {
        p[k + 1] = p[k] + (o * b[k].cos() + V3::z() * b[k].sin()) * l[k];
    }
    p
}

/// Distance from `p` to the segment `a`–`b`.
pub fn segment_distance(p: &P3, a: &P3, b: &P3) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Distance from `p` to the triangle `a b c` (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn triangle_distance(p: &P3, a: &P3, b: &P3, c: &P3) -> f64 {
    let n = (b - a).cross(&(c - a));
    if n.norm() < 1e-15 {
        return segment_distance(p, a, b).min(segment_distance(p, b, c));
    }
    let n = n.normalize();
    let q = p - n * n.dot(&(p - a));
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(u, v)| (*v - *u).cross(&(q - *u)).dot(&n) >= -1e-15);
    if inside {
        (p - q).norm()
    } else {
        segment_distance(p, a, b)
            .min(segment_distance(p, b, c))
            .min(segment_distance(p, c, a))
    }
}

/// A contact for the planar friction analysis: the horizontal part of the inward normal.
pub fn planar(point: &P3, outward: &V3) -> PlanarContact {
    let push = V2::new(-outward.x, -outward.y).normalize();
    PlanarContact {
        point: preshape_core::geometry::P2::new(point.x, point.y),
        push,
    }
}

/// A /tf message giving `child` in `parent` a zero rotation quaternion: no pose, which tf2 and
/// preshape both refuse.
pub fn zero_rotation_tf(
    parent: &str,
    child: &str,
    stamp: preshape_ros::wire::msgs::builtin_interfaces::msg::Time,
) -> preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage {
    use preshape_ros::wire::msgs::geometry_msgs::msg::{Quaternion, Transform, TransformStamped};
    preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage {
        transforms: vec![TransformStamped {
            header: preshape_ros::wire::msgs::std_msgs::msg::Header {
                stamp,
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                rotation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 0.0,
                },
                ..Default::default()
            },
        }],
    }
}

/// The planner top-down only, with the fingertip-sized feature rules (a 16 × 16 mm area, a
/// 16 mm width): the defaults before the coverage work (issue 28). The tests of the paper's
/// stages and of their counts on the shipped objects use it; `tests/integration/coverage.rs`
/// tests the defaults.
pub fn top_down() -> preshape_core::PlannerConfig {
    let mut cfg = preshape_core::PlannerConfig::default();
    cfg.planner.side_approaches = 0;
    cfg.planner.axis_tilts = 0;
    cfg.planner.min_feature_area = 2.5e-4;
    cfg.planner.min_feature_width = 0.016;
    cfg.objects.piece_radius = 0.0;
    cfg.objects.hidden_faces = false;
    cfg
}
