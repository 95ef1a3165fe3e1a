//! Depth-camera views (issue 13): a RealSense-like pinhole camera (640 × 480, f = 600 px, depth
//! noise σ = 1.5 mm at 0.5 m growing as z², 1 mm depth unit, 1% dropout) segmented in its own
//! pixel grid, scored against the simulator's ground truth (Hoover et al. at T = 0.8).

use crate::validity::{surface_samples, triangles, violations};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape_core::geometry::P3;
use preshape_core::segmentation::{segment_view, segment_views, SegmentationParams, ViewInput};
use preshape_core::{obstacles_of, plan_among, PlannerConfig};
use preshape_sim::eval::{angle_between, compare};
use preshape_sim::{
    camera_view_from, capture, default_camera_views, CameraConfig, FaceTruth, RangeScan, Scene,
    Solid,
};
use std::collections::HashMap;

fn yaw(deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians()),
    )
}

pub fn planar_scenes() -> Vec<Scene> {
    vec![
        Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity()),
        Scene::from_solid(&Solid::cuboid(0.080, 0.050, 0.050), &yaw(30.0)),
        Scene::from_solid(&Solid::triangular_prism(0.060, 0.050), &yaw(10.0)),
        Scene::from_solid(&Solid::six_plane_polyhedron(), &yaw(-20.0)),
    ]
}

/// The two cameras of a two-camera rig: 0.5 m away, 50° above the table, from opposite
/// diagonals.
pub fn two_cameras() -> [Isometry3<f64>; 2] {
    default_camera_views()
}

fn visible(s: &RangeScan) -> HashMap<u32, usize> {
    let mut v: HashMap<u32, usize> = HashMap::new();
    for l in &s.labels {
        *v.entry(*l).or_default() += 1;
    }
    v
}

#[test]
fn camera_views_detect_planar_faces_in_their_own_pixels() {
    let params = SegmentationParams::default();
    let cam = CameraConfig::default();
    let (mut cases, mut found, mut normals_ok) = (0, 0, 0);
    let mut failures = Vec::new();
    for scene in planar_scenes() {
        for (v, pose) in two_cameras().iter().enumerate() {
            let s = capture(&scene, pose, v as u32, &cam);
            let seg = segment_view(&s.view_input(), 1, &params).unwrap();
            let h = compare(&s.labels, &seg.labels, 0.8);
            let what = format!("{} view {v}", scene.name);
            for (&label, &count) in &visible(&s) {
                let Some(FaceTruth::Plane { normal }) = scene.truth(label) else {
                    continue;
                };
                if label == 0 || count < 400 {
                    continue;
                }
                cases += 1;
                match h.is_correct(label) {
                    Some(pid) => {
                        found += 1;
                        let p = seg.patches.iter().find(|p| p.id == pid).unwrap();
                        let err = angle_between(&p.normal.into_inner(), normal).to_degrees();
                        if err <= 3.0 {
                            normals_ok += 1;
                        } else {
                            failures.push(format!("{what}: face {label} normal off by {err:.2}°"));
                        }
                    }
                    None => failures.push(format!(
                        "{what}: face {label} ({count} px) not correctly detected; {} patches",
                        seg.patches.len()
                    )),
                }
            }
        }
    }
    eprintln!("camera: {found}/{cases} faces correct, {normals_ok} normals within 3°");
    for f in &failures {
        eprintln!("  {f}");
    }
    assert!(cases >= 20, "{cases} faces");
    assert!(found * 100 >= 95 * cases, "{found}/{cases}: {failures:#?}");
    assert!(
        normals_ok * 100 >= 95 * cases,
        "{normals_ok}/{cases}: {failures:#?}"
    );
}

/// The true plane (outward unit normal n, offset d with n · p = d, world frame) of every planar
/// face, from the simulator's noise-free points of that face.
fn true_planes(scene: &Scene, pose: &Isometry3<f64>) -> HashMap<u32, (Vector3<f64>, f64)> {
    let clean = CameraConfig {
        noise_at_half_metre: 0.0,
        depth_unit: 0.0,
        dropout: 0.0,
        ..Default::default()
    };
    let s = capture(scene, pose, 0, &clean);
    let mut out = HashMap::new();
    for label in 1..scene.truth.len() as u32 {
        let Some(FaceTruth::Plane { normal }) = scene.truth(label) else {
            continue;
        };
        let mut d: Vec<f64> = (0..s.labels.len())
            .filter(|&k| s.labels[k] == label)
            .map(|k| {
                let p = s.points[k];
                let w = pose * P3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                normal.dot(&w.coords)
            })
            .collect();
        if d.is_empty() {
            continue;
        }
        let m = d.len() / 2;
        out.insert(
            label,
            (*normal, *d.select_nth_unstable_by(m, f64::total_cmp).1),
        );
    }
    out
}

