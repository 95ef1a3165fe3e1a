//! Aperture planes other than the support's (issue 16): side approaches, the palm upright and
//! moving level towards the object, planned in their own level frames, and the approach cone.
//! Every grasp is checked against the true mesh, table included (`validity::violations`).

use crate::camera::two_cameras;
use crate::curved::vertical_side;
use crate::validity::{surface_samples, triangles, violations};
use nalgebra::{Isometry3, Vector3};
use preshape_core::segmentation::{segment_views, SegmentationParams, ViewInput};
use preshape_core::{obstacles_of, plan_among, Plan, PlannerConfig};
use preshape_sim::{capture, CameraConfig, RangeScan, Scene, Solid};

/// `scene` seen by a camera at each of `poses`.
fn captured(scene: &Scene, poses: &[Isometry3<f64>]) -> Vec<RangeScan> {
    poses
        .iter()
        .enumerate()
        .map(|(v, p)| capture(scene, p, v as u32, &CameraConfig::default()))
        .collect()
}

/// Two cameras' views of `scene`, planned with `cfg`.
fn planned(scene: &Scene, cfg: &PlannerConfig) -> Plan {
    let scans = captured(scene, &two_cameras());
    let views: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
    let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
    let obstacles = obstacles_of(&views, &segs);
    let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
    plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap()
}

fn with_sides(n: usize) -> PlannerConfig {
    let mut cfg = PlannerConfig::default();
    cfg.planner.side_approaches = n;
    cfg
}

/// z_palm, the direction the palm moves.
fn approach(g: &preshape_core::PlannedGrasp) -> Vector3<f64> {
    g.wrist_pose.rotation * Vector3::z()
}

fn cuboid() -> Scene {
    Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity())
}

fn tall_box() -> Scene {
    Scene::from_solid(&Solid::cuboid(0.040, 0.040, 0.200), &Isometry3::identity())
}

fn tall_cylinder() -> Scene {
    Scene::cylinder(0.030, 0.220, 128, Vector3::zeros())
}

/// A tall box (40 × 40 × 200 mm) and a tall cylinder (r 30 mm, 220 mm) seen by two cameras get
/// side grasps, palm upright (z_palm level), where a top-down hand finds none (its digits hit
/// the top edges), and every grasp is valid by the independent checks: contacts on the true
/// faces away from their edges, no link or palm in the mesh or the table at the approach or
/// through closure.
#[test]
fn tall_objects_get_valid_side_grasps_where_top_down_ones_fail() {
    for scene in [tall_box(), tall_cylinder()] {
        let plan = planned(&scene, &with_sides(4));
        let tris = triangles(&scene);
        let surface = surface_samples(&tris);
        let side: Vec<_> = plan
            .grasps
            .iter()
            .filter(|g| g.id.contains("-side"))
            .collect();
        let top = plan.grasps.len() - side.len();
        eprintln!(
            "{}: {} side and {top} top-down grasps",
            scene.name,
            side.len()
        );
        assert!(!side.is_empty(), "{}: no side grasp", scene.name);
        for g in &side {
            assert!(
                approach(g).z.abs() < 1e-9,
                "{}: {} not level",
                scene.name,
                g.id
            );
        }
        let margin = PlannerConfig::default().planner.edge_margin;
        let bad: Vec<String> = plan
            .grasps
            .iter()
            .flat_map(|g| match scene.name.as_str() {
                // A tessellated curve: checked against the analytic side it samples.
                "cylinder" => {
                    let side = vertical_side(0.0, 0.0, 0.030, 0.0, 0.220);
                    crate::curved::violations(g, &side, &scene)
                }
                _ => violations(g, &tris, &surface, margin),
            })
            .collect();
        assert!(
            bad.is_empty(),
            "{}: {} invalid: {bad:#?}",
            scene.name,
            bad.len()
        );
        // Every approach's attempts are listed, each with its approach: top-down ones (all
        // failing here) and the four level ones; each grasp is one successful attempt's, from
        // the approach its own palm moves along.
        let mut directions: Vec<Vector3<f64>> = Vec::new();
        for a in &plan.attempts {
            if !directions.iter().any(|d| (d - a.approach).norm() < 1e-9) {
                directions.push(a.approach);
            }
        }
        assert_eq!(directions.len(), 5, "{}: {directions:?}", scene.name);
        assert!(plan
            .attempts
            .iter()
            .filter(|a| a.approach.z < -1.0 + 1e-9)
            .all(|a| a.result.is_err()));
        for g in &plan.grasps {
            let from: Vec<_> = plan
                .attempts
                .iter()
                .filter(|a| a.result.as_ref().is_ok_and(|id| *id == g.id))
                .collect();
            assert_eq!(from.len(), 1, "{}: {}", scene.name, g.id);
            assert!((from[0].approach - approach(g)).norm() < 1e-9, "{}", g.id);
        }
    }
}

