//! `preshape plot`: a planned grasp drawn as the paper's figures draw it, from a scene or from a
//! pair of a recorded bag.

use crate::scene::SceneArgs;
use anyhow::{bail, Context, Result};
use preshape::bag::{BagReader, BagWriter, ReplayOptions};
use preshape::{Plan, PlannedGrasp, PlannerConfig, Strategy, SurfacePatch};
use std::path::{Path, PathBuf};

/// What to draw and where.
pub struct PlotArgs {
    pub bag: Option<PathBuf>,
    pub pair: usize,
    pub grasp: Option<String>,
    pub strategy: Option<Strategy>,
    pub reclose: Option<Strategy>,
    pub out: PathBuf,
    pub width: u32,
}

pub fn run(scene: &SceneArgs, simulate: bool, a: &PlotArgs, cfg: &PlannerConfig) -> Result<()> {
    let (name, plan, patches) = match &a.bag {
        Some(bag) => {
            let (plan, patches) = bag_pair(bag, a.pair, cfg)?;
            (format!("{} pair {}", bag.display(), a.pair), plan, patches)
        }
        None => {
            let (name, patches) = scene.patches(simulate)?;
            let plan = preshape::plan(&patches, &cfg.hand, &cfg.planner)?;
            (name, plan, patches)
        }
    };
    let g = choose(&name, &plan, a)?;
    let figure = match a.reclose {
        Some(by) => reclosed(g, by, &patches, cfg)?,
        None => preshape::plot::Figure::grasp(&patches, g, &cfg.hand),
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
fn choose<'a>(name: &str, plan: &'a Plan, a: &PlotArgs) -> Result<&'a PlannedGrasp> {
    let chosen = plan.grasps.iter().find(|g| {
        a.grasp.as_ref().is_none_or(|id| &g.id == id) && a.strategy.is_none_or(|s| g.strategy == s)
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
) -> Result<preshape::plot::Figure> {
    let outcome = preshape::reclose(g, by, patches, &cfg.hand, &cfg.planner);
    match &outcome {
        Ok(_) => println!("{}: {by} trajectories from its preshape reach", g.id),
        Err(e) => println!("{}: {by} trajectories from its preshape fail: {e}", g.id),
    }
    let each = preshape::reclose_each(g, by, patches, &cfg.hand, &cfg.planner)?;
    Ok(preshape::plot::Figure::reclosed(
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
    let stats = preshape::bag::replay_stream(
        reader.messages().take_while(|_| !done.get()),
        &ReplayOptions::default(),
        cfg,
        &preshape::SegmentationParams::default(),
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
