//! Segmentation speed: one 256 × 256 striper view and a pair (target, issue 3: under 10 ms per
//! view on one core); one 640 × 480 depth-camera view (issue 13: under 20 ms on one core) and a
//! two-camera pair through the whole pipeline, segmentation to ranked grasps (under 40 ms); the
//! cluttered table's split into objects, and its pipeline planning all three objects.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use preshape_core::objects;
use preshape_core::segmentation::{segment_view, segment_views, SegmentationParams, ViewInput};
use preshape_core::{
    obstacle_points, obstacles_of, plan_among, plan_objects, Obstacles, PlannerConfig,
};
use preshape_sim::Scene;
use preshape_sim::Solid;
use preshape_sim::{capture, default_camera_views, CameraConfig};
use preshape_sim::{default_views, scan, RangeScan, StriperConfig};

fn bench(c: &mut Criterion) {
    // The node's allocator settings (src/bin/preshape/main.rs): a view's working memory stays
    // in the heap rather than being mapped and unmapped at every view.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters, before any thread of ours is started.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
    }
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
    // A depth camera's 640 × 480 views (1.5 mm σ at 0.5 m, 1 mm unit, 1% dropout).
    let cam = CameraConfig::default();
    let planner = PlannerConfig::default();
    for (name, scene) in [
        (
            "cuboid",
            Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity()),
        ),
        (
            "prism",
            Scene::from_solid(&Solid::triangular_prism(0.06, 0.05), &Isometry3::identity()),
        ),
    ] {
        let scans: Vec<_> = default_camera_views()
            .iter()
            .enumerate()
            .map(|(v, p)| capture(&scene, p, v as u32, &cam))
            .collect();
        let inputs: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
        c.bench_function(&format!("segment_view/camera_640x480/{name}"), |b| {
            b.iter(|| segment_view(black_box(&inputs[0]), 1, &params).unwrap())
        });
        // Grown on every pixel rather than on 2 × 2 blocks (segmentation.decimation: 1).
        let every_pixel = SegmentationParams {
            decimation: 1,
            ..params
        };
        c.bench_function(
            &format!("segment_view/camera_640x480_every_pixel/{name}"),
            |b| b.iter(|| segment_view(black_box(&inputs[0]), 1, &every_pixel).unwrap()),
        );
        c.bench_function(&format!("pipeline/camera_pair_640x480/{name}"), |b| {
            b.iter(|| {
                let segs = segment_views(black_box(&inputs), &params).unwrap();
                let obstacles = obstacles_of(&inputs, &segs);
                let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
                plan_among(&patches, Some(&obstacles), &planner.hand, &planner.planner).unwrap()
            })
        });
    }
    // The cluttered table: splitting the pair's points into objects, and the whole pipeline
    // planning all three.
    let scene = Scene::cluttered_table();
    let scans: Vec<_> = default_camera_views()
        .iter()
        .enumerate()
        .map(|(v, p)| capture(&scene, p, v as u32, &cam))
        .collect();
    let inputs: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
    let segs = segment_views(&inputs, &params).unwrap();
    let measured = obstacle_points(&inputs, &segs);
    let patches: Vec<_> = segs.iter().flat_map(|s| s.patches.clone()).collect();
    c.bench_function("objects/camera_pair_640x480/cluttered_table", |b| {
        b.iter(|| objects::group(black_box(&measured), &patches, &planner.objects))
    });
    c.bench_function("pipeline/camera_pair_640x480/cluttered_table", |b| {
        b.iter(|| {
            let segs = segment_views(black_box(&inputs), &params).unwrap();
            let measured = obstacle_points(&inputs, &segs);
            let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
            let found = objects::group(&measured, &patches, &planner.objects);
            let obstacles = Obstacles::new(measured);
            plan_objects(
                &patches,
                &found,
                Some(&obstacles),
                &planner.hand,
                &planner.planner,
                &planner.objects,
            )
            .unwrap()
        })
    });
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
