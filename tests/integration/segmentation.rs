//! Segmentation of simulated striper views against the simulator's ground truth, scored with the
//! Hoover et al. comparison at T = 0.8.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape_core::segmentation::{segment_view, segment_views, SegmentationParams, ViewInput};
use preshape_core::surface::{QuadricClass, Surface};
use preshape_core::Error;
use preshape_sim::eval::{angle_between, compare};
use preshape_sim::Solid;
use preshape_sim::{default_views, scan, RangeScan, StriperConfig};
use preshape_sim::{FaceTruth, Scene, TABLE_LABEL};
use std::collections::HashMap;
use std::path::Path;

fn meshes() -> Vec<Scene> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    ["toy_cube", "toy_prism", "toy_cylinder", "mug"]
        .iter()
        .map(|m| {
            let raw = preshape_sim::load_obj(&dir.join(format!("{m}.obj"))).unwrap();
            Scene::from_mesh(m, &raw, &UnitQuaternion::identity(), 0.3)
        })
        .collect()
}

fn scenes() -> Vec<Scene> {
    let yaw = |deg: f64| {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians()),
        )
    };
    let mut v = vec![
        Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity()),
        Scene::from_solid(&Solid::cuboid(0.080, 0.050, 0.050), &yaw(30.0)),
        Scene::from_solid(&Solid::triangular_prism(0.060, 0.050), &yaw(10.0)),
        Scene::from_solid(&Solid::six_plane_polyhedron(), &yaw(-20.0)),
        Scene::cylinder(0.035, 0.080, 128, Vector3::zeros()),
        Scene::sphere(0.040, 64, Vector3::zeros()),
    ];
    v.extend(meshes());
    v
}

fn input(s: &RangeScan) -> ViewInput<'_> {
    s.view_input()
}

#[test]
fn planar_faces_are_detected_and_nothing_spans_a_sharp_crease() {
    let params = SegmentationParams::default();
    let (mut cases, mut found, mut normals_ok) = (0, 0, 0);
    let mut cylinder_checked = 0;
    let mut failures = Vec::new();
    for scene in scenes() {
        for noise in [0.0, 0.0003] {
            let cfg = StriperConfig {
                noise,
                ..Default::default()
            };
            for (v, pose) in default_views().iter().enumerate() {
                let s = scan(&scene, pose, v as u32, &cfg);
                let seg = segment_view(&input(&s), 1, &params).unwrap();
                let h = compare(&s.labels, &seg.labels, 0.8);
                let mut visible: HashMap<u32, usize> = HashMap::new();
                for l in &s.labels {
                    *visible.entry(*l).or_default() += 1;
                }
                let what = format!("{} σ={noise} view {v}", scene.name);
                // Every ground-truth planar face with ≥ 400 visible points, correct at T = 0.8,
                // its patch's normal within 2°.
                for (&label, &count) in &visible {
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
                            if err <= 2.0 {
                                normals_ok += 1;
                            } else {
                                failures
                                    .push(format!("{what}: face {label} normal off by {err:.2}°"));
                            }
                            if label == TABLE_LABEL {
                                assert!(
                                    p.support,
                                    "{what}: the table patch is not marked as support"
                                );
                            }
                        }
                        None => failures.push(format!(
                            "{what}: face {label} ({count} px) not correctly detected"
                        )),
                    }
                }
                // No patch spans two faces meeting at 30° or more (each holding ≥ 10% and 20 px).
                for p in &seg.patches {
                    let mut inside: HashMap<u32, usize> = HashMap::new();
                    for (k, l) in seg.labels.iter().enumerate() {
                        if *l == p.id && s.labels[k] != 0 {
                            *inside.entry(s.labels[k]).or_default() += 1;
                        }
                    }
                    let big: Vec<u32> = inside
                        .iter()
                        .filter(|(_, &c)| c >= 20 && c * 10 >= p.point_count as usize)
                        .map(|(l, _)| *l)
                        .collect();
                    for a in &big {
                        for b in &big {
                            if let (
                                Some(FaceTruth::Plane { normal: na }),
                                Some(FaceTruth::Plane { normal: nb }),
                            ) = (scene.truth(*a), scene.truth(*b))
                            {
                                let ang = na.angle(nb).to_degrees();
                                assert!(
                                    a == b || ang < 30.0,
                                    "{what}: patch {} spans faces {a} and {b} ({ang:.0}° apart)",
                                    p.id
                                );
                            }
                        }
                    }
                }
                // The cylinder's curved face: one cylinder patch, radius within 5%.
                if scene.name == "cylinder" {
                    let (_, pid) = compare(&s.labels, &seg.labels, 0.8)
                        .correct
                        .iter()
                        .copied()
                        .find(|(g, _)| *g == 2)
                        .unwrap_or_else(|| panic!("{what}: curved face not correctly detected"));
                    let p = seg.patches.iter().find(|p| p.id == pid).unwrap();
                    match p.surface {
                        Surface::Quadric {
                            class: QuadricClass::Cylinder,
                            radius,
                            convex,
                            ..
                        } => {
                            assert!(
                                (radius - 0.035).abs() <= 0.05 * 0.035,
                                "{what}: radius {radius}"
                            );
                            assert!(convex, "{what}");
                        }
                        ref other => panic!("{what}: curved face came out as {other:?}"),
                    }
                    cylinder_checked += 1;
                }
            }
        }
    }
    println!("planar faces ≥ 400 px: {found}/{cases} correctly detected, {normals_ok} with normals within 2°");
    for f in &failures {
        println!("  {f}");
    }
    assert!(cases >= 60, "{cases} cases");
    assert!(
        found as f64 >= 0.95 * cases as f64,
        "{found}/{cases}: {failures:#?}"
    );
    assert!(normals_ok as f64 >= 0.95 * cases as f64);
    assert_eq!(cylinder_checked, 4);
}

