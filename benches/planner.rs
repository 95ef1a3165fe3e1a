//! Planner speed: one candidate set at 1 mm sampling, and every set on the six-plane polyhedron;
//! then with the validity checks on range data (whole-hand collisions, contacts backed by data):
//! the whole planning stage of each shipped bag's first pair, the obstacle index included.
//! Targets: 0.1 ms per candidate set on exact faces; with collision checks 0.3 ms per set on the
//! cuboid and 5 ms for a pair's planning.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use preshape_core::geometry::{Plane, P2, V2};
use preshape_core::planning::candidates::CandidateSet;
use preshape_core::planning::planner::{plan, plan_set, plan_set_among};
use preshape_core::planning::quality::{min_friction, PlanarContact};
use preshape_core::surface::SurfacePatch;
use preshape_core::{HandModel, PlannerParams, Strategy};
use preshape_ros::wire::msgs::decode;
use preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2;
use preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage;
use preshape_ros::wire::pointcloud::CloudPoints;
use preshape_sim::{table_patch, Solid};
use std::collections::HashMap;

fn scene(s: &Solid) -> Vec<SurfacePatch> {
    let mut p = s.patches(1).unwrap();
    p.push(table_patch(100, 0.3));
    p
}

fn bench(c: &mut Criterion) {
    let hand = HandModel::default();
    let params = PlannerParams::default();
    let checked = preshape_core::Checked::new(&hand, &params).unwrap();
    let cuboid = scene(&Solid::cuboid(0.060, 0.040, 0.080));
    let by_id: HashMap<u32, &SurfacePatch> = cuboid.iter().map(|p| (p.id, p)).collect();
    let support: Option<Plane> = cuboid.last().unwrap().plane();
    let set = CandidateSet {
        thumb: 5,
        fingers: vec![3],
    };
    for s in Strategy::ALL {
        c.bench_function(&format!("plan_set/cuboid_60x40x80/{s}"), |b| {
            b.iter(|| plan_set(black_box(&set), s, &by_id, support.as_ref(), checked).unwrap())
        });
    }
    let prism = scene(&Solid::triangular_prism(0.06, 0.05));
    let by_id: HashMap<u32, &SurfacePatch> = prism.iter().map(|p| (p.id, p)).collect();
    let set3 = CandidateSet {
        thumb: 4,
        fingers: vec![2, 3],
    };
    c.bench_function("plan_set/prism_3_feature/P1", |b| {
        b.iter(|| {
            plan_set(
                black_box(&set3),
                Strategy::P1,
                &by_id,
                support.as_ref(),
                checked,
            )
            .unwrap()
        })
    });
    // Aperture planes (issue 16): the tall box's exact faces planned top-down only, and from
    // the four side approaches besides (each in its level frame).
    let tall = scene(&Solid::cuboid(0.040, 0.040, 0.200));
    for sides in [0, 4] {
        let with = PlannerParams {
            side_approaches: sides,
            ..params
        };
        let sets = plan(&tall, &hand, &with).unwrap().counts;
        c.bench_function(
            &format!(
                "aperture/tall_box_40x40x200/{} planes ({} top-down sets x 2 strategies)",
                sides + 1,
                sets.two_feature + sets.three_feature
            ),
            |b| b.iter(|| plan(black_box(&tall), &hand, &with).unwrap()),
        );
    }
    let poly = scene(&Solid::six_plane_polyhedron());
    c.bench_function("plan/six_plane_polyhedron (12 sets x 2 strategies)", |b| {
        b.iter(|| plan(black_box(&poly), &hand, &params).unwrap())
    });
    // The paper's abduction only: what the search over abductions costs where sets fail.
    let paper_abduction = PlannerParams {
        accessible_abduction: false,
        ..params
    };
    c.bench_function(
        "plan/six_plane_polyhedron (12 sets x 2 strategies), paper's abduction",
        |b| b.iter(|| plan(black_box(&poly), &hand, &paper_abduction).unwrap()),
    );
    // Range data: the first pair of each shipped bag (both striper views, 0.3 mm noise),
    // segmented once; what is timed is the job's planning stage, the obstacle index included.
    let cfg = preshape_core::PlannerConfig::default();
    let checked = preshape_core::Checked::new(&cfg.hand, &cfg.planner).unwrap();
    for name in ["polyhedron", "cuboid", "prism", "cylinder"] {
        let bag = preshape_ros::bag::read(std::path::Path::new(&format!(
            "{}/bags/{name}.mcap",
            env!("CARGO_MANIFEST_DIR")
        )))
        .unwrap();
        let mut tf = preshape_ros::session::TfBuffer::default();
        for m in bag.iter().filter(|m| m.topic == "/tf_static") {
            tf.add(&decode::<TFMessage>(&m.data).unwrap(), m.log_time, true);
        }
        let clouds: Vec<(CloudPoints, nalgebra::Isometry3<f64>)> =
            ["/striper/view_a/points", "/striper/view_b/points"]
                .iter()
                .map(|t| {
                    let m = bag.iter().find(|m| m.topic == *t).unwrap();
                    let c: PointCloud2 = decode(&m.data).unwrap();
                    let pose = tf.lookup(&c.header.frame_id, "world").unwrap();
                    (
                        preshape_ros::wire::pointcloud::read(&c, u64::MAX).unwrap(),
                        pose,
                    )
                })
                .collect();
        let views: Vec<preshape_core::ViewInput> = clouds
            .iter()
            .enumerate()
            .map(|(v, (c, pose))| preshape_core::ViewInput {
                view: v as u32,
                width: c.width,
                height: c.height,
                points: &c.points,
                sensor_pose: *pose,
            })
            .collect();
        let segs =
            preshape_core::segment_views(&views, &preshape_core::SegmentationParams::default())
                .unwrap();
        let patches: Vec<SurfacePatch> = segs.iter().flat_map(|s| s.patches.clone()).collect();
        let obstacles = preshape_core::obstacles_of(&views, &segs);
        let plan =
            preshape_core::plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
        let sets = plan.attempts.len() / 2;
        let label = format!(
            "validity/bags/{name}.mcap pair 1 ({} points, {sets} sets x 2 strategies)",
            obstacles.len()
        );
        c.bench_function(&format!("{label}: planning stage"), |b| {
            b.iter(|| {
                let o = preshape_core::obstacles_of(black_box(&views), &segs);
                preshape_core::plan_among(&patches, Some(&o), &cfg.hand, &cfg.planner).unwrap()
            })
        });
        // The same stage planned top-down only (the aperture planes before issue 28's
        // defaults), in the same run: the side approaches' and axis tilts' cost.
        let mut top_down = cfg.planner;
        (top_down.side_approaches, top_down.axis_tilts) = (0, 0);
        c.bench_function(&format!("{label}: planning stage, top-down only"), |b| {
            b.iter(|| {
                let o = preshape_core::obstacles_of(black_box(&views), &segs);
                preshape_core::plan_among(&patches, Some(&o), &cfg.hand, &top_down).unwrap()
            })
        });
        if name == "polyhedron" {
            let mut paper = cfg.planner;
            paper.accessible_abduction = false;
            c.bench_function(
                &format!("{label}: planning stage, paper's abduction"),
                |b| {
                    b.iter(|| {
                        let o = preshape_core::obstacles_of(black_box(&views), &segs);
                        preshape_core::plan_among(&patches, Some(&o), &cfg.hand, &paper).unwrap()
                    })
                },
            );
        }
        c.bench_function(&format!("{label}: obstacle index"), |b| {
            b.iter(|| preshape_core::obstacles_of(black_box(&views), &segs))
        });
        c.bench_function(&format!("{label}: plan_among"), |b| {
            b.iter(|| {
                preshape_core::plan_among(
                    black_box(&patches),
                    Some(&obstacles),
                    &cfg.hand,
                    &cfg.planner,
                )
                .unwrap()
            })
        });
        c.bench_function(&format!("{label}: plan, no collision checks"), |b| {
            b.iter(|| preshape_core::plan(black_box(&patches), &cfg.hand, &cfg.planner).unwrap())
        });
        if name == "cuboid" {
            // One candidate set and strategy with every check: the cuboid's first.
            let by_id: HashMap<u32, &SurfacePatch> = patches.iter().map(|p| (p.id, p)).collect();
            let support = patches.iter().find(|p| p.support).and_then(|p| p.plane());
            let first = &plan.attempts[0];
            c.bench_function(
                &format!(
                    "validity/bags/cuboid.mcap pair 1: one set ({}), P1, every check",
                    first.set
                ),
                |b| {
                    b.iter(|| {
                        plan_set_among(
                            black_box(&first.set),
                            Strategy::P1,
                            &by_id,
                            support.as_ref(),
                            Some(&obstacles),
                            checked,
                        )
                        .unwrap()
                    })
                },
            );
        }
    }
    curved(c, &cfg);
    pieces(c, &cfg);
    let contacts = [
        PlanarContact {
            point: P2::new(-0.03, 0.0),
            push: V2::new(1.0, 0.0),
        },
        PlanarContact {
            point: P2::new(0.03, 0.012),
            push: V2::new(-1.0, 0.1).normalize(),
        },
        PlanarContact {
            point: P2::new(0.03, -0.012),
            push: V2::new(-1.0, -0.2).normalize(),
        },
    ];
    c.bench_function("quality/min_friction (3 contacts)", |b| {
        b.iter(|| min_friction(black_box(&contacts)))
    });
}

