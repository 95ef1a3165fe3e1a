//! The library in a page: two range views of an object (here from the striper simulator; in a
//! program of yours, any organized or unorganized cloud with its sensor pose) → segmentation
//! into surface patches → the planner → the best grasp's wrist pose, preshape and contacts.
//!
//! `cargo run --release --example plan_from_cloud`

use nalgebra::Isometry3;
use preshape_core::{plan, segment_views, PlannerConfig, SegmentationParams, ViewInput};
use preshape_sim::{default_views, scan_views, Scene, Solid, StriperConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Range data: points [x, y, z] in each sensor's frame (metres, NaN for no return), row by
    // row for an organized cloud, and the sensor frame's pose in the planning frame (z up).
    let object = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let striper = StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    let scans = scan_views(&object, &default_views(), &striper);
    let views: Vec<ViewInput> = scans
        .iter()
        .map(|s| ViewInput {
            view: s.view,
            width: s.width,
            height: s.height,
            points: &s.points,
            sensor_pose: s.sensor_pose,
        })
        .collect();

    // Segmentation: planar and quadric patches, in the planning frame, ids across both views.
    let patches: Vec<_> = segment_views(&views, &SegmentationParams::default())?
        .into_iter()
        .flat_map(|s| s.patches)
        .collect();
    println!("{} patches", patches.len());

    // Planning: every candidate set with both strategies; grasps best first.
    let cfg = PlannerConfig::default();
    let p = plan(&patches, &cfg.hand, &cfg.planner)?;
    for a in p.attempts.iter().filter(|a| a.result.is_err()) {
        println!(
            "{} {}: {}",
            a.set,
            a.strategy,
            a.result.as_ref().unwrap_err()
        );
    }
    let Some(best) = p.grasps.first() else {
        println!("no grasp");
        return Ok(());
    };
    let t = best.wrist_pose.translation.vector;
    println!(
        "best: {} (μ = {:.3}, quality {:.3}); wrist at ({:.4}, {:.4}, {:.4}) m, aperture {:.1} mm",
        best.id,
        best.min_friction_coefficient,
        best.quality,
        t.x,
        t.y,
        t.z,
        best.aperture * 1e3
    );
    for c in &best.contacts {
        let q = c.point;
        println!(
            "  {:?}: contact ({:.4}, {:.4}, {:.4}) m after {:.1} mm of travel",
            c.digit,
            q.x,
            q.y,
            q.z,
            c.travel * 1e3
        );
    }
    Ok(())
}