#[test]
fn bad_clouds_give_errors_or_empty_results() {
    let p = SegmentationParams::default();
    let pose = Isometry3::identity();
    let v = |w: usize, h: usize, pts: &[[f32; 3]]| {
        segment_view(
            &ViewInput {
                view: 0,
                width: w,
                height: h,
                points: pts,
                sensor_pose: pose,
            },
            1,
            &p,
        )
    };
    assert!(matches!(v(0, 0, &[]), Err(Error::Empty { .. })));
    let nan = vec![[f32::NAN; 3]; 100];
    assert!(matches!(
        v(10, 10, &nan),
        Err(Error::TooFewPoints { valid: 0, .. })
    ));
    let few: Vec<[f32; 3]> = (0..40).map(|i| [i as f32 * 0.001, 0.0, 0.3]).collect();
    assert!(matches!(v(40, 1, &few), Err(Error::TooFewPoints { .. })));
    assert!(matches!(v(7, 7, &few), Err(Error::Dimensions { .. })));
    // A flat table with no object: only the support.
    let cfg = StriperConfig::default();
    let mut empty = Scene::cylinder(0.0001, 0.0001, 8, Vector3::zeros());
    empty.mesh.triangles.truncate(2);
    empty.mesh.labels.truncate(2);
    let s = scan(&empty, &default_views()[0], 0, &cfg);
    let seg = segment_view(&input(&s), 1, &p).unwrap();
    assert!(!seg.patches.is_empty());
    assert!(
        seg.patches.iter().all(|p| p.support),
        "{:?}",
        seg.patches
            .iter()
            .map(|p| (p.id, p.normal))
            .collect::<Vec<_>>()
    );
    // Infinite coordinates are no return.
    let mut pts = s.points.clone();
    pts[1000] = [f32::INFINITY, 0.0, 0.3];
    assert!(segment_view(
        &ViewInput {
            points: &pts,
            ..input(&s)
        },
        1,
        &p
    )
    .is_ok());
    // A sensor pose that is not one: refused, not planned into NaN patches.
    let mut bad_pose = input(&s);
    bad_pose.sensor_pose.translation.x = f64::NAN;
    assert!(matches!(
        segment_view(&bad_pose, 1, &p),
        Err(Error::SensorPose { view: 0 })
    ));
    // One stray point 1e30 m off, organized or not: the extent is refused with the reason. (The
    // cell count used to overflow to an empty grid, and indexing it panicked.)
    pts[1000] = [1e30, 0.0, 0.3];
    for (w, h) in [(s.width, s.height), (s.width * s.height, 1)] {
        let err = segment_view(
            &ViewInput {
                width: w,
                height: h,
                points: &pts,
                ..input(&s)
            },
            1,
            &p,
        )
        .unwrap_err();
        assert!(
            matches!(err, Error::TooLarge { extent, .. } if extent[0] > 1e29),
            "{err}"
        );
        assert!(err.to_string().contains("a stray point far off"), "{err}");
    }
}

#[test]
fn unorganized_clouds_match_organized_ones() {
    // The cuboid's view as an unorganized (height 1) shuffled cloud: projected back onto the
    // 1 mm grid along the optical axis it gives the same faces.
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let s = scan(&scene, &default_views()[0], 0, &StriperConfig::default());
    let (mut pts, mut gt) = (Vec::new(), Vec::new());
    let mut order: Vec<usize> = (0..s.points.len())
        .filter(|&k| s.points[k][2].is_finite())
        .collect();
    order.reverse();
    for k in order {
        pts.push(s.points[k]);
        gt.push(s.labels[k]);
    }
    let seg = segment_view(
        &ViewInput {
            view: 0,
            width: pts.len(),
            height: 1,
            points: &pts,
            sensor_pose: s.sensor_pose,
        },
        1,
        &SegmentationParams::default(),
    )
    .unwrap();
    let h = compare(&gt, &seg.labels, 0.8);
    for face in [TABLE_LABEL, 3, 4, 7] {
        assert!(h.is_correct(face).is_some(), "face {face}: {h:?}");
    }
    // Two views: ids run on.
    let s1 = scan(&scene, &default_views()[1], 1, &StriperConfig::default());
    let both = segment_views(&[input(&s), input(&s1)], &SegmentationParams::default()).unwrap();
    let n0 = both[0].patches.len() as u32;
    assert_eq!(both[1].patches[0].id, n0 + 1);
    // The views run on their own threads; the result is what one view after another gives.
    let params = SegmentationParams::default();
    let alone = [
        segment_view(&input(&s), 1, &params).unwrap(),
        segment_view(&input(&s1), n0 + 1, &params).unwrap(),
    ];
    for (a, b) in alone.iter().zip(&both) {
        assert_eq!(a.labels, b.labels);
        assert_eq!(format!("{:?}", a.patches), format!("{:?}", b.patches));
    }
    // A bad view fails the call with its own error, whichever thread it ran on.
    let nan = vec![[f32::NAN; 3]; 64];
    let bad = ViewInput {
        view: 7,
        width: 8,
        height: 8,
        points: &nan,
        sensor_pose: s.sensor_pose,
    };
    let err = segment_views(&[input(&s), bad], &params).unwrap_err();
    assert!(matches!(err, Error::TooFewPoints { view: 7, .. }), "{err}");
}

