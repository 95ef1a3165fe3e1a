//! Curved objects through the whole planner, from simulated range data: every grasp checked
//! here against the analytic surface the simulator scanned (contact on it within 1 mm, normal
//! within 5°, away from its true edges by the edge margin, μ by this file's LP from the true
//! normals), and against the true mesh for collisions (`validity::collision_violations`).

use crate::common::{lp_min_friction, planar};
use crate::validity::{collision_violations, plan_on, surface_samples, triangles};
use nalgebra::Vector3;
use preshape_core::geometry::{P2, P3, V3};
use preshape_core::hand::Strategy;
use preshape_core::{PlannedGrasp, PlannerConfig};
use preshape_sim::{Scene, Solid};
use std::path::Path;

const MM: f64 = 1e-3;

/// The true surface a grasp must hold: distance and outward normal at a point, and whether a
/// contact there keeps `margin` from the feature's true edges.
pub(crate) struct Truth {
    surface: Box<SurfaceFn>,
    inside: Box<InsideFn>,
}

/// Signed distance and outward normal at a point.
type SurfaceFn = dyn Fn(&P3) -> (f64, V3);
/// Whether a contact at a point keeps a margin from the true edges.
type InsideFn = dyn Fn(&P3, f64) -> bool;

/// A cylinder of radius r and length len lying on the table along yaw (Scene::lying_cylinder):
/// at a point, its side's and its nearer end cap's (signed distance, outward normal), the
/// point's coordinate along the axis and its distance from the axis.
pub(crate) fn lying_parts(
    r: f64,
    len: f64,
    yaw: f64,
) -> impl Fn(&P3) -> ((f64, V3), (f64, V3), f64, f64) + Copy {
    let axis = V3::new(yaw.cos(), yaw.sin(), 0.0);
    let o = P3::new(0.0, 0.0, r);
    move |p: &P3| {
        let w = p - o;
        let (a, radial) = (w.dot(&axis), w - axis * w.dot(&axis));
        let side = (radial.norm() - r, radial.normalize());
        let cap = (a.abs() - len / 2.0, axis * a.signum());
        (side, cap, a, radial.norm())
    }
}

/// That lying cylinder's true surface: the side, or whichever end cap is nearer.
pub(crate) fn lying_truth(r: f64, len: f64, yaw: f64) -> Truth {
    let parts = lying_parts(r, len, yaw);
    Truth {
        surface: Box::new(move |p| {
            let (side, cap, ..) = parts(p);
            if side.0.abs() <= cap.0.abs() {
                side
            } else {
                cap
            }
        }),
        inside: Box::new(move |p, m| {
            let (side, cap, a, rho) = parts(p);
            if side.0.abs() <= cap.0.abs() {
                a.abs() <= len / 2.0 - m
            } else {
                rho <= r - m
            }
        }),
    }
}

/// A vertical cylinder's side: axis through (cx, cy), radius r, from z0 to z1.
pub(crate) fn vertical_side(cx: f64, cy: f64, r: f64, z0: f64, z1: f64) -> Truth {
    Truth {
        surface: Box::new(move |p| {
            let w = V3::new(p.x - cx, p.y - cy, 0.0);
            (w.norm() - r, w.normalize())
        }),
        inside: Box::new(move |p, m| p.z >= z0 + m && p.z <= z1 - m),
    }
}

fn plan(scene: &Scene) -> Vec<PlannedGrasp> {
    plan_on(scene, &crate::common::top_down(), true).grasps
}

