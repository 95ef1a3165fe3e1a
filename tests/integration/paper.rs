//! The paper's results (Wren & Fisher §3, Figures 2–4) asserted end to end from simulated range
//! data: striper scans → PointCloud2 → segmentation → planning → the published GraspPlan. Every
//! published grasp is checked against independent peers (tests/common): its μ against an LP, its
//! fingertips against forward kinematics written from DESIGN.md §2, its contacts against the
//! object's mesh.

use crate::common::{digit_points, lp_min_friction, planar, segment_distance, triangle_distance};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use preshape_core::geometry::{P3, V3};
use preshape_core::planning::failure::Failure;
use preshape_core::segmentation::SegmentationParams;
use preshape_core::{Digit, PlannerConfig, Strategy};
use preshape_ros::session::{plan_pair, PairOutput};
use preshape_ros::wire::msgs::builtin_interfaces::msg::Time;
use preshape_ros::wire::msgs::preshape_msgs::msg::{GraspPlan, PlannedGrasp as GraspMsg};
use preshape_ros::wire::msgs::std_msgs::msg::Header;
use preshape_sim::Solid;
use preshape_sim::{scan_views, view_from, StriperConfig};
use preshape_sim::{Scene, TABLE_LABEL};
use std::collections::BTreeSet;
use std::path::Path;

const MM: f64 = 1e-3;
const R: f64 = 0.008;

/// Scans `scene` from the azimuths (degrees) with 0.3 mm depth noise and runs the pipeline.
/// Top-down with the validity checks (`common::top_down`).
fn pipeline(scene: &Scene, azimuths: &[f64]) -> PairOutput {
    pipeline_with(scene, azimuths, &crate::common::top_down())
}

/// The paper's assumptions, `config/paper.yaml`: top-down only, fingertip-sized features,
/// exact positioning (contacts may lie right at a face's edge), no collision checking ("all
/// the grasps planned are feasible" on its objects) and the abduction the finger features'
/// normals ask for.
fn paper_config() -> PlannerConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper.yaml");
    PlannerConfig::from_yaml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn pipeline_with(scene: &Scene, azimuths: &[f64], planner: &PlannerConfig) -> PairOutput {
    let cfg = StriperConfig {
        noise: 0.0003,
        seed: 3,
        ..Default::default()
    };
    let poses: Vec<_> = azimuths.iter().map(|a| view_from(a.to_radians())).collect();
    let scans = scan_views(scene, &poses, &cfg);
    let clouds: Vec<_> = scans
        .iter()
        .map(|s| {
            let header = Header {
                stamp: Time::from_secs(1.0),
                frame_id: format!("striper_view_{}_optical", s.view),
            };
            (
                preshape_ros::wire::pointcloud::build(
                    header, s.width, s.height, &s.points, &s.labels,
                ),
                s.sensor_pose,
            )
        })
        .collect();
    let refs: Vec<_> = clouds.iter().map(|(c, p)| (c, *p)).collect();
    plan_pair(
        &refs,
        "world",
        planner,
        &SegmentationParams::default(),
        1 << 20,
    )
    .unwrap()
}