/// Flying pixels at every depth step (the camera's near pixel of each step over 20 mm reports a
/// depth 20–80% of the way to the far surface): none may join a patch off that patch's true
/// face, and the faces are still found.
#[test]
fn flying_pixels_at_depth_steps_join_no_patch() {
    let params = SegmentationParams::default();
    let cam = CameraConfig {
        flying_pixels: 1.0,
        ..Default::default()
    };
    let (mut flying, mut joined, mut cases, mut found) = (0, 0, 0, 0);
    for scene in planar_scenes() {
        for (v, pose) in two_cameras().iter().enumerate() {
            let s = capture(&scene, pose, v as u32, &cam);
            let seg = segment_view(&s.view_input(), 1, &params).unwrap();
            let planes = true_planes(&scene, pose);
            // Each patch's face: the ground-truth label most of its pixels carry.
            let mut votes: HashMap<u32, HashMap<u32, usize>> = HashMap::new();
            for (k, &l) in seg.labels.iter().enumerate() {
                if l != 0 && s.labels[k] != 0 {
                    *votes.entry(l).or_default().entry(s.labels[k]).or_default() += 1;
                }
            }
            let face_of = |patch: u32| {
                votes[&patch]
                    .iter()
                    .max_by_key(|(_, c)| **c)
                    .map(|(l, _)| *l)
            };
            for k in 0..s.labels.len() {
                let p = s.points[k];
                // A flying pixel: a return the simulator labelled with no face.
                if s.labels[k] != 0 || !p[2].is_finite() {
                    continue;
                }
                flying += 1;
                let patch = seg.labels[k];
                if patch == 0 {
                    continue;
                }
                let Some((n, d)) = face_of(patch).and_then(|f| planes.get(&f)) else {
                    continue;
                };
                let w = pose * P3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                // Off its patch's face by more than 3 σ at its depth.
                let sigma = cam.noise_at_half_metre * (p[2] as f64 / 0.5).powi(2);
                if (n.dot(&w.coords) - d).abs() > 3.0 * sigma + 0.001 {
                    joined += 1;
                }
            }
            let h = compare(&s.labels, &seg.labels, 0.8);
            for (&label, &count) in &visible(&s) {
                if label != 0 && count >= 400 && planes.contains_key(&label) {
                    cases += 1;
                    found += h.is_correct(label).is_some() as usize;
                }
            }
        }
    }
    eprintln!(
        "{flying} flying pixels, {joined} joined a patch off its face; {found}/{cases} faces"
    );
    assert!(flying > 1000, "the simulator made {flying} flying pixels");
    // Without the rejection 2 of 1203 join (the fill's residual test stops the rest).
    assert_eq!(
        joined, 0,
        "{joined} of {flying} flying pixels joined a patch"
    );
    assert!(found * 100 >= 95 * cases, "{found}/{cases} faces correct");
}

/// A two-camera rig's views of the cuboid and the prism plan grasps, every one valid by the
/// independent checks against the true mesh (contacts on a true face away from its edges, no
/// link or palm in the object or the table, at the approach or along the closure).
#[test]
fn two_cameras_plan_valid_grasps_on_the_cuboid_and_the_prism() {
    let cfg = PlannerConfig::default();
    let cam = CameraConfig::default();
    let mut bad = Vec::new();
    // The boxes from the rig's diagonals; the prism (face normals at 70°, 190° and 310°) from
    // 130° and 310°, where each face is seen: from the diagonals its third face would be
    // beyond the camera's grazing limit.
    let rigs = [
        two_cameras(),
        two_cameras(),
        [130f64, 310.0].map(|a| camera_view_from(a.to_radians())),
    ];
    for (scene, rig) in planar_scenes().into_iter().zip(rigs) {
        let scans: Vec<RangeScan> = rig
            .iter()
            .enumerate()
            .map(|(v, pose)| capture(&scene, pose, v as u32, &cam))
            .collect();
        let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
        let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
        let obstacles = obstacles_of(&views, &segs);
        let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
        let plan = plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
        let tris = triangles(&scene);
        let surface = surface_samples(&tris);
        eprintln!("{}: {} grasps", scene.name, plan.grasps.len());
        assert!(!plan.grasps.is_empty(), "{}: no grasp", scene.name);
        for g in &plan.grasps {
            bad.extend(violations(g, &tris, &surface, cfg.planner.edge_margin));
        }
    }
    assert!(bad.is_empty(), "{} invalid: {bad:#?}", bad.len());
}

/// A shipped camera bag replayed on the cloud topics it holds: each set of views' grasp
/// count, and every way a grasp is not valid on `scene`'s true mesh.
fn replay_camera_bag(name: &str, scene: &Scene) -> (Vec<usize>, Vec<String>) {
    replay_camera_bag_with(name, scene, &PlannerConfig::default(), |_| {})
}