/// A fixed-seed generator for the mutations below (a test needs the same cases every run).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }

    fn unit(&mut self) -> f32 {
        (self.next() % 1_000_000) as f32 / 1e6
    }

    fn below(&mut self, n: usize) -> usize {
        self.next() as usize % n
    }
}

#[test]
fn mutated_scans_and_cloud_messages_give_errors_not_panics() {
    use preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2;
    let scene = Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity());
    let cfg = StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    let scans: Vec<RangeScan> = (0..2)
        .map(|v| scan(&scene, &default_views()[v], v as u32, &cfg))
        .collect();
    let (p, hand, planner) = (
        SegmentationParams::default(),
        preshape_core::HandModel::default(),
        preshape_core::PlannerParams::default(),
    );
    let mut rng = Lcg(12345);
    // Point-level damage a driver or a bad transform could do. Before the fix in cf9b0d2 a
    // single 1e30 coordinate panicked the projection.
    for case in 0..30 {
        let s = &scans[case % 2];
        let mut pts = s.points.clone();
        let (mut w, mut h) = (s.width, s.height);
        let kind = case % 10;
        eprintln!("point case {case}, kind {kind}");
        for q in pts.iter_mut() {
            let u = rng.unit();
            match kind {
                0 if u < 0.5 => q[2] = f32::NAN,
                1 if u < 0.01 => q[2] = f32::INFINITY,
                2 if u < 0.01 => q[rng.below(3)] = 1e30,
                3 => q[2] = -q[2],
                4 => q.iter_mut().for_each(|c| *c *= 1e4),
                5 => q.iter_mut().for_each(|c| *c *= 1e-4),
                6 => q[2] = 0.3,
                7 if u < 0.3 => q[0] = f32::NAN,
                8 => q[2] += u * 0.002,
                _ => {}
            }
        }
        if kind == 9 {
            // Unorganized, shuffled, and cut to fewer points than a window.
            for i in (1..pts.len()).rev() {
                pts.swap(i, rng.below(i + 1));
            }
            pts.truncate(if case < 20 { pts.len() } else { 40 });
            (w, h) = (pts.len(), 1);
        }
        let input = ViewInput {
            width: w,
            height: h,
            points: &pts,
            ..input(s)
        };
        if let Ok(seg) = segment_view(&input, 1, &p) {
            let _ = preshape_core::plan(&seg.patches, &hand, &planner);
        }
    }
    // Byte-level damage to the CDR of a cloud, through decoding and the whole pair pipeline, as
    // the node meets it.
    let bytes: Vec<Vec<u8>> = scans
        .iter()
        .map(|s| {
            preshape_ros::wire::msgs::encode(&preshape_ros::wire::pointcloud::build(
                Default::default(),
                s.width,
                s.height,
                &s.points,
                &s.labels,
            ))
        })
        .collect();
    let good: PointCloud2 = preshape_ros::wire::msgs::decode(&bytes[1]).unwrap();
    let mut outcomes = [0usize; 3];
    for case in 0..60 {
        let mut b = bytes[0].clone();
        for _ in 0..1 + rng.below(8) {
            // The header and field descriptions sit in the first 200 bytes.
            let k = if rng.unit() < 0.8 {
                rng.below(200)
            } else {
                rng.below(b.len())
            };
            b[k] = rng.next() as u8;
        }
        if case % 10 == 9 {
            b.truncate(rng.below(b.len()));
        }
        eprintln!("message case {case}");
        let outcome = match preshape_ros::wire::msgs::decode::<PointCloud2>(&b) {
            Err(_) => 0,
            Ok(c) => {
                let pair = [(&c, scans[0].sensor_pose), (&good, scans[1].sensor_pose)];
                match preshape_ros::session::plan_pair(
                    &pair,
                    "world",
                    &Default::default(),
                    &p,
                    1 << 22,
                ) {
                    Err(_) => 1,
                    Ok(_) => 2,
                }
            }
        };
        outcomes[outcome] += 1;
    }
    println!("60 damaged messages: {outcomes:?} undecodable / refused / planned");
    // The mutations reach every outcome, so each path was exercised.
    assert!(outcomes.iter().all(|&n| n > 0), "{outcomes:?}");
}