fn wrist(g: &GraspMsg) -> Isometry3<f64> {
    let (p, q) = (&g.wrist_pose.pose.position, &g.wrist_pose.pose.orientation);
    Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// (α, [θ, φ, ψ] per digit) of a published trajectory point, read by joint name.
fn joints(names: &[String], values: &[f64]) -> (f64, [[f64; 3]; 3]) {
    let v = |n: &str| values[names.iter().position(|x| x == n).unwrap()];
    let digit = |d: &str| {
        [
            v(&format!("{d}_proximal")),
            v(&format!("{d}_middle")),
            v(&format!("{d}_distal")),
        ]
    };
    assert_eq!(v("finger_1_abduction"), v("finger_2_abduction"));
    (
        v("finger_1_abduction"),
        [digit("thumb"), digit("finger_1"), digit("finger_2")],
    )
}

fn p3(p: &preshape_ros::wire::msgs::geometry_msgs::msg::Point) -> P3 {
    P3::new(p.x, p.y, p.z)
}

/// Every published grasp against the independent peers:
/// - the preshape and contact postures through DESIGN.md's forward kinematics and the published
///   wrist pose give the published fingertip paths' ends, and put the distal capsule (radius r)
///   touching each contact point;
/// - each contact lies on the object's mesh (not the table) within `surface_tol`;
/// - μ equals the LP peer's least friction for the published contacts.
fn assert_grasps_valid(plan: &GraspPlan, scene: &Scene, surface_tol: f64) {
    let object: Vec<[P3; 3]> = scene
        .mesh
        .triangles
        .iter()
        .zip(&scene.mesh.labels)
        .filter(|(_, l)| **l != TABLE_LABEL)
        .map(|(t, _)| t.map(|i| scene.mesh.vertices[i as usize]))
        .collect();
    for g in &plan.grasps {
        let w = wrist(g);
        let pre = &g.pre_grasp_posture;
        let (a0, j0) = joints(&pre.joint_names, &pre.points[0].positions);
        let last = g.grasp_posture.points.last().unwrap();
        let (a1, j1) = joints(&g.grasp_posture.joint_names, &last.positions);
        assert!((a0 - g.abduction).abs() < 1e-12 && (a1 - g.abduction).abs() < 1e-12);
        for (d, c) in g.contacts.iter().enumerate() {
            let start = digit_points(d, j0[d], a0).map(|p| w * p);
            let end = digit_points(d, j1[d], a1).map(|p| w * p);
            let path = &c.path;
            assert!(
                (p3(&path[0]) - start[3]).norm() < 1e-6,
                "{} {}: path start is not the preshape's fingertip",
                g.id,
                c.digit
            );
            assert!(
                (p3(path.last().unwrap()) - end[3]).norm() < 1e-6,
                "{} {}: path end is not the contact posture's fingertip",
                g.id,
                c.digit
            );
            let point = p3(&c.point);
            let gap = segment_distance(&point, &end[2], &end[3]) - R;
            assert!(gap.abs() < 1e-6, "{} {}: capsule gap {gap}", g.id, c.digit);
            let on_mesh = object
                .iter()
                .map(|t| triangle_distance(&point, &t[0], &t[1], &t[2]))
                .fold(f64::INFINITY, f64::min);
            assert!(
                on_mesh < surface_tol,
                "{} {}: contact {:.1} mm off the object",
                g.id,
                c.digit,
                on_mesh / MM
            );
        }
        let contacts: Vec<_> = g
            .contacts
            .iter()
            .map(|c| planar(&p3(&c.point), &V3::new(c.normal.x, c.normal.y, c.normal.z)))
            .collect();
        let lp = lp_min_friction(&contacts, 5.0).expect("the LP finds equilibrium");
        assert!(
            (lp - g.min_friction_coefficient).abs() < 1e-4,
            "{}: μ {} but the LP says {lp}",
            g.id,
            g.min_friction_coefficient
        );
    }
}

fn graspable_sets(plan: &GraspPlan, features: usize) -> BTreeSet<(u32, Vec<u32>)> {
    plan.attempts
        .iter()
        .filter(|a| a.success && a.finger_patches.len() == features)
        .map(|a| (a.thumb_patch, a.finger_patches.clone()))
        .collect()
}

#[test]
fn figure_2_cuboid_p1_tip_and_p2_lateral_contacts() {
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let out = pipeline(&scene, &[225.0, 45.0]);
    let plan = &out.grasp_plan;
    assert_eq!((plan.two_feature_sets, plan.three_feature_sets), (4, 0));
    let kinds = |s: u8| -> Vec<u8> {
        plan.grasps
            .iter()
            .filter(|g| g.strategy == s)
            .flat_map(|g| g.contacts.iter().map(|c| c.kind))
            .collect()
    };
    let (p1, p2) = (kinds(1), kinds(2));
    // Both strategies succeed on every opposed face pair.
    assert_eq!((p1.len(), p2.len()), (12, 12), "{:?}", plan.attempts);
    assert!(p1.iter().all(|k| *k == 1), "P1 contacts at the fingertips");
    assert!(p2.iter().all(|k| *k == 2), "P2 contacts lateral");
    for g in &plan.grasps {
        // Parallel faces 40 or 60 mm apart: aperture = across + 2(r + leeway) = +26 mm, and an
        // antipodal grasp needs no friction (up to the fitted planes' tilt).
        let across = if (g.aperture - 0.066).abs() < 2.0 * MM {
            0.040
        } else {
            0.060
        };
        assert!((g.aperture - across - 0.026).abs() < 1.5 * MM, "{}", g.id);
        assert!(g.min_friction_coefficient < 0.03, "{}", g.id);
    }
    assert_grasps_valid(plan, &scene, 1.5 * MM);
}

#[test]
fn figure_3_prism_fingers_abduct_to_meet_the_faces_normally() {
    let scene = Scene::from_solid(
        &Solid::triangular_prism(0.060, 0.050),
        &Isometry3::identity(),
    );
    let out = pipeline(&scene, &[225.0, 45.0]);
    let plan = &out.grasp_plan;
    assert_eq!(plan.three_feature_sets, 3);
    let three = three_feature_grasps(plan, 3);
    for g in &three {
        // The faces' normals are 120° apart: each finger abducts 60° to face its face squarely.
        assert!(
            (g.abduction - 60f64.to_radians()).abs() < 1.5f64.to_radians(),
            "{}: α = {}",
            g.id,
            g.abduction.to_degrees()
        );
        for c in &g.contacts {
            // The fingertip's last step towards the contact, horizontally, against the face's
            // inward normal.
            let n = c.path.len();
            let step = p3(&c.path[n - 1]) - p3(&c.path[n - 2]);
            let (h, inward) = (
                Vector3::new(step.x, step.y, 0.0).normalize(),
                Vector3::new(-c.normal.x, -c.normal.y, 0.0).normalize(),
            );
            let off = h.dot(&inward).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(
                off < 2.0,
                "{} {}: trajectory {off:.1}° off normal",
                g.id,
                c.digit
            );
        }
        assert!(g.min_friction_coefficient < 0.03, "{}", g.id);
        // P1 at the fingertips, P2 on the inside of the distal segments, as on the cuboid.
        let kind = if g.strategy == 1 { 1 } else { 2 };
        assert!(g.contacts.iter().all(|c| c.kind == kind), "{}", g.id);
    }
    assert_grasps_valid(plan, &scene, 1.5 * MM);
}

/// The grasps whose contacts lie on three features, after checking that each strategy has
/// `each` of them.
fn three_feature_grasps(plan: &GraspPlan, each: usize) -> Vec<&GraspMsg> {
    let three: Vec<_> = plan
        .grasps
        .iter()
        .filter(|g| {
            g.contacts
                .iter()
                .map(|c| c.patch)
                .collect::<BTreeSet<_>>()
                .len()
                == 3
        })
        .collect();
    for s in [1, 2] {
        assert_eq!(three.iter().filter(|g| g.strategy == s).count(), each);
    }
    three
}

/// Figures 2 and 3 under `config/paper.yaml` itself (the tests above run them with the
/// validity checks): the same sets, both strategies on each, P1 at the fingertips and P2
/// lateral, the prism's fingers abducted 60° to meet its faces, no friction needed.
#[test]
fn figures_2_and_3_under_the_papers_configuration() {
    let cuboid = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let plan = pipeline_with(&cuboid, &[225.0, 45.0], &paper_config()).grasp_plan;
    assert_eq!((plan.two_feature_sets, plan.three_feature_sets), (4, 0));
    for s in [1u8, 2] {
        let of: Vec<_> = plan.grasps.iter().filter(|g| g.strategy == s).collect();
        assert_eq!(of.len(), 4, "{:?}", plan.attempts);
        assert!(of.iter().all(|g| g.contacts.iter().all(|c| c.kind == s)));
    }
    let prism = Scene::from_solid(
        &Solid::triangular_prism(0.060, 0.050),
        &Isometry3::identity(),
    );
    let plan = pipeline_with(&prism, &[225.0, 45.0], &paper_config()).grasp_plan;
    assert_eq!(plan.three_feature_sets, 3);
    let three = three_feature_grasps(&plan, 3);
    for g in &three {
        assert!(
            (g.abduction - 60f64.to_radians()).abs() < 1.5f64.to_radians(),
            "{}",
            g.id
        );
        assert!(g.min_friction_coefficient < 0.03, "{}", g.id);
    }
}

#[test]
fn figure_4_polyhedron_sets_graspability_and_p2_trajectories_missing() {
    let scene = Scene::from_solid(&Solid::six_plane_polyhedron(), &Isometry3::identity());
    // Its four side features are seen from ±y. The paper's verdicts assume exact positioning
    // and no collision checks: its graspable sets fit only with a contact within a few
    // millimetres of an edge, where the fingertip also meets the neighbouring face (the
    // default's verdicts are asserted at the end).
    let out = pipeline_with(&scene, &[90.0, 270.0], &paper_config());
    let plan = &out.grasp_plan;
    let (two, three) = (graspable_sets(plan, 1), graspable_sets(plan, 2));
    println!(
        "{} two-feature sets ({} graspable), {} three-feature sets ({} graspable)",
        plan.two_feature_sets,
        two.len(),
        plan.three_feature_sets,
        three.len()
    );
    for a in &plan.attempts {
        println!(
            "  thumb {} fingers {:?} P{}: {}",
            a.thumb_patch,
            a.finger_patches,
            a.strategy,
            if a.success {
                &a.grasp_id
            } else {
                &a.failure_reason
            }
        );
    }
    // The paper: 8 two-feature and 4 three-feature sets; a preshape fits one two-feature set and
    // three of the four three-feature sets (derived for the exact faces in tests/planner.rs).
    assert_eq!((plan.two_feature_sets, plan.three_feature_sets), (8, 4));
    assert_eq!((two.len(), three.len()), (1, 3));
    assert_grasps_valid(plan, &scene, 1.5 * MM);

    // Figure 4(d): a P1 grasp whose preshape, closed along P2's trajectories
    // (middle and distal joints actuated) from the same wrist pose, misses the object.
    let cfg = paper_config();
    let mut shown = 0;
    for g in out
        .plan
        .grasps
        .iter()
        .filter(|g| g.strategy == Strategy::P1)
    {
        let r = preshape_core::planning::planner::reclose(
            g,
            Strategy::P2,
            &out.patches,
            preshape_core::Checked::new(&cfg.hand, &cfg.planner).unwrap(),
        );
        let Err(Failure::Miss { .. }) = r else {
            continue;
        };
        // Independently: sweep the P2 closure (θ fixed, φ from π/4 up, ψ = 2φ/3, until φ = π/2
        // or β3 = π) of the digit with the longest P1 travel through DESIGN.md's kinematics, at
        // every height shift the planner tries: its distal capsule never comes within r of its
        // face's plane. (Which digit the planner reports first may differ: on segmented patches
        // another digit's trajectory can already meet its plane outside the patch.)
        let (d, far) = g
            .contacts
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.travel.total_cmp(&b.1.travel))
            .unwrap();
        let (digit, patch) = (far.digit, far.patch);
        let face = out.patches.iter().find(|p| p.id == patch).unwrap();
        let plane = face.plane().unwrap();
        let theta = g.preshape.theta0;
        let end = std::f64::consts::FRAC_PI_2.min(3.0 * (std::f64::consts::PI - theta) / 5.0);
        let fitted = Translation3::new(0.0, 0.0, -g.height_shift) * g.wrist_pose;
        let mut closest = f64::INFINITY;
        for k in -20..=20 {
            let w = Translation3::new(0.0, 0.0, k as f64 * MM) * fitted;
            for s in 0..=400 {
                let phi = std::f64::consts::FRAC_PI_4
                    + (end - std::f64::consts::FRAC_PI_4) * s as f64 / 400.0;
                let p = digit_points(d, [theta, phi, 2.0 * phi / 3.0], g.abduction).map(|p| w * p);
                let gap = plane
                    .signed_distance(&p[2])
                    .min(plane.signed_distance(&p[3]))
                    - R;
                closest = closest.min(gap);
            }
        }
        if closest <= 0.0 {
            continue;
        }
        shown += 1;
        // P1's trajectory for that digit reached the face, after a long travel.
        assert!(far.travel > 0.015 && digit != Digit::Thumb, "{}", g.id);
        println!(
            "Fig. 4(d): {} — P2 trajectories miss: {digit} stays {:.1} mm from patch {patch}",
            g.id,
            closest / MM
        );
    }
    assert!(
        shown >= 1,
        "no P1 grasp whose P2 trajectories miss its faces"
    );

    // With the defaults (3 mm edge margin inside the segmented boundary, collision checks;
    // docs/VALIDITY.md) the marginal sets are lost: every set graspable above but not now
    // fails for the margin or because a fingertip meets the neighbouring face.
    // (With the paper's abduction: the gains of accessible abduction are tests/abduction.rs's.)
    let mut margins_only = crate::common::top_down();
    margins_only.planner.accessible_abduction = false;
    let valid = pipeline_with(&scene, &[90.0, 270.0], &margins_only).grasp_plan;
    let (two_v, three_v) = (graspable_sets(&valid, 1), graspable_sets(&valid, 2));
    println!(
        "default edge margin: {} and {} graspable",
        two_v.len(),
        three_v.len()
    );
    assert!(two_v.len() + three_v.len() < two.len() + three.len());
    for a in valid.attempts.iter().filter(|a| !a.success) {
        let was = plan.attempts.iter().any(|b| {
            b.success
                && b.thumb_patch == a.thumb_patch
                && b.finger_patches == a.finger_patches
                && b.strategy == a.strategy
        });
        if was {
            assert!(
                a.failure_reason.contains("edge_margin"),
                "{}",
                a.failure_reason
            );
        }
    }
}