/// One curved candidate set, both strategies, every check: a vertical cylinder (r 30 mm) scanned
/// by both simulated striper views (0.3 mm noise), the thumb on one view's half, the fingers on
/// the other's. Target: 0.3 ms for both strategies.
fn curved(c: &mut Criterion, cfg: &preshape_core::PlannerConfig) {
    let checked = preshape_core::Checked::new(&cfg.hand, &cfg.planner).unwrap();
    let scans = striper_scans(&preshape_sim::Scene::cylinder(
        0.030,
        0.080,
        128,
        nalgebra::Vector3::zeros(),
    ));
    let views: Vec<preshape_core::ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let (segs, patches) = segmented(&views);
    let obstacles = preshape_core::obstacles_of(&views, &segs);
    let plan =
        preshape_core::plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
    let set = plan.attempts[0].set.clone();
    let by_id: HashMap<u32, &SurfacePatch> = patches.iter().map(|p| (p.id, p)).collect();
    let support = patches.iter().find(|p| p.support).and_then(|p| p.plane());
    // plan_set is plan_set_among without obstacles.
    for (what, obs) in [
        ("no collision checks", None),
        ("every check", Some(&obstacles)),
    ] {
        c.bench_function(
            &format!("curved/cylinder r30: one set ({set}), P1 + P2, {what}"),
            |b| {
                b.iter(|| {
                    Strategy::ALL.map(|s| {
                        plan_set_among(black_box(&set), s, &by_id, support.as_ref(), obs, checked)
                            .unwrap()
                    })
                })
            },
        );
    }
}

