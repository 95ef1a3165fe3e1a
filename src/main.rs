//! `preshape`: the command-line shell around the planning library.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use preshape::objects::{table_patch, Solid};
use preshape::planner::Plan;
use preshape::PlannerConfig;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "preshape",
    version,
    about = "Dextrous-hand precision grasps from range data (Wren & Fisher)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Object {
    Cuboid,
    Prism,
    Polyhedron,
}

#[derive(Subcommand)]
enum Command {
    /// Plan grasps on an analytic object standing on the table (perfect segmentation) and print
    /// every candidate set, strategy and result.
    Plan {
        #[arg(long, value_enum, default_value = "cuboid")]
        object: Object,
        /// Planner configuration (YAML with `hand:` and `planner:`; default: built-in defaults,
        /// the same as config/planner.yaml).
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Plan { object, config } => {
            let cfg = match config {
                Some(p) => PlannerConfig::from_yaml(
                    &std::fs::read_to_string(&p)
                        .with_context(|| format!("reading {}", p.display()))?,
                )?,
                None => PlannerConfig::default(),
            };
            let solid = match object {
                Object::Cuboid => Solid::cuboid(0.060, 0.040, 0.080),
                Object::Prism => Solid::triangular_prism(0.060, 0.050),
                Object::Polyhedron => Solid::six_plane_polyhedron(),
            };
            let mut patches = solid.patches(1)?;
            patches.push(table_patch(100, 0.3));
            let plan = preshape::plan(&patches, &cfg.hand, &cfg.planner)?;
            print_plan(&solid.name, &plan);
        }
    }
    Ok(())
}

fn print_plan(name: &str, plan: &Plan) {
    println!(
        "{name}: {} two-feature and {} three-feature candidate sets",
        plan.counts.two_feature, plan.counts.three_feature
    );
    for (id, v) in &plan.features {
        println!("  patch {id:>3}: {v}");
    }
    println!("\n{:<26} {:<3} result", "candidate set", "");
    for a in &plan.attempts {
        match &a.result {
            Ok(id) => println!("{:<26} {:<3} ok ({id})", a.set.to_string(), a.strategy),
            Err(e) => println!("{:<26} {:<3} fails: {e}", a.set.to_string(), a.strategy),
        }
    }
    println!(
        "\n{:<14} {:>8} {:>8} {:>24} {:>10} {:>6} {:>7}  contacts",
        "grasp", "aperture", "abduct", "travel thumb/f1/f2 (mm)", "var (mm²)", "μ", "quality"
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
            "{:<14} {:>7.1}mm {:>7.1}° {:>24} {:>10.3} {:>6.3} {:>7.3}  {}",
            g.id,
            g.aperture * 1e3,
            g.abduction.to_degrees(),
            t.join("/"),
            g.distance_variance * 1e6,
            g.min_friction_coefficient,
            g.quality,
            kinds.join("/")
        );
    }
}