#[test]
fn real_meshes_scanned_give_geometrically_valid_grasps() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let mut report = Vec::new();
    for (m, yaw_deg) in [
        ("toy_cube", 20.0),
        ("toy_prism", 20.0),
        ("toy_cylinder", 20.0),
        ("mug", 20.0f64),
    ] {
        let raw = preshape_sim::load_obj(&dir.join(format!("{m}.obj"))).unwrap();
        let scene = Scene::from_mesh(m, &raw, &UnitQuaternion::identity(), yaw_deg.to_radians());
        let out = pipeline(&scene, &[225.0, 45.0]);
        let plan = &out.grasp_plan;
        let count = |s: u8| plan.grasps.iter().filter(|g| g.strategy == s).count();
        report.push(format!(
            "{m}: {} patches, {}/{} sets, P1 {} grasps, P2 {} grasps",
            plan.patches.len(),
            plan.two_feature_sets,
            plan.three_feature_sets,
            count(1),
            count(2)
        ));
        // The plane fits of 0.3 mm-noise data sit within a millimetre or so of the faces.
        assert_grasps_valid(plan, &scene, 2.0 * MM);
        if m == "toy_cube" || m == "toy_prism" {
            assert!(count(1) > 0, "{m}: no P1 grasp");
        }
    }
    println!("{}", report.join("\n"));
}