/// `scene` scanned by both simulated striper views at 0.3 mm noise.
fn striper_scans(scene: &preshape_sim::Scene) -> Vec<preshape_sim::RangeScan> {
    let striper = preshape_sim::StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    preshape_sim::scan_views(scene, &preshape_sim::default_views(), &striper)
}

/// The views segmented with the defaults, and all their patches.
fn segmented(
    views: &[preshape_core::ViewInput],
) -> (
    Vec<preshape_core::segmentation::ViewSegmentation>,
    Vec<SurfacePatch>,
) {
    let segs =
        preshape_core::segment_views(views, &preshape_core::SegmentationParams::default()).unwrap();
    let patches = segs.iter().flat_map(|s| s.patches.clone()).collect();
    (segs, patches)
}

/// A small sphere (r 20 mm) scanned by the striper: its patches give no grasp, so the
/// object is planned again on pieces of its measured surface. Segmentation is outside the
/// timing; finding objects, the pieces and planning on them are inside.
fn pieces(c: &mut Criterion, cfg: &preshape_core::PlannerConfig) {
    let scans = striper_scans(&preshape_sim::Scene::sphere(
        0.020,
        64,
        nalgebra::Vector3::zeros(),
    ));
    let views: Vec<preshape_core::ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let (segs, patches) = segmented(&views);
    let measured = preshape_core::obstacle_points(&views, &segs);
    let mut first = patches.clone();
    let sight = preshape_core::sight_of(&views, &segs);
    let plan = preshape_core::plan_measured(&mut first, &measured, &sight, cfg).unwrap();
    let pieces = first.iter().filter(|p| p.piece).count();
    assert!(pieces > 0 && !plan.grasps.is_empty());
    let mut paper = *cfg;
    paper.objects.piece_radius = 0.0;
    for (what, cfg) in [("defaults", cfg), ("no pieces", &paper)] {
        c.bench_function(
            &format!(
                "pieces/sphere r20 ({pieces} pieces, {} grasps): plan_measured, {what}",
                plan.grasps.len()
            ),
            |b| {
                b.iter(|| {
                    let mut p = patches.clone();
                    preshape_core::plan_measured(&mut p, black_box(&measured), &sight, cfg).unwrap()
                })
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
