//! The planner alone, from `preshape-core` and nothing else: the visible faces of a
//! 60 × 40 × 80 mm box on a table, given as planar patches (as a segmentation of yours would give
//! them), planned with the default hand; the best grasp's wrist, preshape and contacts printed.
//!
//! `cargo run -p preshape-core --release --example plan_box`

use preshape_core::geometry::{P3, V3};
use preshape_core::{plan, PlannerConfig, SurfacePatch};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (x, y, z) = (0.030, 0.020, 0.080);
    let face = |id, corners: [[f64; 3]; 4], outward: [f64; 3]| {
        SurfacePatch::planar(id, 0, corners.map(P3::from).to_vec(), V3::from(outward))
    };
    let h = 0.3;
    let patches = vec![
        // The table: the support, never a feature.
        face(
            1,
            [[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]],
            [0.0, 0.0, 1.0],
        )?
        .as_support(),
        face(
            2,
            [[-x, -y, z], [x, -y, z], [x, y, z], [-x, y, z]],
            [0.0, 0.0, 1.0],
        )?,
        face(
            3,
            [[-x, -y, 0.0], [x, -y, 0.0], [x, -y, z], [-x, -y, z]],
            [0.0, -1.0, 0.0],
        )?,
        face(
            4,
            [[x, y, 0.0], [-x, y, 0.0], [-x, y, z], [x, y, z]],
            [0.0, 1.0, 0.0],
        )?,
        face(
            5,
            [[x, -y, 0.0], [x, y, 0.0], [x, y, z], [x, -y, z]],
            [1.0, 0.0, 0.0],
        )?,
        face(
            6,
            [[-x, y, 0.0], [-x, -y, 0.0], [-x, -y, z], [-x, y, z]],
            [-1.0, 0.0, 0.0],
        )?,
    ];
    let cfg = PlannerConfig::default();
    let p = plan(&patches, &cfg.hand, &cfg.planner)?;
    println!("{} attempts, {} grasps", p.attempts.len(), p.grasps.len());
    let best = p.grasps.first().ok_or("no grasp")?;
    let t = best.wrist_pose.translation.vector;
    println!(
        "best {}: μ {:.3}, aperture {:.1} mm, wrist at ({:.3}, {:.3}, {:.3}) m",
        best.id,
        best.min_friction_coefficient,
        best.aperture * 1e3,
        t.x,
        t.y,
        t.z
    );
    for c in &best.contacts {
        println!(
            "  {:?} touches ({:.3}, {:.3}, {:.3}) m",
            c.digit, c.point.x, c.point.y, c.point.z
        );
    }
    Ok(())
}