#[test]
fn plot_draws_grasps_and_the_figure_4d_miss_as_svg_and_png() {
    let bin = env!("CARGO_BIN_EXE_preshape");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let png = dir.join("cuboid.png");
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/cuboid.mcap");
    let out = run(&[
        "plot",
        "--bag",
        bag.to_str().unwrap(),
        "--strategy",
        "p2",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    // The shipped bag holds three pairs of views; a fourth is refused with the count.
    let out = run(&[
        "plot",
        "--bag",
        bag.to_str().unwrap(),
        "--pair",
        "4",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("has 3 planned pairs, not 4"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Figure 4(d) on the exact faces: P1-t4-f6 closed along P2's trajectories; finger_1's is
    // drawn whole, in red, and the verdict names the miss.
    let svg = dir.join("fig4d.svg");
    // The paper's exact positioning: P1-t4-f6 fits with a contact near an edge (Figure 4 test).
    let paper = dir.join("paper.yaml");
    std::fs::write(
        &paper,
        "planner:\n  edge_margin: 0.0\n  boundary_overshoot: 0.0\n",
    )
    .unwrap();
    let out = run(&[
        "plot",
        "--object",
        "polyhedron",
        "--config",
        paper.to_str().unwrap(),
        "--grasp",
        "P1-t4-f6",
        "--reclose",
        "p2",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("finger_1 never reaches the surface"),
        "{text}"
    );
    assert_eq!(
        text.matches(r##"stroke="#d62728""##).count(),
        2,
        "one red curve per view"
    );
    // Bad requests are refused with the reason.
    let out = run(&[
        "plot", "--object", "cuboid", "--grasp", "P9-x", "--out", "x.svg",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such grasp; planned: P1-"));
    let out = run(&["plot", "--object", "cuboid", "--out", "x.jpg"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("must end in .svg or .png"));
    let out = run(&["plan", "--object", "cuboid", "--yaw", "nan"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nan is not a finite angle"));
    // A bad configuration is named once: the library's error already carries its cause.
    let cfg = dir.join("bad-shift.yaml");
    std::fs::write(&cfg, "planner: {max_height_shift: 1.0e9}\n").unwrap();
    let out = run(&[
        "plan",
        "--object",
        "cuboid",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(
        err.matches("planner.max_height_shift = 1000000000: must be at most")
            .count(),
        1,
        "{err}"
    );
}