/// Every way `g` is not valid on `truth` and the scene's mesh; empty when it is.
pub(crate) fn violations(g: &PlannedGrasp, truth: &Truth, scene: &Scene) -> Vec<String> {
    let margin = PlannerConfig::default().planner.edge_margin;
    let tris = triangles(scene);
    let mut out = collision_violations(g, &tris, &surface_samples(&tris));
    let mut true_contacts = Vec::new();
    for c in &g.contacts {
        let (d, n) = (truth.surface)(&c.point);
        if d.abs() > MM {
            out.push(format!(
                "{}: {:?} contact {:.2} mm off the true surface",
                g.id,
                c.digit,
                d * 1e3
            ));
        }
        let angle = c.normal.normalize().dot(&n).clamp(-1.0, 1.0).acos();
        if angle.to_degrees() > 5.0 {
            out.push(format!(
                "{}: {:?} normal {:.1}° off the true one",
                g.id,
                c.digit,
                angle.to_degrees()
            ));
        }
        if !(truth.inside)(&c.point, margin) {
            out.push(format!(
                "{}: {:?} contact at {:?} is within the edge margin of its feature's true edges",
                g.id, c.digit, c.point
            ));
        }
        // In the grasp's own aperture plane (normal to z_palm): the world's horizontal one for a
        // top-down grasp, an upright one for a side grasp.
        let palm = g.wrist_pose.inverse();
        true_contacts.push(planar(&(palm * c.point), &(palm.rotation * n)));
    }
    match lp_min_friction(&true_contacts, 2.0) {
        Some(mu) if (mu - g.min_friction_coefficient).abs() <= 0.1 && mu <= 1.0 => {}
        other => out.push(format!(
            "{}: μ {:.3} reported, {other:?} from the true normals",
            g.id, g.min_friction_coefficient
        )),
    }
    out
}

/// The grasps planned on `scene`, all checked; panics with every violation.
fn valid_grasps(scene: &Scene, truth: &Truth) -> Vec<PlannedGrasp> {
    let grasps = plan(scene);
    let bad: Vec<String> = grasps
        .iter()
        .flat_map(|g| violations(g, truth, scene))
        .collect();
    assert!(bad.is_empty(), "{}: {bad:#?}", scene.name);
    grasps
}

