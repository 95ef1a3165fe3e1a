//! Which spatial index holds the obstacles (planning/collision.rs): build time on both striper
//! views of the cuboid, and the queries the collision checks make (is any point within a link's
//! radius of its axis; how many points lie in a fingertip's footprint), for rstar's R*-tree (in
//! f64 and f32, default and 32-entry nodes) and kiddo's immutable k-d tree. A k-d tree answers balls, not boxes, so a capsule
//! query there is the ball around the capsule, filtered.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Isometry3, Point3, Vector3};
use preshape_core::geometry::segment_distance;
use rand::{Rng, SeedableRng};
use rstar::{primitives::GeomWithData, RStarInsertionStrategy, RTree, RTreeParams, AABB};

/// Wider nodes than rstar's default (6): a shallower tree, built in fewer partitioning passes.
struct Wide<const N: usize>;
impl<const N: usize> RTreeParams for Wide<N> {
    const MIN_SIZE: usize = N / 3;
    const MAX_SIZE: usize = N;
    const REINSERTION_COUNT: usize = N / 3;
    type DefaultInsertionStrategy = RStarInsertionStrategy;
}

type P3 = Point3<f64>;

fn points() -> Vec<(P3, u32)> {
    let solid = preshape_sim::Solid::cuboid(0.060, 0.040, 0.080);
    let scene = preshape_sim::Scene::from_solid(&solid, &Isometry3::identity());
    let striper = preshape_sim::StriperConfig {
        noise: 0.0003,
        seed: 3,
        ..Default::default()
    };
    let poses = [225.0f64, 45.0].map(|a| preshape_sim::view_from(a.to_radians()));
    let scans = preshape_sim::scan_views(&scene, &poses, &striper);
    let views: Vec<_> = scans.iter().map(|s| s.view_input()).collect();
    let segs = preshape_core::segment_views(&views, &preshape_core::SegmentationParams::default())
        .unwrap();
    preshape_core::obstacle_points(&views, &segs)
}

/// Capsules (radius 8 mm, 20–50 mm long) starting at measured points, pointing anywhere: the
/// links near the object that the checks ask about.
fn capsules(pts: &[(P3, u32)]) -> Vec<(P3, P3)> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    (0..500)
        .map(|_| {
            let (p, _) = pts[rng.random_range(0..pts.len())];
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let a = p + d * 0.012;
            (a, a + d * rng.random_range(0.02..0.05))
        })
        .collect()
}

const R: f64 = 0.008;

/// Whether a point of an f64 R*-tree (any node size) lies within R of the segment a–b.
fn hit_f64<P: RTreeParams>(t: &RTree<GeomWithData<[f64; 3], u32>, P>, a: &P3, b: &P3) -> bool {
    let pad = Vector3::repeat(R);
    let (lo, hi) = (a.inf(b) - pad, a.sup(b) + pad);
    t.locate_in_envelope(AABB::from_corners(lo.into(), hi.into()))
        .any(|q| segment_distance(&P3::from(*q.geom()), a, b) < R)
}
const FOOTPRINT: f64 = 0.004;

