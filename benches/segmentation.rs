//! Segmentation speed: one 256 × 256 view and a pair. Target (issue 3): under 10 ms per view on
//! one core.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use preshape::segmentation::{segment_view, segment_views, SegmentationParams, ViewInput};
use preshape::sim::Scene;
use preshape::sim::Solid;
use preshape::sim::{default_views, scan, RangeScan, StriperConfig};

fn bench(c: &mut Criterion) {
    let params = SegmentationParams::default();
    let cfg = StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    for (name, scene) in [
        (
            "cuboid",
            Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity()),
        ),
        (
            "cylinder",
            Scene::cylinder(0.035, 0.08, 128, nalgebra::Vector3::zeros()),
        ),
    ] {
        let scans: Vec<_> = default_views()
            .iter()
            .enumerate()
            .map(|(v, p)| scan(&scene, p, v as u32, &cfg))
            .collect();
        let inputs: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
        c.bench_function(&format!("segment_view/256x256/{name}"), |b| {
            b.iter(|| segment_view(black_box(&inputs[0]), 1, &params).unwrap())
        });
        c.bench_function(&format!("segment_views/pair/{name}"), |b| {
            b.iter(|| segment_views(black_box(&inputs), &params).unwrap())
        });
    }
    let scene = Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity());
    c.bench_function("striper/scan 256x256 cuboid", |b| {
        b.iter(|| scan(black_box(&scene), &default_views()[0], 0, &cfg))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