fn summary(gs: &[PlannedGrasp]) -> String {
    gs.iter()
        .map(|g| {
            format!(
                "{} μ {:.3} α {:.1}°",
                g.id,
                g.min_friction_coefficient,
                g.abduction.to_degrees()
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn a_vertical_cylinder_gets_p1_and_p2_grasps_with_the_fingers_around_the_curve() {
    let scene = Scene::cylinder(0.030, 0.080, 128, Vector3::zeros());
    let grasps = valid_grasps(&scene, &vertical_side(0.0, 0.0, 0.030, 0.0, 0.080));
    println!("cylinder: {}", summary(&grasps));
    for s in Strategy::ALL {
        assert!(grasps.iter().any(|g| g.strategy == s), "no {s} grasp");
    }
    for g in &grasps {
        // One cylinder, thumb on one side and both fingers on the other: normal incidence on
        // a circle needs the fingers to converge on its axis, so they abduct (here ~20°).
        assert!(
            g.abduction.to_degrees() > 10.0,
            "{}: α {}",
            g.id,
            g.abduction
        );
        assert!(g.min_friction_coefficient < 0.1, "{}", g.id);
        for c in &g.contacts {
            assert!(
                c.normal.z.abs() < 5f64.to_radians().sin(),
                "{}: {:?}",
                g.id,
                c.normal
            );
        }
        // The fingers' contacts spread around the curve, not side by side on a chord.
        let a = (g.contacts[1].point - P3::new(0.0, 0.0, g.contacts[1].point.z)).normalize();
        let b = (g.contacts[2].point - P3::new(0.0, 0.0, g.contacts[2].point.z)).normalize();
        assert!(a.dot(&b).acos().to_degrees() > 20.0, "{}", g.id);
    }
}

#[test]
fn a_sphere_and_a_lying_cylinder_get_valid_grasps() {
    let (c, r) = (P3::new(0.0, 0.0, 0.032), 0.032);
    let sphere = Truth {
        surface: Box::new(move |p| ((p - c).norm() - r, (p - c).normalize())),
        inside: Box::new(|_, _| true),
    };
    let grasps = valid_grasps(&Scene::sphere(r, 64, Vector3::zeros()), &sphere);
    println!("sphere: {}", summary(&grasps));
    assert!(!grasps.is_empty(), "no grasp on the sphere");

    let (r, len, yaw) = (0.022, 0.120, 0.3f64);
    let parts = lying_parts(r, len, yaw);
    let lying = lying_truth(r, len, yaw);
    let grasps = valid_grasps(&Scene::lying_cylinder(r, len, 128, yaw), &lying);
    println!("lying cylinder: {}", summary(&grasps));
    // Grasps across the cylinder, on its curved side.
    let across: Vec<_> = grasps
        .iter()
        .filter(|g| g.contacts.iter().all(|c| parts(&c.point).0 .0.abs() < MM))
        .collect();
    assert!(!across.is_empty(), "no grasp on the lying cylinder's side");
}

#[test]
fn a_bottle_is_grasped_on_its_body_and_a_frustum_on_its_side() {
    let bottle = Scene::revolution("bottle", &preshape_sim::BOTTLE, 128, Vector3::zeros());
    let body = vertical_side(0.0, 0.0, 0.030, 0.0, 0.060);
    let grasps = plan(&bottle);
    println!("bottle: {}", summary(&grasps));
    let on_body: Vec<_> = grasps
        .iter()
        .filter(|g| {
            g.contacts
                .iter()
                .all(|c| (body.surface)(&c.point).0.abs() < MM)
        })
        .collect();
    assert!(!on_body.is_empty(), "no grasp on the bottle's body");
    let bad: Vec<String> = on_body
        .iter()
        .flat_map(|g| violations(g, &body, &bottle))
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");

    // r 35 → 25 mm over 70 mm: the side's normal 8.1° above horizontal, inside the tilt limit.
    let [_, (r0, _), (r1, h), _] = preshape_sim::FRUSTUM;
    let frustum = Scene::revolution("frustum", &preshape_sim::FRUSTUM, 128, Vector3::zeros());
    let slope = (r0 - r1) / h;
    let cone = Truth {
        surface: Box::new(move |p| {
            // Distance in the (ρ, z) half-plane to the side's line ρ = r0 − slope z.
            let rho = p.x.hypot(p.y);
            let k = (1.0 + slope * slope).sqrt();
            let d = (rho - (r0 - slope * p.z)) / k;
            let radial = V3::new(p.x, p.y, 0.0) / rho;
            (d, (radial + V3::new(0.0, 0.0, slope)).normalize())
        }),
        inside: Box::new(move |p, m| p.z >= m && p.z <= h - m),
    };
    let grasps = valid_grasps(&frustum, &cone);
    println!("frustum: {}", summary(&grasps));
    assert!(!grasps.is_empty(), "no grasp on the frustum");
}

#[test]
fn the_mug_is_grasped_on_its_body_clear_of_its_handle() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let raw = preshape_sim::load_obj(&dir.join("mug.obj")).unwrap();
    let yaw = 20f64.to_radians();
    let scene = Scene::from_mesh("mug", &raw, &nalgebra::UnitQuaternion::identity(), yaw);
    // The body, as stored: a cylinder of r 41 mm about z from 2 to 97 mm; its handle towards
    // +y. `from_mesh` centres the bounding box (x −41..41, y −41..81 mm), then turns by the yaw.
    let (cx, cy) = (0.0, -(0.0806 - 0.041) / 2.0);
    let (ax, ay) = (
        cx * yaw.cos() - cy * yaw.sin(),
        cx * yaw.sin() + cy * yaw.cos(),
    );
    let body = vertical_side(ax, ay, 0.041, 0.002, 0.097);
    let grasps = valid_grasps(&scene, &body);
    println!("mug: {}", summary(&grasps));
    assert!(!grasps.is_empty(), "no grasp on the mug");
}

#[test]
fn mixed_sets_grasp_a_flat_face_against_a_curved_one() {
    // A D-shaped block: a half cylinder (r 30 mm, 70 mm tall, x ≥ 0) with its flat face at x = 0.
    let (r, h) = (0.030, 0.070);
    let base: Vec<P2> = (0..=64)
        .map(|k| {
            let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 64.0;
            P2::new(r * a.cos(), r * a.sin())
        })
        .collect();
    let d = Solid::vertical_prism("D-block", &base, h);
    let scene = Scene::from_solid(&d, &nalgebra::Isometry3::identity());
    let flat = move |p: &P3| (-p.x, -V3::x());
    let side = move |p: &P3| {
        let w = V3::new(p.x, p.y, 0.0);
        (w.norm() - r, w.normalize())
    };
    let on_flat = move |p: &P3| flat(p).0.abs() < side(p).0.abs();
    let truth = Truth {
        surface: Box::new(move |p| if on_flat(p) { flat(p) } else { side(p) }),
        inside: Box::new(move |p, m| {
            p.z >= m && p.z <= h - m && (!on_flat(p) || p.y.abs() <= r - m)
        }),
    };
    let grasps = valid_grasps(&scene, &truth);
    println!("D-block: {}", summary(&grasps));
    let mixed = |thumb_flat: bool| {
        grasps.iter().any(|g| {
            on_flat(&g.contacts[0].point) == thumb_flat
                && g.contacts[1..]
                    .iter()
                    .all(|c| on_flat(&c.point) != thumb_flat)
        })
    };
    assert!(
        mixed(true),
        "no grasp with the thumb on the flat face, fingers on the curve"
    );
    assert!(
        mixed(false),
        "no grasp with the thumb on the curve, fingers on the flat face"
    );
}

/// A vertical cylinder's half facing `side` (±1 along x) as an exact patch: r 30 mm, 0..80 mm.
fn exact_half(id: u32, side: f64, coefficients: [f64; 10]) -> preshape_core::SurfacePatch {
    use preshape_core::surface::{QuadricClass, Surface};
    let (r, h) = (0.030, 0.080);
    let arc = |k: usize, z: f64| {
        let a = (k as f64 / 16.0 - 0.5) * std::f64::consts::PI;
        P3::new(side * r * a.cos(), r * a.sin(), z)
    };
    let mut boundary: Vec<P3> = (0..=16).map(|k| arc(k, 0.0)).collect();
    boundary.extend((0..=16).rev().map(|k| arc(k, h)));
    preshape_core::SurfacePatch {
        id,
        view: 0,
        surface: Surface::Quadric {
            class: QuadricClass::Cylinder,
            coefficients,
            radius: r,
            convex: true,
        },
        boundary,
        normal: nalgebra::Unit::new_normalize(V3::new(side, 0.0, 0.0)),
        centroid: P3::new(side * r, 0.0, h / 2.0),
        area: std::f64::consts::PI * r * h,
        point_count: 1000,
        fit_rms: 0.0,
        support: false,
        inferred: false,
        piece: false,
        wall: false,
    }
}

#[test]
fn on_an_exact_cylinder_every_digit_meets_the_curve_normally() {
    let cyl = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.03f64 * 0.03];
    let patches = vec![
        exact_half(1, -1.0, cyl),
        exact_half(2, 1.0, cyl),
        preshape_sim::table_patch(3, 0.3),
    ];
    let cfg = crate::common::top_down();
    let plan = preshape_core::plan(&patches, &cfg.hand, &cfg.planner).unwrap();
    assert_eq!(plan.grasps.len(), 4, "{:#?}", plan.attempts);
    for g in &plan.grasps {
        for (k, c) in g.contacts.iter().enumerate() {
            // On the circle, normal radial (worked out here, not read back).
            let radial = V3::new(c.point.x, c.point.y, 0.0);
            assert!(
                (radial.norm() - 0.030).abs() < 1e-6,
                "{}: off the surface",
                g.id
            );
            assert!(c.normal.dot(&radial.normalize()) > (0.1f64).to_radians().cos());
            // The digit's plane (base to fingertip, horizontally, by this file's FK) is along
            // the contact normal: the trajectory meets the curve normally.
            let j = [
                g.pre_grasp_posture.thumb,
                g.pre_grasp_posture.finger_1,
                g.pre_grasp_posture.finger_2,
            ][k];
            let pts = crate::common::digit_points(k, [j.theta, j.phi, j.psi], g.abduction);
            let dir = g.wrist_pose.rotation * (pts[3] - pts[0]);
            let dir = V3::new(dir.x, dir.y, 0.0).normalize();
            let angle = dir.dot(&radial.normalize()).abs().acos().to_degrees();
            assert!(
                angle < 1.0,
                "{}: digit {k} meets the curve {angle:.2}° off normal",
                g.id
            );
        }
        assert!(g.min_friction_coefficient < 1e-3, "{}", g.id);
    }
    // A quadric whose coefficients describe no cylinder: every set with it fails, by name.
    let mut bad = patches.clone();
    bad[1] = exact_half(
        2,
        1.0,
        [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.0009],
    );
    bad[0] = exact_half(1, -1.0, [f64::NAN; 10]);
    let plan = preshape_core::plan(&bad, &cfg.hand, &cfg.planner).unwrap();
    assert!(plan.grasps.is_empty());
    let verdicts: Vec<String> = plan.features.iter().map(|(_, v)| v.to_string()).collect();
    assert!(verdicts[0].contains("not finite"), "{verdicts:?}");
    assert!(verdicts[1].contains("no axis"), "{verdicts:?}");
}
