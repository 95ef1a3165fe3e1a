//! Segments one simulated 256 × 256 view 20 times, for profilers (`valgrind --tool=callgrind`).
//! `cargo run --release --example hot_seg [cuboid|cylinder]`.
use nalgebra::Isometry3;
use preshape::segmentation::{segment_view, SegmentationParams, ViewInput};
use preshape::sim::Scene;
use preshape::sim::Solid;
use preshape::sim::{default_views, scan, StriperConfig};
fn main() {
    let scene = match std::env::args().nth(1).as_deref() {
        Some("cylinder") => Scene::cylinder(0.035, 0.08, 128, nalgebra::Vector3::zeros()),
        _ => Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity()),
    };
    let s = scan(
        &scene,
        &default_views()[0],
        0,
        &StriperConfig {
            noise: 0.0003,
            ..Default::default()
        },
    );
    let inp = ViewInput {
        view: 0,
        width: s.width,
        height: s.height,
        points: &s.points,
        sensor_pose: s.sensor_pose,
    };
    let t = std::time::Instant::now();
    for _ in 0..20 {
        segment_view(&inp, 1, &SegmentationParams::default()).unwrap();
    }
    eprintln!("{:?} per view", t.elapsed() / 20);
}
