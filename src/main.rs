//! `preshape`: the command-line shell around the planning library. One module per
//! subcommand; this file parses the command line and dispatches.

mod plan;
mod plot;
mod replay;
mod scene;
mod simulate;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use preshape_core::{PlannerConfig, Strategy};
use scene::SceneArgs;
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
enum StrategyArg {
    P1,
    P2,
}

impl From<StrategyArg> for Strategy {
    fn from(s: StrategyArg) -> Self {
        match s {
            StrategyArg::P1 => Strategy::P1,
            StrategyArg::P2 => Strategy::P2,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Plan grasps and print every candidate set, strategy and result. By default on the
    /// object's exact faces (perfect segmentation); with --simulate, from simulated range data
    /// of both striper views through HK segmentation.
    Plan {
        #[command(flatten)]
        scene: SceneArgs,
        /// Scan the scene with the striper simulator and segment it, instead of using exact faces.
        #[arg(long)]
        simulate: bool,
        /// Planner configuration (YAML with `hand:` and `planner:`; default: the built-in
        /// defaults, the same as config/planner.yaml).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Draw a planned grasp the way the paper's figures do: a 3-D view and a top view with patch
    /// boundaries, the hand at its preshape (links as lines, joints and fingertips as circles)
    /// and the fingertip trajectories to the contacts. SVG or PNG, by --out's extension.
    Plot(plot::PlotCmd),
    /// Scan a scene from the sensor views (the striper's two, or one depth camera or more) and write view_0.pcd, view_1.pcd (x y z label,
    /// sensor pose as VIEWPOINT) and scene.yaml (poses, ground-truth faces) to a directory, or,
    /// with --bag, an MCAP bag with /tf_static and --frames pairs of clouds.
    Simulate {
        #[command(flatten)]
        scene: SceneArgs,
        #[arg(long, default_value = "scan")]
        out: PathBuf,
        /// Write an MCAP bag (ros2 profile) instead of PCD files.
        #[arg(long)]
        bag: Option<PathBuf>,
        /// Pairs of views in the bag, one a second (each scanned with its own noise), 1 to
        /// 3600 (an hour of them): the bag is bounded by what was asked for.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=3600))]
        frames: u32,
    },
    /// The planner node: subscribes to the two striper clouds and /tf_static, /tf; publishes
    /// ~/grasp_plan, ~/markers and ~/labels/<view>. Takes ROS 2 arguments after --ros-args
    /// (-r from:=to, -r __node:=, -r __ns:=, -p name:=value, --params-file FILE).
    Node {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        ros_args: Vec<String>,
    },
    /// Publish a bag's messages on DDS with their recorded timing (like `ros2 bag play`): a
    /// rosbag2 directory, an .mcap or a .db3 file.
    Play {
        bag: PathBuf,
        /// Seconds to wait for discovery before the first message.
        #[arg(long, default_value_t = 1.0)]
        delay: f64,
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Publish the bag's time on /clock at HZ (40 when given without a value), like
        /// `ros2 bag play --clock`, for nodes with use_sim_time.
        #[arg(long, value_name = "HZ", num_args = 0..=1, default_missing_value = "40")]
        clock: Option<f64>,
    },
    /// Record topics (like `ros2 bag record -o OUT`) until SIGINT/SIGTERM or --duration: into a
    /// new rosbag2 directory OUT (OUT/OUT_0.mcap and metadata.yaml), or one MCAP file when OUT
    /// ends in .mcap.
    Record {
        out: PathBuf,
        /// Topics, each optionally with its type: /topic or /topic:=pkg/msg/Type.
        #[arg(long, num_args = 1.., required = true)]
        topics: Vec<String>,
        #[arg(long)]
        duration: Option<f64>,
    },
    /// List a node's parameters, print the values of NAMES, or set each NAME:=VALUE (YAML: 3
    /// is an integer, 3.0 a double), like `ros2 param list/get/set`.
    Param {
        node: String,
        names: Vec<String>,
        #[arg(long, default_value_t = 20.0)]
        timeout: f64,
    },
    /// Print a topic's messages as YAML (like `ros2 topic echo`).
    Echo {
        topic: String,
        /// The message type; guessed from the topic name when left out.
        #[arg(long = "type")]
        ty: Option<String>,
        /// Stop after this many messages (0: run until interrupted).
        #[arg(long, default_value_t = 0)]
        count: usize,
        /// Fail when no message arrives within this many seconds.
        #[arg(long, default_value_t = 3600.0)]
        timeout: f64,
    },
    /// Run the pipeline over a recorded bag without DDS (a rosbag2 directory, split or not, in
    /// mcap or sqlite3 storage, or one .mcap or .db3 file); print a table per pair of views and
    /// write the input plus plans, markers and labelled clouds to --out (a new rosbag2
    /// directory, or an MCAP file when it ends in .mcap).
    Replay(replay::ReplayCmd),
    /// Print the configured hand as a URDF (palm box and link capsules of the collision model,
    /// joints named and limited as published), for robot_state_publisher and RViz.
    Urdf {
        /// Planner configuration whose `hand:` to describe (default: the built-in hand).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The root link's name: the palm frame (e.g. the node's best_grasp_frame).
        #[arg(long, default_value = preshape_core::hand::PALM_LINK)]
        root: String,
    },
    /// Bag maintenance.
    Bag {
        #[command(subcommand)]
        command: BagCommand,
    },
}

#[derive(Subcommand)]
enum BagCommand {
    /// Rewrite a bag whose recorder was killed (no summary, a cut-off tail) into a new one with
    /// every whole message and a summary, so that any reader opens it (like `ros2 bag reindex`).
    /// OUTPUT is an MCAP file when it ends in .mcap, else a new rosbag2 directory.
    Recover { input: PathBuf, output: PathBuf },
}

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    // The DDS layer's log (authentication, discovery, malformed packets), only when asked for:
    // its error lines would otherwise follow every odd packet a peer sends.
    if std::env::var_os("RUST_LOG").is_some() {
        env_logger::Builder::from_default_env().init();
    }
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", describe(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each once: the library's errors already say their cause in their
/// own text (`config: planner.edge_margin = …`), so a cause repeated there is not printed again.
fn describe(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}

/// Every pair of views allocates the same few megabytes of working images and frees them again.
/// glibc would hand them back to the kernel each time (unmapping large blocks, trimming the heap
/// top) and the next pair would fault them in afresh: 2000 page faults a pair. Fixed thresholds
/// keep them in the heap: a quarter off a replay's time for 1 MB more memory (docs/PERFORMANCE.md).
/// A user's own GLIBC_TUNABLES for malloc win.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if !std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.contains("malloc")) {
        // SAFETY: mallopt only sets allocator parameters, before any thread is started.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
            libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Plan {
            scene,
            simulate,
            config,
        } => plan::run(&scene, simulate, &load_config(config)?),
        Command::Plot(c) => c.run(),
        Command::Simulate {
            scene,
            bag: Some(bag),
            frames,
            ..
        } => simulate::to_bag(&scene, &bag, frames),
        Command::Simulate { scene, out, .. } => simulate::to_pcd(&scene, &out),
        Command::Replay(c) => c.run(),
        Command::Urdf { config, root } => {
            if root.is_empty() || root.len() > 256 || root.contains(['"', '<', '>', '&']) {
                anyhow::bail!(
                    "--root {root:?}: must be a link name of 1 to 256 characters without \" < > &"
                );
            }
            print!(
                "{}",
                preshape_core::hand::urdf(&load_config(config)?.hand, &root)
            );
            Ok(())
        }
        Command::Bag {
            command: BagCommand::Recover { input, output },
        } => {
            let r = preshape_ros::bag::recover(&input, &output)?;
            println!("wrote {}: {} messages", output.display(), r.messages);
            if let Some(why) = r.stopped {
                println!("  the rest of {} was not whole: {why}", input.display());
            }
            Ok(())
        }
        Command::Node { ros_args } => {
            let ros = preshape_ros::node::args::parse(&ros_args)?;
            Ok(preshape_ros::node::run(&ros)?)
        }
        Command::Play {
            bag,
            delay,
            rate,
            clock,
        } => Ok(preshape_ros::tools::play(&bag, delay, rate, clock)?),
        Command::Record {
            out,
            topics,
            duration,
        } => {
            let topics: Vec<(String, String)> = topics.iter().map(|t| typed_topic(t)).collect();
            Ok(preshape_ros::tools::record(&out, &topics, duration)?)
        }
        Command::Param {
            node,
            names,
            timeout,
        } => {
            for line in preshape_ros::tools::param(&node, &names, timeout)? {
                println!("{line}");
            }
            Ok(())
        }
        Command::Echo {
            topic,
            ty,
            count,
            timeout,
        } => {
            let ty = ty.unwrap_or_else(|| preshape_ros::tools::guess_type(&topic).to_string());
            Ok(preshape_ros::tools::echo(&topic, &ty, count, timeout)?)
        }
    }
}

/// `/topic:=pkg/msg/Type`, or `/topic` with the type its name suggests.
fn typed_topic(t: &str) -> (String, String) {
    match t.split_once(":=") {
        Some((topic, ty)) => (topic.to_string(), ty.to_string()),
        None => (
            t.to_string(),
            preshape_ros::tools::guess_type(t).to_string(),
        ),
    }
}

/// The planner configuration from a YAML file, or the built-in defaults.
pub fn load_config(path: Option<PathBuf>) -> Result<PlannerConfig> {
    Ok(match path {
        Some(p) => PlannerConfig::from_yaml(
            &preshape_files::read_text(&p, preshape_files::MAX_TEXT_FILE)
                .with_context(|| format!("reading {}", p.display()))?,
        )?,
        None => PlannerConfig::default(),
    })
}
