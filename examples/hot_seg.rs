//! Segments one simulated view 20 times, for profilers (`valgrind --tool=callgrind`): a 256 ×
//! 256 striper view, or with `camera` a 640 × 480 depth-camera view.
//! `cargo run --release --example hot_seg [cuboid|cylinder] [camera]`.
use nalgebra::Isometry3;
use preshape_core::segmentation::{segment_view, SegmentationParams};
use preshape_sim::Scene;
use preshape_sim::Solid;
use preshape_sim::{capture, default_camera_views, CameraConfig};
use preshape_sim::{default_views, scan, StriperConfig};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = match args.get(1).map(String::as_str) {
        Some("cylinder") => Scene::cylinder(0.035, 0.08, 128, nalgebra::Vector3::zeros()),
        _ => Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity()),
    };
    let s = if args.get(2).map(String::as_str) == Some("camera") {
        capture(
            &scene,
            &default_camera_views()[0],
            0,
            &CameraConfig::default(),
        )
    } else {
        let cfg = StriperConfig {
            noise: 0.0003,
            ..Default::default()
        };
        scan(&scene, &default_views()[0], 0, &cfg)
    };
    let inp = s.view_input();
    let t = std::time::Instant::now();
    for _ in 0..20 {
        segment_view(&inp, 1, &SegmentationParams::default()).unwrap();
    }
    eprintln!("{:?} per view", t.elapsed() / 20);
}
