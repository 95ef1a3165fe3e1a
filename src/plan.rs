//! `preshape plan`: the planner on a scene's exact faces or simulated range data, every
//! candidate set, strategy and result printed.

use crate::scene::SceneArgs;
use anyhow::Result;
use preshape_core::{Plan, PlannerConfig, SurfacePatch};
use std::time::Instant;

pub fn run(scene: &SceneArgs, simulate: bool, cfg: &PlannerConfig) -> Result<()> {
    let t = Instant::now();
    let (name, patches, plan) = scene.plan(simulate, cfg)?;
    print_plan(&name, &plan, &patches);
    println!("\nplanned in {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    Ok(())
}

/// Every feature verdict, attempt and grasp, as `plan` and `replay` print them.
pub fn print_plan(name: &str, plan: &Plan, patches: &[SurfacePatch]) {
    println!(
        "{name}: {} two-feature and {} three-feature candidate sets",
        plan.counts.two_feature, plan.counts.three_feature
    );
    print_objects_and_patches(plan, patches);
    print_attempts(plan);
    println!(
        "graspable (by P1 or P2): {} of {} two-feature sets, {} of {} three-feature sets",
        plan.graspable_sets(1),
        plan.counts.two_feature,
        plan.graspable_sets(2),
        plan.counts.three_feature
    );
    print_grasps(plan);
}

/// Each object, planned or not, and each patch's verdict.
fn print_objects_and_patches(plan: &Plan, patches: &[SurfacePatch]) {
    for o in &plan.objects {
        let planned = if plan.planned_objects.contains(&o.id) {
            "planned"
        } else {
            "not selected"
        };
        let (c, b) = (o.centroid, o.bounding_box.size);
        println!(
            "  object {}: {planned}, patches {:?}, {} points, centroid ({:.3}, {:.3}, {:.3}) m, box {:.0} × {:.0} × {:.0} mm",
            o.id, o.patches, o.point_count, c.x, c.y, c.z, b.x * 1e3, b.y * 1e3, b.z * 1e3
        );
    }
    for (id, v) in &plan.features {
        let inferred = patches.iter().any(|p| p.id == *id && p.inferred);
        let seen = if inferred {
            " (inferred: a side no view saw)"
        } else {
            ""
        };
        println!("  patch {id:>3}: {v}{seen}");
    }
}

/// Every candidate set × strategy with its result or the reason it failed.
fn print_attempts(plan: &Plan) {
    println!("\n{:<26} {:<3} result", "candidate set", "");
    for a in &plan.attempts {
        // Side attempts say where they come from.
        let from = if a.approach.z < -1.0 + 1e-9 {
            String::new()
        } else {
            format!(
                " [approach ({:.2}, {:.2}, {:.2})]",
                a.approach.x, a.approach.y, a.approach.z
            )
        };
        match &a.result {
            Ok(id) => println!(
                "{:<26} {:<3} ok ({id}){from}",
                a.set.to_string(),
                a.strategy
            ),
            Err(e) => println!(
                "{:<26} {:<3} fails: {e}{from}",
                a.set.to_string(),
                a.strategy
            ),
        }
    }
}

/// The ranked grasps, a row each.
fn print_grasps(plan: &Plan) {
    println!(
        "\n{:<14} {:>6} {:>8} {:>8} {:>24} {:>10} {:>6} {:>6} {:>7}  contacts",
        "grasp",
        "object",
        "aperture",
        "abduct",
        "travel thumb/f1/f2 (mm)",
        "var (mm²)",
        "μ",
        "ε",
        "quality"
    );
    for g in &plan.grasps {
        let t: Vec<String> = g
            .contacts
            .iter()
            .map(|c| format!("{:.1}", c.travel * 1e3))
            .collect();
        let kinds: Vec<String> = g
            .contacts
            .iter()
            .map(|c| format!("{:?}", c.kind).to_lowercase())
            .collect();
        println!(
            "{:<14} {:>6} {:>7.1}mm {:>7.1}° {:>24} {:>10.3} {:>6.3} {:>6} {:>7.3}  {}",
            g.id,
            g.object,
            g.aperture * 1e3,
            g.abduction.to_degrees(),
            t.join("/"),
            g.distance_variance * 1e6,
            g.min_friction_coefficient,
            g.epsilon.map_or("-".to_string(), |e| format!("{e:.3}")),
            g.quality,
            kinds.join("/")
        );
    }
}