fn bench(c: &mut Criterion) {
    let pts = points();
    let caps = capsules(&pts);
    let mut g = c.benchmark_group(format!("obstacle_index ({} points)", pts.len()));
    let geo64: Vec<GeomWithData<[f64; 3], u32>> = pts
        .iter()
        .map(|(p, l)| GeomWithData::new([p.x, p.y, p.z], *l))
        .collect();
    let geo32: Vec<GeomWithData<[f32; 3], u32>> = pts
        .iter()
        .map(|(p, l)| GeomWithData::new([p.x as f32, p.y as f32, p.z as f32], *l))
        .collect();
    let raw64: Vec<[f64; 3]> = pts.iter().map(|(p, _)| [p.x, p.y, p.z]).collect();
    let raw32: Vec<[f32; 3]> = pts
        .iter()
        .map(|(p, _)| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    g.bench_function("build/rstar f64", |b| {
        b.iter(|| RTree::bulk_load(black_box(geo64.clone())))
    });
    g.bench_function("build/rstar f32", |b| {
        b.iter(|| RTree::bulk_load(black_box(geo32.clone())))
    });
    g.bench_function("build/rstar f64 nodes 32", |b| {
        b.iter(|| RTree::<_, Wide<32>>::bulk_load_with_params(black_box(geo64.clone())))
    });
    g.bench_function("build/rstar f32 nodes 32", |b| {
        b.iter(|| RTree::<_, Wide<32>>::bulk_load_with_params(black_box(geo32.clone())))
    });
    g.bench_function("build/kiddo f64", |b| {
        b.iter(|| ImmutableKdTree::<f64, 3>::new_from_slice(black_box(&raw64)).unwrap())
    });
    g.bench_function("build/kiddo f32", |b| {
        b.iter(|| ImmutableKdTree::<f32, 3>::new_from_slice(black_box(&raw32)).unwrap())
    });
    let rt = RTree::bulk_load(geo64.clone());
    let rt32 = RTree::<_, Wide<32>>::bulk_load_with_params(geo64.clone());
    // What planning/collision.rs uses.
    let chosen = RTree::<_, Wide<32>>::bulk_load_with_params(geo32.clone());
    let f = |p: P3, d: f64| [(p.x + d) as f32, (p.y + d) as f32, (p.z + d) as f32];
    let kd = ImmutableKdTree::<f64, 3>::new_from_slice(&raw64).unwrap();
    // The same answers from both, or the comparison means nothing.
    let hit_rstar = |a: &P3, b: &P3| hit_f64(&rt, a, b);
    let hit_chosen = |a: &P3, b: &P3| {
        let pad = Vector3::repeat(R);
        let (lo, hi) = (a.inf(b) - pad, a.sup(b) + pad);
        chosen
            .locate_in_envelope(AABB::from_corners(f(lo, -1e-6), f(hi, 1e-6)))
            .any(|q| {
                let [x, y, z] = q.geom().map(|v| v as f64);
                segment_distance(&P3::new(x, y, z), a, b) < R
            })
    };
    let hit_wide32 = |a: &P3, b: &P3| hit_f64(&rt32, a, b);
    let hit_kiddo = |a: &P3, b: &P3| {
        let m = nalgebra::center(a, b);
        let rr = 0.5 * (b - a).norm() + R;
        kd.query(&[m.x, m.y, m.z])
            .within::<SquaredEuclidean<f64>>(rr * rr)
            .unsorted()
            .execute()
            .into_iter()
            .any(|n| segment_distance(&P3::from(raw64[n.item as usize]), a, b) < R)
    };
    let hits = caps.iter().filter(|(a, b)| hit_rstar(a, b)).count();
    assert_eq!(hits, caps.iter().filter(|(a, b)| hit_kiddo(a, b)).count());
    g.bench_function(format!("capsules ({hits}/500 hit)/rstar f64"), |b| {
        b.iter(|| caps.iter().filter(|(a, b)| hit_rstar(a, b)).count())
    });
    assert_eq!(hits, caps.iter().filter(|(a, b)| hit_chosen(a, b)).count());
    g.bench_function(
        format!("capsules ({hits}/500 hit)/rstar f32 nodes 32"),
        |b| b.iter(|| caps.iter().filter(|(a, b)| hit_chosen(a, b)).count()),
    );
    g.bench_function(
        format!("capsules ({hits}/500 hit)/rstar f64 nodes 32"),
        |b| b.iter(|| caps.iter().filter(|(a, b)| hit_wide32(a, b)).count()),
    );
    g.bench_function(format!("capsules ({hits}/500 hit)/kiddo f64"), |b| {
        b.iter(|| caps.iter().filter(|(a, b)| hit_kiddo(a, b)).count())
    });
    // Footprints around measured points, as contacts are.
    let centres: Vec<P3> = pts
        .iter()
        .step_by(pts.len() / 500)
        .map(|(p, _)| *p)
        .collect();
    let count_rstar = |p: &P3| {
        rt.locate_within_distance([p.x, p.y, p.z], FOOTPRINT * FOOTPRINT)
            .count()
    };
    let count_kiddo = |p: &P3| {
        kd.query(&[p.x, p.y, p.z])
            .within::<SquaredEuclidean<f64>>(FOOTPRINT * FOOTPRINT)
            .unsorted()
            .execute()
            .len()
    };
    g.bench_function("footprints/rstar f64", |b| {
        b.iter(|| centres.iter().map(count_rstar).sum::<usize>())
    });
    let count_chosen = |p: &P3| {
        let pad = Vector3::repeat(FOOTPRINT);
        chosen
            .locate_in_envelope(AABB::from_corners(f(p - pad, -1e-6), f(p + pad, 1e-6)))
            .filter(|q| {
                let [x, y, z] = q.geom().map(|v| v as f64);
                (P3::new(x, y, z) - p).norm_squared() <= FOOTPRINT * FOOTPRINT
            })
            .count()
    };
    g.bench_function("footprints/rstar f32 nodes 32", |b| {
        b.iter(|| centres.iter().map(count_chosen).sum::<usize>())
    });
    g.bench_function("footprints/kiddo f64", |b| {
        b.iter(|| centres.iter().map(count_kiddo).sum::<usize>())
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