/// Without side approaches (the default) only top-down grasps are planned, as before; with the
/// approach restricted to a cone, every grasp's approach lies in it; with a low side weight,
/// every side grasp ranks below every top-down one. The 60 × 40 × 80 mm cuboid has both kinds.
#[test]
fn the_approach_cone_restricts_every_grasp() {
    let plan = planned(&cuboid(), &crate::common::top_down());
    assert!(!plan.grasps.is_empty());
    assert!(plan.grasps.iter().all(|g| !g.id.contains("-side")));
    assert!(plan.grasps.iter().all(|g| approach(g).z < -0.999));
    let mut cfg = with_sides(8);
    cfg.planner.approach_axis = [1.0, 0.0, 0.0];
    cfg.planner.approach_cone = 50f64.to_radians();
    let plan = planned(&tall_box(), &cfg);
    assert!(!plan.grasps.is_empty());
    for g in &plan.grasps {
        let angle = approach(g).angle(&Vector3::x());
        assert!(
            angle <= 50f64.to_radians() + 1e-9,
            "{}: {:.1}°",
            g.id,
            angle.to_degrees()
        );
    }
    let mut cfg = with_sides(4);
    cfg.planner.side_weight = 0.01;
    let plan = planned(&cuboid(), &cfg);
    let first_side = plan.grasps.iter().position(|g| g.id.contains("-side"));
    let last_top = plan.grasps.iter().rposition(|g| !g.id.contains("-side"));
    let (Some(s), Some(t)) = (first_side, last_top) else {
        panic!("both kinds expected: {first_side:?} {last_top:?}")
    };
    assert!(s > t, "a side grasp ranked above a top-down one");
    // A fixed aperture plane (a cone of 0): the tall box from 15° off its face normal (−x
    // face, seen by the −x camera), a direction no side approach takes; every grasp moves
    // exactly along it, and is valid against the mesh.
    let fixed = Vector3::new(15f64.to_radians().cos(), 15f64.to_radians().sin(), 0.0);
    let mut cfg = PlannerConfig::default();
    cfg.planner.approach_axis = fixed.into();
    cfg.planner.approach_cone = 0.0;
    let scene = tall_box();
    let plan = planned(&scene, &cfg);
    eprintln!("fixed plane: {} grasps", plan.grasps.len());
    assert!(!plan.grasps.is_empty());
    let tris = triangles(&scene);
    let surface = surface_samples(&tris);
    let margin = cfg.planner.edge_margin;
    for g in &plan.grasps {
        assert!(
            (approach(g) - fixed).norm() < 1e-9,
            "{}: {:?}",
            g.id,
            approach(g)
        );
        let bad = violations(g, &tris, &surface, margin);
        assert!(bad.is_empty(), "{bad:#?}");
    }
}

