//! A cluttered table (issue 13): three objects 42–46 mm apart, seen by the two-camera rig. The
//! simulator's mesh says which object every pixel and every face belongs to; the checks here use
//! only that truth and the independent validity checks.

use crate::camera::two_cameras;
use crate::common::triangle_distance;
use crate::curved::vertical_side;
use crate::validity::{surface_samples, triangles, violations};
use preshape_core::geometry::{P3, V3};
use preshape_core::objects::{self, ObjectParams, SceneObject, Selection};
use preshape_core::segmentation::{segment_views, SegmentationParams, ViewInput, ViewSegmentation};
use preshape_core::{
    obstacle_points, plan_objects, Obstacles, PlannedGrasp, PlannerConfig, SurfacePatch,
};
use preshape_sim::{capture, CameraConfig, RangeScan, Scene};
use std::collections::HashMap;

/// `Scene::cluttered_table`'s layout: the cuboid at (−D, D), the prism at the origin and the
/// cylinder (r 35 mm, 80 mm tall, object 3) at (D, −D).
const D: f64 = 0.100 / std::f64::consts::SQRT_2;
const CYLINDER: u32 = 3;

struct Seen {
    scene: Scene,
    scans: Vec<RangeScan>,
    segs: Vec<ViewSegmentation>,
    patches: Vec<SurfacePatch>,
    measured: Vec<(P3, u32)>,
}

fn seen(scene: Scene, cameras: &[nalgebra::Isometry3<f64>]) -> Seen {
    let cam = CameraConfig::default();
    let scans: Vec<RangeScan> = cameras
        .iter()
        .enumerate()
        .map(|(v, pose)| capture(&scene, pose, v as u32, &cam))
        .collect();
    let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
    let patches = segs.iter().flat_map(|s| s.patches.clone()).collect();
    let measured = obstacle_points(&views, &segs);
    Seen {
        scene,
        scans,
        segs,
        patches,
        measured,
    }
}

/// Each patch's pixels by the true object they show (0: the table).
fn patch_objects(s: &Seen) -> HashMap<u32, HashMap<u32, usize>> {
    let mut out: HashMap<u32, HashMap<u32, usize>> = HashMap::new();
    for (scan, seg) in s.scans.iter().zip(&s.segs) {
        for (&truth, &patch) in scan.labels.iter().zip(&seg.labels) {
            if truth != 0 && patch != 0 {
                let object = s.scene.object_of[truth as usize];
                *out.entry(patch).or_default().entry(object).or_default() += 1;
            }
        }
    }
    out
}

/// The true object most of a found object's patch pixels show.
fn true_object(o: &SceneObject, by_patch: &HashMap<u32, HashMap<u32, usize>>) -> u32 {
    let mut votes: HashMap<u32, usize> = HashMap::new();
    for p in &o.patches {
        for (&obj, &n) in by_patch.get(p).into_iter().flatten() {
            *votes.entry(obj).or_default() += n;
        }
    }
    votes
        .into_iter()
        .max_by_key(|&(_, n)| n)
        .map_or(0, |(o, _)| o)
}

/// The independent checks of a grasp on the cluttered table: valid on the true mesh (the
/// cylinder against its analytic side) and every contact on the object it says.
struct Checks<'a> {
    scene: &'a Scene,
    tris: Vec<([P3; 3], V3)>,
    surface: Vec<P3>,
    /// Each of `tris`' object.
    tri_object: Vec<u32>,
}

impl<'a> Checks<'a> {
    fn new(scene: &'a Scene) -> Self {
        let tris = triangles(scene);
        let m = &scene.mesh;
        let tri_object: Vec<u32> = m
            .labels
            .iter()
            .zip(&m.triangles)
            .filter(|(_, t)| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize]);
                (b - a).cross(&(c - a)).norm() > 1e-12
            })
            .map(|(l, _)| scene.object_of[*l as usize])
            .collect();
        assert_eq!(tri_object.len(), tris.len());
        Checks {
            scene,
            surface: surface_samples(&tris),
            tris,
            tri_object,
        }
    }

    /// Why `g`, said to be on true object `want`, is not valid; empty when it is.
    fn grasp(&self, g: &PlannedGrasp, want: u32) -> Vec<String> {
        let margin = PlannerConfig::default().planner.edge_margin;
        let mut bad = if want == CYLINDER {
            // A tessellated curve: checked against the analytic side it samples.
            let side = vertical_side(D, -D, 0.035, 0.0, 0.080);
            crate::curved::violations(g, &side, self.scene)
        } else {
            violations(g, &self.tris, &self.surface, margin)
        };
        for c in &g.contacts {
            let (t, _) = self
                .tris
                .iter()
                .enumerate()
                .map(|(t, ([a, b, cc], _))| (t, triangle_distance(&c.point, a, b, cc)))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            if self.tri_object[t] != want {
                bad.push(format!(
                    "{}: {:?} contact on object {} not {want}",
                    g.id, c.digit, self.tri_object[t]
                ));
            }
        }
        bad
    }
}

