//! `preshape plot`: a planned grasp drawn as the paper's figures draw it, from a scene or from a
//! pair of a recorded bag.

use crate::scene::SceneArgs;
use crate::StrategyArg;
use anyhow::{bail, Context, Result};
use clap::Args;
use preshape_core::{Plan, PlannedGrasp, PlannerConfig, Strategy, SurfacePatch};
use preshape_ros::bag::{BagReader, BagWriter};
use preshape_ros::session::ReplayOptions;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct PlotCmd {
    #[command(flatten)]
    scene: SceneArgs,
    /// Plan on simulated range data of the scene (as `plan --simulate`).
    #[arg(long)]
    simulate: bool,
    /// Plan on a pair of views from a recorded bag instead of a scene.
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Which pair of the bag (1 = the first).
    #[arg(long, default_value_t = 1)]
    pair: usize,
    /// The grasp's id (e.g. P1-t6-f4+5); default: the best grasp.
    #[arg(long)]
    grasp: Option<String>,
    /// The best grasp of this strategy.
    #[arg(long, value_enum)]
    strategy: Option<StrategyArg>,
    /// Close the grasp's preshape along this strategy's trajectories instead, from the same
    /// wrist pose (the paper's Figure 4(d): `--strategy p1 --reclose p2`).
    #[arg(long, value_enum)]
    reclose: Option<StrategyArg>,
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value = "grasp.svg")]
    out: PathBuf,
    /// Image width, pixels (300 to 8192).
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(300..=8192))]
    width: u32,
}

impl PlotCmd {
    pub fn run(self) -> Result<()> {
        let cfg = crate::load_config(self.config.clone())?;
        draw(&self, &cfg)
    }
}

fn draw(a: &PlotCmd, cfg: &PlannerConfig) -> Result<()> {
    let (scene, simulate) = (&a.scene, a.simulate);
    let (name, plan, patches) = match &a.bag {
        Some(bag) => {
            let (plan, patches) = bag_pair(bag, a.pair, cfg)?;
            (format!("{} pair {}", bag.display(), a.pair), plan, patches)
        }
        None => {
            let (name, patches, plan) = scene.plan(simulate, cfg)?;
            (name, plan, patches)
        }
    };
    let g = choose(&name, &plan, a)?;
    let figure = match a.reclose {
        Some(by) => reclosed(g, by.into(), &patches, cfg)?,
        None => preshape_plot::Figure::grasp(&patches, g, &cfg.hand),
    };
    let bytes = match a.out.extension().and_then(|e| e.to_str()) {
        Some("svg") => figure.svg(a.width).into_bytes(),
        Some("png") => figure.png(a.width)?,
        _ => bail!("--out must end in .svg or .png: {}", a.out.display()),
    };
    std::fs::write(&a.out, bytes).with_context(|| format!("writing {}", a.out.display()))?;
    println!("{name}: drew {} to {}", g.id, a.out.display());
    Ok(())
}

/// The grasp `--grasp` or `--strategy` asks for, or the best one.
fn choose<'a>(name: &str, plan: &'a Plan, a: &PlotCmd) -> Result<&'a PlannedGrasp> {
    let chosen = plan.grasps.iter().find(|g| {
        a.grasp.as_ref().is_none_or(|id| &g.id == id)
            && a.strategy.is_none_or(|s| g.strategy == Strategy::from(s))
    });
    chosen.with_context(|| {
        let ids: Vec<&str> = plan.grasps.iter().map(|g| g.id.as_str()).collect();
        let planned = if ids.is_empty() {
            "none".into()
        } else {
            ids.join(", ")
        };
        format!("{name}: no such grasp; planned: {planned}")
    })
}

/// The paper's Figure 4(d): the grasp's preshape closed along `by`'s trajectories.
fn reclosed(
    g: &PlannedGrasp,
    by: Strategy,
    patches: &[SurfacePatch],
    cfg: &PlannerConfig,
) -> Result<preshape_plot::Figure> {
    let checked = preshape_core::Checked::new(&cfg.hand, &cfg.planner)?;
    let outcome = preshape_core::reclose(g, by, patches, checked);
    match &outcome {
        Ok(_) => println!("{}: {by} trajectories from its preshape reach", g.id),
        Err(e) => println!("{}: {by} trajectories from its preshape fail: {e}", g.id),
    }
    let each = preshape_core::reclose_each(g, by, patches, checked)?;
    Ok(preshape_plot::Figure::reclosed(
        patches, g, &cfg.hand, by, &each, &outcome,
    ))
}

/// The plan and patches of the `n`th pair of views in a bag (default topics and frames).
fn bag_pair(bag: &Path, n: usize, cfg: &PlannerConfig) -> Result<(Plan, Vec<SurfacePatch>)> {
    let reader = BagReader::open(bag)?;
    let mut k = 0;
    let mut found = None;
    // Reading stops at the nth pair: a plot of the first pair of a long bag reads one pair.
    let done = std::cell::Cell::new(false);
    let stats = preshape_ros::session::replay_stream(
        reader.messages().take_while(|_| !done.get()),
        &ReplayOptions::default(),
        cfg,
        &preshape_core::SegmentationParams::default(),
        None::<&mut BagWriter<std::io::BufWriter<std::fs::File>>>,
        |res, _| {
            k += 1;
            if k == n {
                found = Some((res.plan.clone(), res.patches.clone()));
                done.set(true);
            }
        },
        |_| {},
    )?;
    found.with_context(|| match &stats.stopped {
        Some(why) => format!(
            "{} has {} planned pairs before reading stopped ({why}), not {n}",
            bag.display(),
            stats.pairs
        ),
        None => format!(
            "{} has {} planned pairs, not {n}",
            bag.display(),
            stats.pairs
        ),
    })
}