/// Under a shelf board (120 × 120 × 6 mm, 30 mm above the object's top) a top-down hand cannot
/// come in: only side grasps are published, and every one is valid against the whole true
/// mesh, board included (no link or palm in it at the approach or through closure). The
/// 60 × 40 × 80 mm cuboid, grasped top-down without the board, shows the board is what stops
/// them.
#[test]
fn under_a_shelf_only_side_grasps_are_published_and_they_avoid_the_board() {
    let open = planned(&cuboid(), &with_sides(4));
    let top_down = open
        .grasps
        .iter()
        .filter(|g| !g.id.contains("-side"))
        .count();
    eprintln!(
        "cuboid without a shelf: {top_down} top-down grasps of {}",
        open.grasps.len()
    );
    assert!(top_down > 0);
    for (scene, height) in [
        (cuboid(), 0.080),
        (tall_box(), 0.200),
        (tall_cylinder(), 0.220),
    ] {
        let board = Scene::from_solid(
            &Solid::cuboid(0.120, 0.120, 0.006),
            &Isometry3::translation(0.0, 0.0, height + 0.030),
        );
        let name = scene.name.clone();
        let shelf = Scene::clutter(
            &format!("{name} under a shelf"),
            &[
                (scene, Isometry3::identity()),
                (board, Isometry3::identity()),
            ],
        );
        let plan = planned(&shelf, &with_sides(4));
        let tris = triangles(&shelf);
        let surface = surface_samples(&tris);
        eprintln!("{}: {} grasps", shelf.name, plan.grasps.len());
        assert!(!plan.grasps.is_empty(), "{}: no grasp", shelf.name);
        for g in &plan.grasps {
            assert!(
                g.id.contains("-side"),
                "{}: {} is not a side grasp",
                shelf.name,
                g.id
            );
            assert!(approach(g).z.abs() < 1e-9);
        }
        let margin = PlannerConfig::default().planner.edge_margin;
        let bad: Vec<String> = plan
            .grasps
            .iter()
            .flat_map(|g| {
                if name == "cylinder" {
                    let mut v = crate::validity::collision_violations(g, &tris, &surface);
                    let side = vertical_side(0.0, 0.0, 0.030, 0.0, 0.220);
                    v.extend(crate::curved::violations(g, &side, &shelf));
                    v
                } else {
                    violations(g, &tris, &surface, margin)
                }
            })
            .collect();
        assert!(
            bad.is_empty(),
            "{}: {} invalid: {bad:#?}",
            shelf.name,
            bad.len()
        );
    }
}

/// The best grasp's markers show its aperture plane (a thin square whose normal is z_palm) and
/// its approach (an arrow along z_palm ending at the wrist): for a side grasp, both upright.
#[test]
fn markers_show_the_aperture_plane_and_the_approach() {
    let scans = captured(&tall_box(), &two_cameras());
    let views: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
    let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
    let obstacles = obstacles_of(&views, &segs);
    let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
    let cfg = with_sides(4);
    let plan = plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
    let best = &plan.grasps[0];
    let header = preshape_ros::wire::msgs::std_msgs::msg::Header::default();
    let m = preshape_ros::wire::convert::markers(&plan, &patches, &cfg.hand, &header);
    let find = |ns: &str| m.markers.iter().find(|k| k.ns == ns).unwrap();
    let plane = find("aperture_plane");
    let q = &plane.pose.orientation;
    let rot =
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    assert!((rot * Vector3::z() - approach(best)).norm() < 1e-6);
    assert!(plane.scale.z < 0.001 && plane.scale.x > 0.05);
    let arrow = find("approach");
    let (a, b) = (&arrow.points[0], &arrow.points[1]);
    let along = Vector3::new(b.x - a.x, b.y - a.y, b.z - a.z).normalize();
    assert!((along - approach(best)).norm() < 1e-6);
    let w = best.wrist_pose.translation.vector;
    assert!((Vector3::new(b.x, b.y, b.z) - w).norm() < 1e-9);
    assert!(along.z.abs() < 1e-9, "the best grasp here is a side grasp");
    // The message's aperture plane: normal z_palm, through the mean of its contacts.
    let msg = preshape_ros::wire::convert::planned_grasp(best, &header);
    let [a, b, c, d] = msg.aperture_plane.coef;
    let n = Vector3::new(a, b, c);
    assert!((n - approach(best)).norm() < 1e-9);
    let mean = msg
        .contacts
        .iter()
        .map(|c| Vector3::new(c.point.x, c.point.y, c.point.z))
        .sum::<Vector3<f64>>()
        / msg.contacts.len() as f64;
    assert!((n.dot(&mean) + d).abs() < 1e-9);
}