/// The true object standing nearest a found object's centroid (the layout of
/// `Scene::cluttered_table`).
fn nearest_true_object(c: &P3) -> u32 {
    let at = [(-D, D), (0.0, 0.0), (D, -D)];
    (1..=3)
        .min_by(|&a, &b| {
            let d = |k: usize| (c.x - at[k - 1].0).hypot(c.y - at[k - 1].1);
            d(a as usize).total_cmp(&d(b as usize))
        })
        .unwrap()
}

/// The shipped cluttered-table bag (`preshape simulate --sensor camera --object clutter
/// --azimuths 225,45 --frames 2 --bag bags/camera_clutter.mcap`) replays, its topics found in
/// the bag; every pair finds the three objects, grasps each, and every grasp is valid and on
/// its own object.
#[test]
fn the_shipped_cluttered_bag_replays_with_valid_grasps_on_every_object() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/camera_clutter.mcap");
    let reader = preshape_ros::bag::BagReader::open(&path).unwrap();
    let topics = reader.cloud_topics().unwrap();
    assert_eq!(topics, ["/camera_a/depth/points", "/camera_b/depth/points"]);
    let opts = preshape_ros::session::ReplayOptions {
        session: preshape_ros::session::SessionConfig {
            cloud_topics: topics,
            ..Default::default()
        },
        ..Default::default()
    };
    let scene = Scene::cluttered_table();
    let check = Checks::new(&scene);
    let (mut per_pair, mut bad) = (Vec::new(), Vec::new());
    let stats = preshape_ros::session::replay_stream(
        reader.messages(),
        &opts,
        &PlannerConfig::default(),
        &SegmentationParams::default(),
        None::<&mut preshape_ros::bag::BagWriter<std::io::Cursor<Vec<u8>>>>,
        |r, _| {
            let plan = &r.plan;
            let truth: HashMap<u32, u32> = plan
                .objects
                .iter()
                .map(|o| (o.id, nearest_true_object(&o.centroid)))
                .collect();
            let mut grasped: Vec<u32> = plan.grasps.iter().map(|g| truth[&g.object]).collect();
            grasped.sort_unstable();
            grasped.dedup();
            per_pair.push((plan.objects.len(), grasped));
            for g in &plan.grasps {
                bad.extend(check.grasp(g, truth[&g.object]));
            }
            // The message says the same: each grasp's and each patch's object.
            let msg = &r.grasp_plan;
            assert_eq!(msg.objects.len(), plan.objects.len());
            for (m, g) in msg.grasps.iter().zip(&plan.grasps) {
                assert_eq!(m.object, g.object);
                let o = msg.objects.iter().find(|o| o.id == m.object).unwrap();
                assert!(o.patches.contains(&m.thumb_patch));
                assert!(m.finger_patches.iter().all(|f| o.patches.contains(f)));
            }
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(stats.pairs, 2, "{:?}", stats.rejected);
    for (n, grasped) in &per_pair {
        assert_eq!(*n, 3, "{per_pair:?}");
        assert_eq!(grasped, &[1, 2, 3], "{per_pair:?}");
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The least distance between each pair of objects (1–2, 1–3, 2–3): every vertex of one to
/// every triangle of the other, both ways (exact for solids standing upright, whose nearest
/// points lie on vertical edges and faces).
fn object_gaps(scene: &Scene) -> [f64; 3] {
    let m = &scene.mesh;
    let of = |o: u32| -> (Vec<P3>, Vec<[P3; 3]>) {
        let tris: Vec<[P3; 3]> = m
            .triangles
            .iter()
            .zip(&m.labels)
            .filter(|(_, l)| scene.object_of[**l as usize] == o)
            .map(|(t, _)| t.map(|i| m.vertices[i as usize]))
            .collect();
        let verts = tris.iter().flatten().copied().collect();
        (verts, tris)
    };
    let gap = |a: u32, b: u32| {
        let ((va, ta), (vb, tb)) = (of(a), of(b));
        let one_way = |v: &[P3], t: &[[P3; 3]]| {
            v.iter()
                .flat_map(|p| t.iter().map(move |[x, y, z]| triangle_distance(p, x, y, z)))
                .fold(f64::INFINITY, f64::min)
        };
        if va.is_empty() || vb.is_empty() {
            return f64::INFINITY;
        }
        one_way(&va, &tb).min(one_way(&vb, &ta))
    };
    [gap(1, 2), gap(1, 3), gap(2, 3)]
}

/// The gap between objects 1 and 2 of a two-object scene (`n` = 2).
fn object_gaps_of(scene: &Scene, n: u32) -> f64 {
    assert_eq!(scene.object_of.iter().max(), Some(&n));
    object_gaps(scene)[0]
}

#[test]
fn a_cluttered_table_is_split_into_its_objects_and_each_gets_valid_grasps_on_itself() {
    let s = seen(Scene::cluttered_table(), &two_cameras());
    let gaps = object_gaps(&s.scene);
    eprintln!(
        "clutter: gaps between the objects {:.1?} mm",
        gaps.map(|g| g * 1e3)
    );
    assert!(gaps.iter().all(|&g| g >= 0.040), "objects ≥ 40 mm apart");
    let by_patch = patch_objects(&s);
    // No patch spans two objects (the table aside: a side face's lowest rows meet it).
    for (patch, objs) in &by_patch {
        let total: usize = objs.values().sum();
        let on_objects: Vec<(u32, usize)> = objs
            .iter()
            .filter(|(o, _)| **o != 0)
            .map(|(o, n)| (*o, *n))
            .collect();
        if on_objects.len() > 1 {
            let most = on_objects.iter().map(|x| x.1).max().unwrap();
            let rest = on_objects.iter().map(|x| x.1).sum::<usize>() - most;
            assert!(
                rest * 100 <= total,
                "patch {patch} spans objects: {on_objects:?} of {total} px"
            );
        }
    }
    let cfg = PlannerConfig::default();
    let found = objects::group(&s.measured, &s.patches, &cfg.objects);
    let truth: Vec<u32> = found.iter().map(|o| true_object(o, &by_patch)).collect();
    eprintln!(
        "clutter: {} objects found: {:?}",
        found.len(),
        found
            .iter()
            .zip(&truth)
            .map(|(o, t)| format!(
                "{} (true {t}): {} patches, {} points, box {:.0}x{:.0}x{:.0} mm",
                o.id,
                o.patches.len(),
                o.point_count,
                o.bounding_box.size.x * 1e3,
                o.bounding_box.size.y * 1e3,
                o.bounding_box.size.z * 1e3
            ))
            .collect::<Vec<_>>()
    );
    // Each box holds its object's true mesh (within the 5 mm the noise moves the extreme points)
    // and overshoots it by no more than 10 mm along any of its axes.
    for (o, &t) in found.iter().zip(&truth) {
        let inv = o.bounding_box.pose.inverse();
        let half = o.bounding_box.size / 2.0;
        let m = &s.scene.mesh;
        let local: Vec<P3> = m
            .triangles
            .iter()
            .zip(&m.labels)
            .filter(|(_, l)| s.scene.object_of[**l as usize] == t)
            .flat_map(|(tri, _)| tri.map(|i| inv * m.vertices[i as usize]))
            .collect();
        for k in 0..3 {
            let lo = local.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = local.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            assert!(
                lo >= -half[k] - 0.005 && hi <= half[k] + 0.005,
                "object {}: axis {k}: mesh {lo:.4}..{hi:.4} outside ±{:.4}",
                o.id,
                half[k]
            );
            assert!(
                2.0 * half[k] <= hi - lo + 0.010,
                "object {}: axis {k}: box {:.4} for a mesh {:.4} across",
                o.id,
                2.0 * half[k],
                hi - lo
            );
        }
    }
    let mut sorted = truth.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, vec![1, 2, 3], "each object found once");

    let obstacles = Obstacles::new(s.measured.iter().copied());
    let plan = plan_objects(
        &s.patches,
        &found,
        Some(&obstacles),
        &cfg.hand,
        &cfg.planner,
        &cfg.objects,
    )
    .unwrap();
    let check = Checks::new(&s.scene);
    let mut bad = Vec::new();
    let mut per_object: HashMap<u32, usize> = HashMap::new();
    for g in &plan.grasps {
        let k = found.iter().position(|o| o.id == g.object).unwrap();
        let want = truth[k];
        *per_object.entry(want).or_default() += 1;
        bad.extend(check.grasp(g, want));
    }
    eprintln!("clutter: grasps per true object {per_object:?}");
    assert!(bad.is_empty(), "{} invalid: {bad:#?}", bad.len());
    for o in 1..=3 {
        assert!(
            per_object.get(&o).copied().unwrap_or(0) > 0,
            "object {o}: no grasp"
        );
    }
}

#[test]
fn the_selection_picks_the_largest_or_the_nearest_object() {
    let s = seen(Scene::cluttered_table(), &two_cameras());
    let by_patch = patch_objects(&s);
    let found = objects::group(&s.measured, &s.patches, &ObjectParams::default());
    let cfg = PlannerConfig::default();
    let obstacles = Obstacles::new(s.measured.iter().copied());
    let plan_with = |choice: &ObjectParams| {
        let (hand, planner) = (&cfg.hand, &cfg.planner);
        plan_objects(&s.patches, &found, Some(&obstacles), hand, planner, choice).unwrap()
    };
    // Nearest to each true object's position on the table: that object, and only its grasps.
    for (want, at) in [
        (1, [-D, D, 0.04]),
        (2, [0.0, 0.0, 0.04]),
        (3, [D, -D, 0.04]),
    ] {
        let choice = ObjectParams {
            selection: Selection::Nearest,
            point: at,
            ..Default::default()
        };
        let plan = plan_with(&choice);
        assert_eq!(plan.planned_objects.len(), 1);
        let id = plan.planned_objects[0];
        let o = found.iter().find(|o| o.id == id).unwrap();
        assert_eq!(true_object(o, &by_patch), want, "nearest {at:?}");
        assert!(plan.grasps.iter().all(|g| g.object == id));
        // Its centroid lies within its true footprint's reach of where it stands.
        let c = o.centroid;
        assert!(((c.x - at[0]).powi(2) + (c.y - at[1]).powi(2)).sqrt() < 0.035);
    }
    // The largest by measured points.
    let largest = ObjectParams {
        selection: Selection::Largest,
        ..Default::default()
    };
    let plan = plan_with(&largest);
    let most = found.iter().map(|o| o.point_count).max().unwrap();
    let picked = found
        .iter()
        .find(|o| o.id == plan.planned_objects[0])
        .unwrap();
    assert_eq!(picked.point_count, most);
}

/// Two equal boxes one behind the other along both cameras' line of sight, 45 mm apart: each
/// camera sees the far box's side face just above the near box's top, in adjacent pixels, the
/// lower part of it hidden. They are still two objects, and no patch spans both.
#[test]
fn boxes_one_behind_the_other_stay_two_objects() {
    let at = |x: f64, y: f64| {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, 0.0),
            nalgebra::UnitQuaternion::from_axis_angle(&V3::z_axis(), 45f64.to_radians()),
        )
    };
    let cuboid = || {
        Scene::from_solid(
            &preshape_sim::Solid::cuboid(0.040, 0.060, 0.080),
            &nalgebra::Isometry3::identity(),
        )
    };
    // Along the (1, 1) diagonal, the cameras' azimuths 45° and 225°: 20 + 45 + 20 mm apart.
    let c = 0.085 / 2.0 / std::f64::consts::SQRT_2;
    let scene = Scene::clutter(
        "boxes in line",
        &[(cuboid(), at(-c, -c)), (cuboid(), at(c, c))],
    );
    let gaps = object_gaps_of(&scene, 2);
    assert!((gaps - 0.045).abs() < 1e-6, "{gaps}");
    let s = seen(scene, &two_cameras());
    let by_patch = patch_objects(&s);
    for (patch, objs) in &by_patch {
        let total: usize = objs.values().sum();
        let mut on: Vec<usize> = objs
            .iter()
            .filter(|(o, _)| **o != 0)
            .map(|(_, n)| *n)
            .collect();
        on.sort_unstable();
        let rest: usize = on.iter().rev().skip(1).sum();
        assert!(rest * 100 <= total, "patch {patch} spans objects: {objs:?}");
    }
    let found = objects::group(&s.measured, &s.patches, &ObjectParams::default());
    let mut truth: Vec<u32> = found.iter().map(|o| true_object(o, &by_patch)).collect();
    truth.sort_unstable();
    assert_eq!(truth, vec![1, 2], "{found:#?}");
}
