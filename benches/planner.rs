//! Planner speed: one candidate set at 1 mm sampling, and every set on the six-plane polyhedron;
//! then with the validity checks on range data (whole-hand collisions, contacts backed by data):
//! the whole planning stage of a pair of simulated views, the obstacle index included.
//! Targets: 0.1 ms per candidate set on exact faces; with collision checks 0.3 ms per set on the
//! cuboid and 5 ms for a pair's planning.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use preshape::details::candidates::CandidateSet;
use preshape::details::planner::{plan, plan_set};
use preshape::details::quality::{min_friction, PlanarContact};
use preshape::geometry::{Plane, P2, V2};
use preshape::sim::{table_patch, Solid};
use preshape::surface::SurfacePatch;
use preshape::{HandModel, PlannerParams, Strategy};
use std::collections::HashMap;

fn scene(s: &Solid) -> Vec<SurfacePatch> {
    let mut p = s.patches(1).unwrap();
    p.push(table_patch(100, 0.3));
    p
}

fn bench(c: &mut Criterion) {
    let hand = HandModel::default();
    let params = PlannerParams::default();
    let cuboid = scene(&Solid::cuboid(0.060, 0.040, 0.080));
    let by_id: HashMap<u32, &SurfacePatch> = cuboid.iter().map(|p| (p.id, p)).collect();
    let support: Option<Plane> = cuboid.last().unwrap().plane();
    let set = CandidateSet {
        thumb: 5,
        fingers: vec![3],
    };
    for s in Strategy::ALL {
        c.bench_function(&format!("plan_set/cuboid_60x40x80/{s}"), |b| {
            b.iter(|| {
                plan_set(black_box(&set), s, &by_id, support.as_ref(), &hand, &params).unwrap()
            })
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
                &hand,
                &params,
            )
            .unwrap()
        })
    });
    let poly = scene(&Solid::six_plane_polyhedron());
    c.bench_function("plan/six_plane_polyhedron (12 sets x 2 strategies)", |b| {
        b.iter(|| plan(black_box(&poly), &hand, &params).unwrap())
    });
    // Range data: both striper views of the cuboid and the polyhedron, 0.3 mm noise.
    let cfg = preshape::PlannerConfig::default();
    for (name, solid, azimuths) in [
        (
            "cuboid",
            Solid::cuboid(0.060, 0.040, 0.080),
            [225.0f64, 45.0],
        ),
        ("polyhedron", Solid::six_plane_polyhedron(), [90.0, 270.0]),
    ] {
        let scene = preshape::sim::Scene::from_solid(&solid, &nalgebra::Isometry3::identity());
        let striper = preshape::sim::StriperConfig {
            noise: 0.0003,
            seed: 3,
            ..Default::default()
        };
        let poses = azimuths.map(|a| preshape::sim::view_from(a.to_radians()));
        let scans = preshape::sim::scan_views(&scene, &poses, &striper);
        let views: Vec<_> = scans.iter().map(|s| s.view_input()).collect();
        let segs =
            preshape::segment_views(&views, &preshape::SegmentationParams::default()).unwrap();
        let patches: Vec<SurfacePatch> = segs.iter().flat_map(|s| s.patches.clone()).collect();
        c.bench_function(
            &format!("validity/{name}: obstacle index of both views"),
            |b| b.iter(|| preshape::obstacles_of(black_box(&views), &segs)),
        );
        let obstacles = preshape::obstacles_of(&views, &segs);
        let plan =
            preshape::plan_among(&patches, Some(&obstacles), &cfg.hand, &cfg.planner).unwrap();
        let sets = plan.attempts.len() / 2;
        c.bench_function(
            &format!("validity/{name}: plan_among, {sets} sets x 2 strategies"),
            |b| {
                b.iter(|| {
                    preshape::plan_among(
                        black_box(&patches),
                        Some(&obstacles),
                        &cfg.hand,
                        &cfg.planner,
                    )
                    .unwrap()
                })
            },
        );
        c.bench_function(
            &format!("validity/{name}: the same, no collision checks"),
            |b| b.iter(|| preshape::plan(black_box(&patches), &cfg.hand, &cfg.planner).unwrap()),
        );
    }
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

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
