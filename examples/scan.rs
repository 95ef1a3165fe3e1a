//! Scans a scene from the two default striper views and prints what segmentation finds in each,
//! for inspecting segmentation by eye: `cargo run --release --example scan [cuboid|prism|mug|…]`.
use nalgebra::Isometry3;
use preshape_core::segmentation::{segment_view, SegmentationParams, ViewInput};
use preshape_sim::Scene;
use preshape_sim::Solid;
use preshape_sim::{default_views, scan, StriperConfig};
use std::collections::BTreeMap;
fn main() {
    let arg = std::env::args().nth(1).unwrap_or("cuboid".into());
    let noise: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.0);
    let scene = match arg.as_str() {
        "cylinder" => Scene::cylinder(0.035, 0.08, 128, nalgebra::Vector3::zeros()),
        "sphere" => Scene::sphere(0.04, 64, nalgebra::Vector3::zeros()),
        "prism" => Scene::from_solid(&Solid::triangular_prism(0.06, 0.05), &Isometry3::identity()),
        "poly" => Scene::from_solid(
            &Solid::six_plane_polyhedron(),
            &Isometry3::from_parts(
                nalgebra::Translation3::identity(),
                nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    (-20f64).to_radians(),
                ),
            ),
        ),
        "cuboid2" => Scene::from_solid(
            &Solid::cuboid(0.08, 0.05, 0.05),
            &Isometry3::from_parts(
                nalgebra::Translation3::identity(),
                nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    30f64.to_radians(),
                ),
            ),
        ),
        "cuboid" => Scene::from_solid(&Solid::cuboid(0.06, 0.04, 0.08), &Isometry3::identity()),
        m => {
            let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
            let raw = preshape_sim::load_obj(&dir.join(format!("{m}.obj"))).unwrap();
            Scene::from_mesh(m, &raw, &nalgebra::UnitQuaternion::identity(), 0.3)
        }
    };
    let cfg = StriperConfig {
        noise,
        ..Default::default()
    };
    for (v, pose) in default_views().iter().enumerate() {
        let s = scan(&scene, pose, v as u32, &cfg);
        let t = std::time::Instant::now();
        let seg = segment_view(
            &ViewInput {
                view: v as u32,
                width: s.width,
                height: s.height,
                points: &s.points,
                sensor_pose: s.sensor_pose,
            },
            1,
            &SegmentationParams::default(),
        )
        .unwrap();
        println!(
            "view {v}: {:?} noise {:.2e} seeds {} patches {}",
            t.elapsed(),
            seg.noise,
            seg.seeds,
            seg.patches.len()
        );
        for p in &seg.patches {
            let mut gt = BTreeMap::new();
            for (k, l) in seg.labels.iter().enumerate() {
                if *l == p.id {
                    *gt.entry(s.labels[k]).or_insert(0) += 1;
                }
            }
            let kind = match &p.surface {
                preshape_core::surface::Surface::Plane(_) => "plane".to_string(),
                preshape_core::surface::Surface::Quadric {
                    class,
                    radius,
                    convex,
                    ..
                } => format!("{class:?} r={radius:.4} convex={convex}"),
            };
            println!("  patch {} {kind} n=[{:.3} {:.3} {:.3}] pts {} area {:.5} rms {:.2e} support {} gt {:?}", p.id, p.normal.x, p.normal.y, p.normal.z, p.point_count, p.area, p.fit_rms, p.support, gt);
        }
        let mut gtc = BTreeMap::new();
        for l in &s.labels {
            *gtc.entry(*l).or_insert(0) += 1;
        }
        println!("  gt counts {gtc:?}");
        let truth: Vec<String> = gtc
            .keys()
            .filter_map(|l| scene.truth(*l).map(|t| format!("{l}: {t:?}")))
            .collect();
        println!("  truth {truth:?}");
    }
}