/// As [`replay_camera_bag`], planned with `cfg`, each pair's output also handed to `each`.
fn replay_camera_bag_with(
    name: &str,
    scene: &Scene,
    cfg: &PlannerConfig,
    mut each: impl FnMut(&preshape_ros::session::PairOutput),
) -> (Vec<usize>, Vec<String>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name);
    let reader = preshape_ros::bag::BagReader::open(&path).unwrap();
    let opts = preshape_ros::session::ReplayOptions {
        session: preshape_ros::session::SessionConfig {
            cloud_topics: reader.cloud_topics().unwrap(),
            ..Default::default()
        },
        ..Default::default()
    };
    let tris = triangles(scene);
    let surface = surface_samples(&tris);
    let (mut per_pair, mut bad) = (Vec::new(), Vec::new());
    let stats = preshape_ros::session::replay_stream(
        reader.messages(),
        &opts,
        cfg,
        &SegmentationParams::default(),
        None::<&mut preshape_ros::bag::BagWriter<std::io::Cursor<Vec<u8>>>>,
        |r, _| {
            each(r);
            per_pair.push(r.plan.grasps.len());
            for g in &r.plan.grasps {
                bad.extend(violations(g, &tris, &surface, cfg.planner.edge_margin));
            }
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(stats.pairs, 2, "{name}: {:?}", stats.rejected);
    (per_pair, bad)
}

fn prism() -> Scene {
    Scene::from_solid(
        &Solid::triangular_prism(0.060, 0.050),
        &Isometry3::identity(),
    )
}

/// The shipped two-camera bag (`preshape simulate --sensor camera --object prism --azimuths
/// 130,310 --frames 2`) replays with the cameras' topics and plans grasps on every pair, each
/// valid by the independent checks against the prism's true mesh.
#[test]
fn the_shipped_camera_bag_replays_with_valid_grasps() {
    let (per_pair, bad) = replay_camera_bag("camera_prism.mcap", &prism());
    assert!(per_pair.iter().all(|n| *n > 0), "{per_pair:?}");
    assert!(bad.is_empty(), "{bad:#?}");
}

/// One camera alone (`preshape simulate --sensor camera --object prism --azimuths 0 --frames 2
/// --bag bags/camera_single_prism.mcap`): facing one of the prism's vertical edges it sees two
/// faces whose normals are 120° apart, opposed enough (60° each side of the line between the
/// contacts, μ = tan 30°) for a grasp with nothing on the hidden third face.
#[test]
fn one_camera_alone_plans_valid_grasps_on_the_prism() {
    // This camera sees the faces at 60° from head-on; the defaults plan on it (the normal
    // check allows for the camera's noise). Every grasp is checked against the true mesh below.
    let cfg = PlannerConfig::default();
    let (per_pair, bad) =
        replay_camera_bag_with("camera_single_prism.mcap", &prism(), &cfg, |_| {});
    eprintln!("one camera, prism: grasps per frame {per_pair:?}");
    assert!(per_pair.iter().all(|n| *n > 0), "{per_pair:?}");
    assert!(bad.is_empty(), "{bad:#?}");
}

/// One camera sees a box's faces at most 90° apart: planned on its segmented patches alone
/// (no object stage, so no side is inferred), no candidate set has opposition and nothing is
/// published (a grasp would need a hidden side).
#[test]
fn one_camera_alone_publishes_no_grasp_on_a_box_it_cannot_see_round() {
    let params = SegmentationParams::default();
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let cfg = PlannerConfig::default();
    for az in [0.0f64, 45.0, 90.0, 225.0] {
        let pose = camera_view_from(az.to_radians());
        let s = capture(&scene, &pose, 0, &CameraConfig::default());
        let views = [s.view_input()];
        let segs = segment_views(&views, &params).unwrap();
        let patches: Vec<_> = segs.iter().flat_map(|s| s.patches.clone()).collect();
        let obstacles = obstacles_of(&views, &segs);
        let plan = plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
        assert_eq!(
            plan.counts.two_feature + plan.counts.three_feature,
            0,
            "azimuth {az}"
        );
        assert!(plan.grasps.is_empty());
    }
}

/// With the defaults (`objects.hidden_faces` on), one camera's view of a box gets the sides it could not see,
/// inferred from the top's far edges, and the planner grasps across them. Each inferred side
/// is checked against the box's true mesh (its plane within 1.5 mm of a true face's, normal
/// within 2°), and every grasp by the independent checks against the whole true mesh.
#[test]
fn one_camera_plans_valid_grasps_on_a_box_with_its_hidden_sides_inferred() {
    let params = SegmentationParams::default();
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let cfg = PlannerConfig::default();
    let tris = triangles(&scene);
    let surface = surface_samples(&tris);
    let mut bad = Vec::new();
    for az in [0.0f64, 45.0, 90.0, 225.0] {
        let pose = camera_view_from(az.to_radians());
        let s = capture(&scene, &pose, 0, &CameraConfig::default());
        let views = [s.view_input()];
        let segs = segment_views(&views, &params).unwrap();
        let mut patches: Vec<_> = segs.iter().flat_map(|s| s.patches.clone()).collect();
        let measured = preshape_core::obstacle_points(&views, &segs);
        let found = preshape_core::objects::find(&measured, &mut patches, &cfg.objects);
        assert_eq!(found.len(), 1, "azimuth {az}");
        let inferred: Vec<_> = patches.iter().filter(|p| p.inferred).collect();
        assert!(!inferred.is_empty(), "azimuth {az}: no side inferred");
        for p in &inferred {
            let plane = p.plane().unwrap();
            let fits = tris.iter().any(|([a, ..], n)| {
                n.dot(&plane.normal.into_inner()) > 2f64.to_radians().cos()
                    && (a.coords.dot(&plane.normal) - plane.offset).abs() < 0.0015
            });
            assert!(
                fits,
                "azimuth {az}: inferred side {} {:?} on no true face",
                p.id, plane
            );
            assert!(found[0].patches.contains(&p.id));
        }
        let obstacles = preshape_core::Obstacles::new(measured);
        let plan = preshape_core::plan_objects(
            &patches,
            &found,
            Some(&obstacles),
            &cfg.hand,
            &cfg.planner,
            &cfg.objects,
        )
        .unwrap();
        eprintln!(
            "one camera, box at {az}°: {} sides inferred, {} grasps",
            inferred.len(),
            plan.grasps.len()
        );
        assert!(!plan.grasps.is_empty(), "azimuth {az}: no grasp");
        for g in &plan.grasps {
            bad.extend(violations(g, &tris, &surface, cfg.planner.edge_margin));
        }
    }
    assert!(bad.is_empty(), "{} invalid: {bad:#?}", bad.len());
}

/// The inference takes only boxes: one camera's views of the prism (standing on a triangle)
/// and of the cylinder get no inferred side.
#[test]
fn hidden_sides_are_inferred_for_boxes_only() {
    let params = SegmentationParams::default();
    let cfg = PlannerConfig::default();
    let cylinder = Scene::cylinder(0.035, 0.080, 128, Vector3::zeros());
    for scene in [prism(), cylinder] {
        for az in [0.0f64, 45.0, 90.0, 225.0] {
            let s = capture(
                &scene,
                &camera_view_from(az.to_radians()),
                0,
                &CameraConfig::default(),
            );
            let views = [s.view_input()];
            let segs = segment_views(&views, &params).unwrap();
            let mut patches: Vec<_> = segs.iter().flat_map(|s| s.patches.clone()).collect();
            let measured = preshape_core::obstacle_points(&views, &segs);
            preshape_core::objects::find(&measured, &mut patches, &cfg.objects);
            let n = patches.iter().filter(|p| p.inferred).count();
            assert_eq!(n, 0, "{} at {az}°: {n} sides inferred", scene.name);
        }
    }
}

/// The shipped single-camera box bag (`preshape simulate --sensor camera --object cuboid
/// --azimuths 225 --frames 2 --bag bags/camera_single_cuboid.mcap`) through the node's own
/// pair job: nothing without `objects.hidden_faces`; with the defaults, grasps on every frame,
/// each valid by the independent checks, and the GraspPlan marks the two inferred sides (no
/// points).
#[test]
fn the_shipped_single_camera_box_bag_plans_with_hidden_sides_inferred() {
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let mut off = PlannerConfig::default();
    off.objects.hidden_faces = false;
    let (per_pair, _) = replay_camera_bag_with("camera_single_cuboid.mcap", &scene, &off, |_| {});
    assert_eq!(per_pair, vec![0, 0]);
    let cfg = PlannerConfig::default();
    let mut marked = Vec::new();
    let (per_pair, bad) = replay_camera_bag_with("camera_single_cuboid.mcap", &scene, &cfg, |r| {
        let inferred: Vec<_> = r.grasp_plan.patches.iter().filter(|p| p.inferred).collect();
        marked.push((
            inferred.len(),
            inferred.iter().all(|p| p.point_count == 0 && p.object == 1),
        ));
    });
    eprintln!("one camera, box bag: grasps per frame {per_pair:?}");
    assert!(per_pair.iter().all(|n| *n > 0), "{per_pair:?}");
    assert!(bad.is_empty(), "{bad:#?}");
    assert_eq!(marked, vec![(2, true), (2, true)]);
}
