use preshape::objects::{table_patch, Solid};
use preshape::{plan, HandModel, PlannerParams};
fn main() {
    let which = std::env::args().nth(1).unwrap_or("cuboid".into());
    let solid = match which.as_str() {
        "prism" => Solid::triangular_prism(0.06, 0.05),
        "poly" => Solid::six_plane_polyhedron(),
        _ => Solid::cuboid(0.06, 0.04, 0.08),
    };
    let mut patches = solid.patches(1).unwrap();
    patches.push(table_patch(100, 0.3));
    let plan = plan(&patches, &HandModel::default(), &PlannerParams::default()).unwrap();
    for (id, v) in &plan.features { println!("patch {id}: {v}"); }
    println!("{:?}", plan.counts);
    for a in &plan.attempts { println!("{} {}: {:?}", a.set, a.strategy, a.result.as_ref().map_err(|e| e.to_string())); }
    for g in &plan.grasps {
        println!("{} ap {:.4} ab {:.2}° θ0 {:.4} var {:.2e} mu {:.4} q {:.3} shift {}", g.id, g.aperture, g.abduction.to_degrees(), g.preshape.theta0, g.distance_variance, g.min_friction_coefficient, g.quality, g.height_shift);
        println!("  wrist {:?}", g.wrist_pose.translation.vector.as_slice());
        for c in &g.contacts { println!("  {} patch {} pt [{:.4} {:.4} {:.4}] {:?} ζ {:.1}° travel {:.4} dq {:.4}", c.digit, c.patch, c.point.x, c.point.y, c.point.z, c.kind, c.distal_angle.to_degrees(), c.travel, c.closure_angle()); }
    }
}
#[allow(dead_code)]
fn widths() {}
