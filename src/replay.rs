//! `preshape replay`: a recorded bag through the whole pipeline without DDS, a table per pair
//! printed and the input plus plans, markers and labelled clouds written out.

use crate::plan::print_plan;
use anyhow::{bail, Context, Result};
use clap::Args;
use preshape_core::{PlannerConfig, SegmentationParams};
use preshape_ros::bag::{BagReader, BagWriter};
use preshape_ros::session::PairOutput;
use preshape_ros::session::ReplayOptions;
use preshape_ros::session::{
    SessionConfig, DEFAULT_CLOUD_TOPICS, DEFAULT_PAIR_TOLERANCE, DEFAULT_PLANNING_FRAME,
};
use std::path::PathBuf;

#[derive(Args)]
pub struct ReplayCmd {
    bag: PathBuf,
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long)]
    config: Option<PathBuf>,
    /// The cloud topics, one per view [default: the striper's two, or where the bag has
    /// neither, every PointCloud2 topic in it (one camera or more)].
    #[arg(long, value_delimiter = ',')]
    topics: Option<Vec<String>>,
    #[arg(long, default_value = DEFAULT_PLANNING_FRAME)]
    planning_frame: String,
    /// Largest stamp difference within a pair, s (0 to 10).
    #[arg(long, default_value_t = DEFAULT_PAIR_TOLERANCE, value_parser = pair_tolerance)]
    pair_tolerance: f64,
    /// Also write a JSON summary of every pair (for scripts and the peer tests).
    #[arg(long)]
    summary: Option<PathBuf>,
}

impl ReplayCmd {
    pub fn run(self) -> Result<()> {
        let cfg = crate::load_config(self.config.clone())?;
        let topics = match &self.topics {
            Some(t) => t.clone(),
            None => default_topics(&self.bag)?,
        };
        let session = SessionConfig {
            cloud_topics: topics,
            planning_frame: self.planning_frame.clone(),
            pair_tolerance: self.pair_tolerance,
            ..Default::default()
        };
        replay(&self, session, &cfg)
    }
}

/// The striper's topics, unless the bag has none of them and has other clouds: then those
/// (a depth camera's bag replays without naming its topics).
fn default_topics(bag: &std::path::Path) -> Result<Vec<String>> {
    let striper: Vec<String> = DEFAULT_CLOUD_TOPICS.map(String::from).to_vec();
    let in_bag = BagReader::open(bag)?.cloud_topics().unwrap_or_default();
    if in_bag.is_empty() || striper.iter().any(|t| in_bag.contains(t)) {
        return Ok(striper);
    }
    println!("replaying the bag's cloud topics: {}", in_bag.join(", "));
    Ok(in_bag)
}

fn replay(a: &ReplayCmd, session: SessionConfig, cfg: &PlannerConfig) -> Result<()> {
    let bag = &a.bag;
    let mut pairs_json = Vec::new();
    // Messages are read one at a time: a bag of any size replays in constant memory.
    let reader = BagReader::open(bag)?;
    let opts = ReplayOptions {
        session,
        ..Default::default()
    };
    let mut writer = match &a.out {
        Some(p) => {
            // Creating the output truncates it: were it the bag being read (memory-mapped), the
            // reader would die of SIGBUS.
            if preshape_ros::bag::same_file(p, bag) {
                bail!(
                    "--out {} is the bag being replayed: give another file",
                    p.display()
                );
            }
            Some(BagWriter::create(p)?)
        }
        None => None,
    };
    let bar = progress_bar(reader.message_count());
    let mut pair = 0;
    let stats = preshape_ros::session::replay_stream(
        reader.messages(),
        &opts,
        cfg,
        &SegmentationParams::default(),
        writer.as_mut(),
        |res, log_time| {
            pair += 1;
            // Kept only for --summary: without it a replay's memory does not grow with the bag.
            if a.summary.is_some() {
                pairs_json.push(pair_summary(res, log_time));
            }
            bar.suspend(|| print_pair(pair, res, log_time));
        },
        |i| bar.set_position(i as u64),
    )?;
    bar.finish_and_clear();
    if let Some(w) = writer {
        w.finish()?;
    }
    println!(
        "\n{}: {} messages, {} pairs planned",
        bag.display(),
        stats.messages,
        stats.pairs
    );
    for (why, n) in &stats.rejected {
        println!("  not planned ({n}×): {why}");
    }
    if stats.time_jumps > 0 {
        println!(
            "  time jumped back {}× (the pairing state cleared each time, as tf2 does)",
            stats.time_jumps
        );
    }
    if let Some(p) = &a.out {
        println!("wrote {}", p.display());
    }
    if let Some(p) = &a.summary {
        std::fs::write(p, serde_json::to_string_pretty(&pairs_json)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(why) = stats.stopped {
        anyhow::bail!(
            "reading stopped after {} messages: {why} (what came before was replayed)",
            stats.messages
        );
    }
    Ok(())
}

/// A bar for long bags; none for a few messages, where it would only flicker.
fn progress_bar(count: Option<u64>) -> indicatif::ProgressBar {
    let bar = match count {
        Some(n) => indicatif::ProgressBar::new(n),
        None => indicatif::ProgressBar::new_spinner(),
    };
    if count.is_some_and(|n| n < 50) {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

fn print_pair(pair: usize, res: &PairOutput, log_time: u64) {
    println!("\n=== pair {pair} at {:.3} s ===", log_time as f64 * 1e-9);
    let t: Vec<String> = res
        .timings
        .iter()
        .map(|(s, t)| format!("{s} {:.1} ms", t * 1e3))
        .collect();
    println!("stages: {}; {} patches", t.join(", "), res.patches.len());
    print_plan(&format!("pair {pair}"), &res.plan, &res.patches);
}

/// One pair for `--summary` (scripts and the peer tests read it).
fn pair_summary(res: &PairOutput, log_time: u64) -> serde_json::Value {
    let g = &res.grasp_plan;
    serde_json::json!({
        "log_time": log_time,
        "patches": g.patches.len(),
        "two_feature_sets": g.two_feature_sets,
        "three_feature_sets": g.three_feature_sets,
        "attempts": g.attempts.len(),
        "grasps": g.grasps.iter().map(|p| serde_json::json!({
            "id": p.id,
            "strategy": p.strategy,
            "aperture": p.aperture,
            "abduction": p.abduction,
            "min_friction_coefficient": p.min_friction_coefficient,
            "epsilon": p.epsilon,
            "position": [p.wrist_pose.pose.position.x, p.wrist_pose.pose.position.y, p.wrist_pose.pose.position.z],
            "orientation_xyzw": [p.wrist_pose.pose.orientation.x, p.wrist_pose.pose.orientation.y, p.wrist_pose.pose.orientation.z, p.wrist_pose.pose.orientation.w],
            "contacts": p.contacts.iter().map(|c| serde_json::json!({"digit": c.digit, "point": [c.point.x, c.point.y, c.point.z], "kind": c.kind})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// A pair tolerance in seconds: finite, in (0, 10] (the node's parameter has the same range).
fn pair_tolerance(s: &str) -> Result<f64> {
    let max = preshape_ros::node::MAX_PAIR_TOLERANCE;
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= max => Ok(v),
        _ => Err(anyhow::anyhow!(
            "{s}: must be a number of seconds in (0, {max}]"
        )),
    }
}
