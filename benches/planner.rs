//! Planner speed: one candidate set at 1 mm sampling, and every set on the six-plane polyhedron.
//! Target (issue 2): under 0.1 ms per candidate set on one core.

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