/// The 60 × 40 × 80 mm cuboid 3 mm in front of a wall (600 × 300 mm, facing −y), two cameras
/// on the room's side (azimuths 225° and 315°), four side approaches. The wall is found as a
/// wall, not as a face of the box's object; the box is one object; and every grasp approaches
/// from the free sides: none moves away from the wall (which would start the palm behind it),
/// palm and links stay on the room's side of the wall's plane at both ends of the approach,
/// and every grasp is valid against the true mesh, wall included. Without the wall the same
/// views give grasps that approach from behind: the wall is what stops them.
#[test]
fn against_a_wall_grasps_approach_only_from_the_free_sides() {
    use preshape_core::geometry::P3;
    use preshape_core::objects::{self, ObjectParams};
    use preshape_core::plan_objects;
    let wall_y = 0.023;
    let room = Vector3::new(0.0, -1.0, 0.0);
    let cameras = [225f64, 315.0].map(|az| preshape_sim::camera_view_from(az.to_radians()));
    let cfg = with_sides(4);
    let run = |scene: &Scene| {
        let scans = captured(scene, &cameras);
        let views: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
        let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
        let measured = preshape_core::obstacle_points(&views, &segs);
        let obstacles = obstacles_of(&views, &segs);
        let mut patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
        let found = objects::find(&measured, &mut patches, &ObjectParams::default());
        let plan = plan_objects(
            &patches,
            &found,
            Some(&obstacles),
            &cfg.hand,
            &cfg.planner,
            &ObjectParams::default(),
        )
        .unwrap();
        (patches, found, plan)
    };
    let backwards = |plan: &Plan| {
        plan.grasps
            .iter()
            .filter(|g| approach(g).dot(&room) > 0.5)
            .count()
    };

    let (_, _, open) = run(&cuboid());
    eprintln!(
        "no wall: {} grasps, {} approaching from behind",
        open.grasps.len(),
        backwards(&open)
    );
    assert!(
        backwards(&open) > 0,
        "without the wall nothing came from behind"
    );

    let scene = cuboid().with_wall(P3::new(0.0, wall_y, 0.0), room, 0.6, 0.3);
    let (patches, found, plan) = run(&scene);
    let walls: Vec<_> = patches.iter().filter(|p| p.wall).collect();
    assert!(!walls.is_empty(), "no wall found");
    for w in &walls {
        assert!(
            w.normal.dot(&room) > 3f64.to_radians().cos(),
            "wall {} faces {:?}",
            w.id,
            w.normal
        );
        assert!(
            (w.centroid.y - wall_y).abs() < 0.003,
            "wall {} at y {}",
            w.id,
            w.centroid.y
        );
        assert!(found.iter().all(|o| !o.patches.contains(&w.id)));
    }
    assert_eq!(found.len(), 1, "objects: {found:?}");
    let verdicts: Vec<String> = plan
        .features
        .iter()
        .filter(|(id, _)| walls.iter().any(|w| w.id == *id))
        .map(|(_, v)| v.to_string())
        .collect();
    assert_eq!(verdicts.len(), walls.len(), "a wall without a verdict");
    assert!(verdicts.iter().all(|v| v.contains("wall")), "{verdicts:?}");

    eprintln!("{}: {} grasps", scene.name, plan.grasps.len());
    assert!(!plan.grasps.is_empty(), "no grasp in front of the wall");
    let hand = &cfg.hand;
    let d = cfg.planner.approach_distance;
    for g in &plan.grasps {
        let a = approach(g);
        assert!(
            a.dot(&room) <= 1e-6,
            "{} moves away from the wall: {a:?}",
            g.id
        );
        // The palm box's corners at the grasp and where the approach starts.
        for back in [0.0, d] {
            let w = nalgebra::Translation3::from(-a * back) * g.wrist_pose;
            for k in 0..8 {
                let (lo, hi) = (hand.palm_box_min, hand.palm_box_max);
                let c = P3::new(
                    if k & 1 == 0 { lo[0] } else { hi[0] },
                    if k & 2 == 0 { lo[1] } else { hi[1] },
                    if k & 4 == 0 { lo[2] } else { hi[2] },
                );
                let y = (w * c).y;
                assert!(
                    y < wall_y,
                    "{}: palm corner at y {y:.4} behind the wall",
                    g.id
                );
            }
        }
    }
    let tris = triangles(&scene);
    let surface = surface_samples(&tris);
    let margin = cfg.planner.edge_margin;
    let bad: Vec<String> = plan
        .grasps
        .iter()
        .flat_map(|g| violations(g, &tris, &surface, margin))
        .collect();
    assert!(bad.is_empty(), "{} invalid: {bad:#?}", bad.len());

    // The same scene from the command line: the wall is named as such, and bad distances and
    // exact faces (which no sensor sees a wall in) are refused with the reason.
    let bin = env!("CARGO_BIN_EXE_preshape");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let scene_args = [
        "--object",
        "cuboid",
        "--sensor",
        "camera",
        "--azimuths",
        "225,315",
        "--wall",
        "0.023",
    ];
    let out = run(&[&["plan", "--simulate"][..], &scene_args].concat());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("a wall: an upright support plane"), "{text}");
    let out = run(&["plan", "--simulate", "--wall", "nan"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a distance in (0, 1] m"));
    let out = run(&["plan", "--wall", "0.05"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("add --simulate"));
}

/// A cylinder (r 22 mm, 120 mm long, the curved tests') lying on the table, two cameras, `axis_tilts: 2`: besides
/// top-down, aperture planes through its axis tilted 30° and 60° each side of vertical. Tilted
/// grasps are published, each with z_palm normal to the true axis and 30° or 60° from
/// vertical, every one valid against the true cylinder (contacts on it within 1 mm, normals
/// within 5°, off its end caps by the edge margin, μ by LP from the true normals in the grasp's
/// own aperture plane) and clear of the mesh and the table. An arm that can only come in 30°
/// off vertical (a 10° cone about one tilted approach) gets only tilted grasps.
#[test]
fn planes_through_a_lying_cylinders_axis_give_tilted_grasps() {
    let (r, len, yaw) = (0.022, 0.120, 0.3f64);
    let axis = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let scene = Scene::lying_cylinder(r, len, 128, yaw);
    let truth = crate::curved::lying_truth(r, len, yaw);
    let mut cfg = PlannerConfig::default();
    cfg.planner.axis_tilts = 2;
    let plan = planned(&scene, &cfg);
    let tilted: Vec<_> = plan
        .grasps
        .iter()
        .filter(|g| g.id.contains("-tilt"))
        .collect();
    eprintln!(
        "{}: {} tilted grasps of {}: {:?}",
        scene.name,
        tilted.len(),
        plan.grasps.len(),
        tilted.iter().map(|g| &g.id).collect::<Vec<_>>()
    );
    assert!(!tilted.is_empty(), "no grasp through the axis");
    for g in &tilted {
        let a = approach(g);
        assert!(
            a.dot(&axis).abs() < 0.02,
            "{}: z_palm {a:?} not normal to the axis",
            g.id
        );
        let tilt = (-a.z).acos().to_degrees();
        assert!(
            (tilt - 30.0).abs() < 1.5 || (tilt - 60.0).abs() < 1.5,
            "{}: {tilt:.1}° from vertical",
            g.id
        );
    }
    let bad: Vec<String> = plan
        .grasps
        .iter()
        .flat_map(|g| crate::curved::violations(g, &truth, &scene))
        .collect();
    assert!(bad.is_empty(), "{} invalid: {bad:#?}", bad.len());

    let towards = approach(tilted[0]);
    cfg.planner.approach_axis = towards.into();
    cfg.planner.approach_cone = 10f64.to_radians();
    let narrow = planned(&scene, &cfg);
    assert!(!narrow.grasps.is_empty());
    for g in &narrow.grasps {
        assert!(g.id.contains("-tilt"), "{}", g.id);
        assert!(
            approach(g).angle(&towards) <= 10f64.to_radians() + 1e-9,
            "{}",
            g.id
        );
    }
}
