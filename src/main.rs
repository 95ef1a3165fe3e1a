//! `preshape`: the command-line shell around the planning library.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape::objects::{table_patch, Solid};
use preshape::planner::Plan;
use preshape::scene::{FaceTruth, Scene};
use preshape::segmentation::{segment_views, SegmentationParams, ViewInput};
use preshape::striper::{scan, view_from, RangeScan, StriperConfig};
use preshape::PlannerConfig;
use std::path::PathBuf;
use std::time::Instant;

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
    Cylinder,
    Sphere,
}

/// A scene: a built-in object or a mesh file, on the table.
#[derive(Args, Clone)]
struct SceneArgs {
    /// Built-in object.
    #[arg(long, value_enum, default_value = "cuboid")]
    object: Object,
    /// A Wavefront OBJ mesh instead of a built-in object (metres; placed with its stored +z up).
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Rotation about the vertical axis, degrees.
    #[arg(long, default_value_t = 0.0, value_parser = finite_angle)]
    yaw: f64,
    /// Gaussian depth noise of the striper, m.
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Azimuths of the two striper views, degrees from +x towards +y (45° above the table).
    #[arg(long, value_delimiter = ',', default_values_t = [225.0, 45.0])]
    azimuths: Vec<f64>,
}

/// An angle in degrees that is a number (clap would take NaN and infinities as f64).
fn finite_angle(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{s} is not a finite angle in degrees")),
    }
}

impl SceneArgs {
    fn scene(&self) -> Result<Scene> {
        let yaw = self.yaw.to_radians();
        if let Some(path) = &self.mesh {
            let raw = preshape::obj::load_obj(path).map_err(anyhow::Error::msg)?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            return Ok(Scene::from_mesh(
                &name,
                &raw,
                &UnitQuaternion::identity(),
                yaw,
            ));
        }
        let pose = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        Ok(match self.object {
            Object::Cuboid => Scene::from_solid(&solid(self.object), &pose),
            Object::Prism => Scene::from_solid(&solid(self.object), &pose),
            Object::Polyhedron => Scene::from_solid(&solid(self.object), &pose),
            Object::Cylinder => Scene::cylinder(0.035, 0.080, 128, Vector3::zeros()),
            Object::Sphere => Scene::sphere(0.040, 64, Vector3::zeros()),
        })
    }

    fn scans(&self) -> Result<(Scene, Vec<RangeScan>)> {
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            bail!("--noise must be a non-negative depth in metres");
        }
        if self.azimuths.is_empty() || self.azimuths.iter().any(|a| !a.is_finite()) {
            bail!("--azimuths takes one or more finite angles in degrees, e.g. 225,45");
        }
        let scene = self.scene()?;
        let cfg = StriperConfig {
            noise: self.noise,
            seed: self.seed,
            ..Default::default()
        };
        let scans = self
            .azimuths
            .iter()
            .enumerate()
            .map(|(v, az)| scan(&scene, &view_from(az.to_radians()), v as u32, &cfg))
            .collect();
        Ok((scene, scans))
    }
}

fn solid(o: Object) -> Solid {
    match o {
        Object::Prism => Solid::triangular_prism(0.060, 0.050),
        Object::Polyhedron => Solid::six_plane_polyhedron(),
        _ => Solid::cuboid(0.060, 0.040, 0.080),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum StrategyArg {
    P1,
    P2,
}

impl From<StrategyArg> for preshape::Strategy {
    fn from(s: StrategyArg) -> Self {
        match s {
            StrategyArg::P1 => preshape::Strategy::P1,
            StrategyArg::P2 => preshape::Strategy::P2,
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
    Plot {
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
        /// Image width, pixels.
        #[arg(long, default_value_t = 1000)]
        width: u32,
    },
    /// Scan a scene from the two striper views and write view_0.pcd, view_1.pcd (x y z label,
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
        /// Pairs of views in the bag, one a second (each scanned with its own noise).
        #[arg(long, default_value_t = 3)]
        frames: u32,
    },
    /// The planner node: subscribes to the two striper clouds and /tf_static, /tf; publishes
    /// ~/grasp_plan, ~/markers and ~/labels/<view>. Takes ROS 2 arguments after --ros-args
    /// (-r from:=to, -r __node:=, -r __ns:=, -p name:=value, --params-file FILE).
    Node {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        ros_args: Vec<String>,
    },
    /// Publish a bag's messages on DDS with their recorded timing (like `ros2 bag play`).
    Play {
        bag: PathBuf,
        /// Seconds to wait for discovery before the first message.
        #[arg(long, default_value_t = 1.0)]
        delay: f64,
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
    },
    /// Record topics into an MCAP bag (like `ros2 bag record`) until SIGINT/SIGTERM or --duration.
    Record {
        out: PathBuf,
        /// Topics, each optionally with its type: /topic or /topic:=pkg/msg/Type.
        #[arg(long, num_args = 1.., required = true)]
        topics: Vec<String>,
        #[arg(long)]
        duration: Option<f64>,
    },
    /// List a node's parameters, or print the values of NAMES (like `ros2 param list/get`).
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
    /// Run the pipeline over a recorded MCAP bag without DDS; print a table per pair of views and
    /// write the input plus plans, markers and labelled clouds to --out.
    Replay {
        bag: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        config: Option<PathBuf>,
        /// The two cloud topics, one per striper view.
        #[arg(long, value_delimiter = ',', default_values_t = ["/striper/view_a/points".to_string(), "/striper/view_b/points".to_string()])]
        topics: Vec<String>,
        #[arg(long, default_value = "world")]
        planning_frame: String,
        /// Largest stamp difference within a pair, s.
        #[arg(long, default_value_t = 0.05)]
        pair_tolerance: f64,
        /// Also write a JSON summary of every pair (for scripts and the peer tests).
        #[arg(long)]
        summary: Option<PathBuf>,
    },
}

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", describe(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each once: the library's errors already say their cause in their
/// own text (`config: planner parameter …`), so a cause repeated there is not printed again.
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
/// keep them in the heap: a quarter off a replay's time for 1 MB more memory (README, Speed).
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
        } => {
            let cfg = match config {
                Some(p) => PlannerConfig::from_yaml(
                    &std::fs::read_to_string(&p)
                        .with_context(|| format!("reading {}", p.display()))?,
                )?,
                None => PlannerConfig::default(),
            };
            let (name, patches) = scene_patches(&scene, simulate)?;
            let t = Instant::now();
            let plan = preshape::plan(&patches, &cfg.hand, &cfg.planner)?;
            print_plan(&name, &plan);
            println!("\nplanned in {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
        }
        Command::Plot {
            scene,
            simulate,
            bag,
            pair,
            grasp,
            strategy,
            reclose,
            config,
            out,
            width,
        } => {
            let cfg = load_config(config)?;
            let (name, plan, patches) = match bag {
                Some(bag) => {
                    let (plan, patches) = bag_pair(&bag, pair, &cfg)?;
                    (format!("{} pair {pair}", bag.display()), plan, patches)
                }
                None => {
                    let (name, patches) = scene_patches(&scene, simulate)?;
                    (
                        name,
                        preshape::plan(&patches, &cfg.hand, &cfg.planner)?,
                        patches,
                    )
                }
            };
            let ids = || {
                plan.grasps
                    .iter()
                    .map(|g| g.id.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let chosen = plan.grasps.iter().find(|g| {
                grasp.as_ref().is_none_or(|id| &g.id == id)
                    && strategy.is_none_or(|s| g.strategy == s.into())
            });
            let Some(g) = chosen else {
                bail!(
                    "{name}: no such grasp; planned: {}",
                    if plan.grasps.is_empty() {
                        "none".into()
                    } else {
                        ids()
                    }
                );
            };
            let figure = match reclose {
                Some(by) => {
                    let outcome =
                        preshape::planner::reclose(g, by.into(), &patches, &cfg.hand, &cfg.planner);
                    match &outcome {
                        Ok(_) => println!(
                            "{}: {} trajectories from its preshape reach",
                            g.id,
                            preshape::Strategy::from(by)
                        ),
                        Err(e) => println!(
                            "{}: {} trajectories from its preshape fail: {e}",
                            g.id,
                            preshape::Strategy::from(by)
                        ),
                    }
                    let each = preshape::planner::reclose_each(
                        g,
                        by.into(),
                        &patches,
                        &cfg.hand,
                        &cfg.planner,
                    )?;
                    preshape::plot::Figure::reclosed(
                        &patches,
                        g,
                        &cfg.hand,
                        by.into(),
                        &each,
                        &outcome,
                    )
                }
                None => preshape::plot::Figure::grasp(&patches, g, &cfg.hand),
            };
            let bytes = match out.extension().and_then(|e| e.to_str()) {
                Some("svg") => figure.svg(width).into_bytes(),
                Some("png") => figure.png(width)?,
                _ => bail!("--out must end in .svg or .png: {}", out.display()),
            };
            std::fs::write(&out, bytes).with_context(|| format!("writing {}", out.display()))?;
            println!("{name}: drew {} to {}", g.id, out.display());
        }
        Command::Simulate {
            scene,
            bag: Some(bag),
            frames,
            ..
        } => simulate_bag(&scene, &bag, frames)?,
        Command::Node { ros_args } => {
            let ros = preshape::rosargs::parse(&ros_args).map_err(anyhow::Error::msg)?;
            preshape::node::run(&ros).map_err(anyhow::Error::msg)?;
        }
        Command::Record {
            out,
            topics,
            duration,
        } => {
            let topics: Vec<(String, String)> = topics
                .iter()
                .map(|t| match t.split_once(":=") {
                    Some((topic, ty)) => (topic.to_string(), ty.to_string()),
                    None => (t.clone(), preshape::node::guess_type(t).to_string()),
                })
                .collect();
            preshape::node::record(&out, &topics, duration).map_err(anyhow::Error::msg)?;
        }
        Command::Param {
            node,
            names,
            timeout,
        } => {
            for line in preshape::node::param(&node, &names, timeout).map_err(anyhow::Error::msg)? {
                println!("{line}");
            }
        }
        Command::Play { bag, delay, rate } => {
            preshape::node::play(&bag, delay, rate).map_err(anyhow::Error::msg)?
        }
        Command::Echo {
            topic,
            ty,
            count,
            timeout,
        } => {
            let ty = ty.unwrap_or_else(|| preshape::node::guess_type(&topic).to_string());
            preshape::node::echo(&topic, &ty, count, timeout).map_err(anyhow::Error::msg)?;
        }
        Command::Replay {
            bag,
            out,
            config,
            topics,
            planning_frame,
            pair_tolerance,
            summary,
        } => {
            let mut pairs_json = Vec::new();
            let cfg = load_config(config)?;
            // Messages are read one at a time: a bag of any size replays in constant memory.
            let reader = preshape::bag::BagReader::open(&bag)?;
            let opts = preshape::replay::ReplayOptions {
                view_topics: topics,
                planning_frame,
                pair_tolerance,
                ..Default::default()
            };
            let mut writer = match &out {
                Some(p) => Some(preshape::bag::BagWriter::create(p)?),
                None => None,
            };
            let count = reader.message_count();
            let bar = match count {
                Some(n) => indicatif::ProgressBar::new(n),
                None => indicatif::ProgressBar::new_spinner(),
            };
            if count.is_some_and(|n| n < 50) {
                bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            }
            let mut pair = 0;
            let stats = preshape::replay::replay_stream(
                reader.messages(),
                &opts,
                &cfg,
                &SegmentationParams::default(),
                writer.as_mut(),
                |res, log_time| {
                    pair += 1;
                    pairs_json.push(pair_summary(res, log_time));
                    bar.suspend(|| {
                        println!("\n=== pair {pair} at {:.3} s ===", log_time as f64 * 1e-9);
                        let t: Vec<String> = res
                            .timings
                            .iter()
                            .map(|(s, t)| format!("{s} {:.1} ms", t * 1e3))
                            .collect();
                        println!("stages: {}; {} patches", t.join(", "), res.patches.len());
                        print_plan(&format!("pair {pair}"), &res.plan);
                    });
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
            if let Some(p) = out {
                println!("wrote {}", p.display());
            }
            if let Some(p) = summary {
                std::fs::write(&p, serde_json::to_string_pretty(&pairs_json)?)
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            if let Some(why) = stats.stopped {
                anyhow::bail!(
                    "reading stopped after {} messages: {why} (what came before was replayed)",
                    stats.messages
                );
            }
        }
        Command::Simulate { scene, out, .. } => {
            let (sc, scans) = scene.scans()?;
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let mut yaml = format!("object: {}\nviews:\n", sc.name);
            for s in &scans {
                let path = out.join(format!("view_{}.pcd", s.view));
                let mut f = std::io::BufWriter::new(
                    std::fs::File::create(&path)
                        .with_context(|| format!("creating {}", path.display()))?,
                );
                preshape::pcd::write(s, &mut f)?;
                let (t, q) = (
                    s.sensor_pose.translation.vector,
                    s.sensor_pose.rotation.quaternion(),
                );
                yaml += &format!(
                    "  - file: view_{}.pcd\n    frame_id: striper_view_{}_optical\n    translation: [{}, {}, {}]\n    rotation_xyzw: [{}, {}, {}, {}]\n    points_with_return: {}\n",
                    s.view, s.view, t.x, t.y, t.z, q.i, q.j, q.k, q.w, s.valid_count()
                );
                println!(
                    "{}: {} × {} points, {} with a return",
                    path.display(),
                    s.width,
                    s.height,
                    s.valid_count()
                );
            }
            yaml += "faces:\n";
            for (label, t) in sc.truth.iter().enumerate() {
                if let Some(t) = t {
                    let desc = match t {
                        FaceTruth::Plane { normal } => format!(
                            "plane, normal: [{:.6}, {:.6}, {:.6}]",
                            normal.x, normal.y, normal.z
                        ),
                        FaceTruth::Cylinder { radius, .. } => format!("cylinder, radius: {radius}"),
                        FaceTruth::Sphere { radius } => format!("sphere, radius: {radius}"),
                        FaceTruth::Curved => "curved".into(),
                    };
                    yaml += &format!("  {label}: {{ kind: {desc} }}\n");
                }
            }
            std::fs::write(out.join("scene.yaml"), yaml)?;
        }
    }
    Ok(())
}

fn pair_summary(res: &preshape::pipeline::PairOutput, log_time: u64) -> serde_json::Value {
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
            "position": [p.wrist_pose.pose.position.x, p.wrist_pose.pose.position.y, p.wrist_pose.pose.position.z],
            "orientation_xyzw": [p.wrist_pose.pose.orientation.x, p.wrist_pose.pose.orientation.y, p.wrist_pose.pose.orientation.z, p.wrist_pose.pose.orientation.w],
            "contacts": p.contacts.iter().map(|c| serde_json::json!({"digit": c.digit, "point": [c.point.x, c.point.y, c.point.z], "kind": c.kind})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// The patches to plan on: the object's exact faces plus the table, or (with `simulate`) the
/// segmentation of both simulated striper views.
fn scene_patches(
    scene: &SceneArgs,
    simulate: bool,
) -> Result<(String, Vec<preshape::surface::SurfacePatch>)> {
    Ok(if simulate {
        let (sc, scans) = scene.scans()?;
        let t = Instant::now();
        let inputs: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
        let segs = segment_views(&inputs, &SegmentationParams::default())?;
        println!(
            "segmented {} views in {:.1} ms",
            segs.len(),
            t.elapsed().as_secs_f64() * 1e3
        );
        for s in &segs {
            println!(
                "  view {}: {} patches, noise σ ≈ {:.2} mm",
                s.view,
                s.patches.len(),
                s.noise * 1e3
            );
        }
        (
            format!("{} (simulated range data)", sc.name),
            segs.into_iter().flat_map(|s| s.patches).collect(),
        )
    } else {
        if scene.mesh.is_some() || matches!(scene.object, Object::Cylinder | Object::Sphere) {
            bail!("exact faces exist for the planar objects only; use --simulate for curved objects and meshes");
        }
        let s = solid(scene.object).transformed(&Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), scene.yaw.to_radians()),
        ));
        let mut p = s.patches(1)?;
        p.push(table_patch(100, 0.3));
        (s.name.clone(), p)
    })
}

/// The plan and patches of the `n`th pair of views in a bag (default topics and frames).
fn bag_pair(
    bag: &std::path::Path,
    n: usize,
    cfg: &PlannerConfig,
) -> Result<(Plan, Vec<preshape::surface::SurfacePatch>)> {
    let reader = preshape::bag::BagReader::open(bag)?;
    let mut k = 0;
    let mut found = None;
    // Reading stops at the nth pair: a plot of the first pair of a long bag reads one pair.
    let done = std::cell::Cell::new(false);
    let stats = preshape::replay::replay_stream(
        reader.messages().take_while(|_| !done.get()),
        &preshape::replay::ReplayOptions::default(),
        cfg,
        &SegmentationParams::default(),
        None::<&mut preshape::bag::BagWriter<std::io::BufWriter<std::fs::File>>>,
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

fn load_config(path: Option<PathBuf>) -> Result<PlannerConfig> {
    Ok(match path {
        Some(p) => PlannerConfig::from_yaml(
            &std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?,
        )?,
        None => PlannerConfig::default(),
    })
}

/// A bag as the striper would record it: /tf_static with the two sensor frames, then `frames`
/// pairs of organized clouds (x y z label) on /striper/view_{a,b}/points, one pair a second.
fn simulate_bag(scene: &SceneArgs, path: &std::path::Path, frames: u32) -> Result<()> {
    use preshape::msgs::builtin_interfaces::msg::Time;
    use preshape::msgs::geometry_msgs::msg::{Transform, TransformStamped};
    use preshape::msgs::std_msgs::msg::Header;
    use preshape::msgs::tf2_msgs::msg::TFMessage;
    let sc = scene.scene()?;
    let names = ["a", "b"];
    if scene.azimuths.len() != 2 {
        bail!("a bag has two views: give two --azimuths");
    }
    let mut w = preshape::bag::BagWriter::create(path)?;
    let t0 = 1_700_000_000.0;
    let ns = |t: f64| (t * 1e9) as u64;
    let poses: Vec<Isometry3<f64>> = scene
        .azimuths
        .iter()
        .map(|a| view_from(a.to_radians()))
        .collect();
    let tf = TFMessage {
        transforms: poses
            .iter()
            .zip(names)
            .map(|(p, n)| {
                let pose = preshape::convert::pose(p);
                TransformStamped {
                    header: Header {
                        stamp: Time::from_secs(t0),
                        frame_id: "world".into(),
                    },
                    child_frame_id: format!("striper_view_{n}_optical"),
                    transform: Transform {
                        translation: preshape::msgs::geometry_msgs::msg::Vector3 {
                            x: pose.position.x,
                            y: pose.position.y,
                            z: pose.position.z,
                        },
                        rotation: pose.orientation,
                    },
                }
            })
            .collect(),
    };
    w.write("/tf_static", ns(t0), &tf)?;
    for k in 0..frames {
        for (v, (pose, n)) in poses.iter().zip(names).enumerate() {
            let cfg = StriperConfig {
                noise: scene.noise,
                seed: scene.seed + k as u64 * 7,
                ..Default::default()
            };
            let s = scan(&sc, pose, v as u32, &cfg);
            // The second view's stripe sweep ends 10 ms after the first's.
            let t = t0 + 0.5 + k as f64 + 0.01 * v as f64;
            let header = Header {
                stamp: Time::from_secs(t),
                frame_id: format!("striper_view_{n}_optical"),
            };
            let cloud =
                preshape::pointcloud::build(header, s.width, s.height, &s.points, &s.labels);
            w.write(&format!("/striper/view_{n}/points"), ns(t), &cloud)?;
        }
    }
    w.finish()?;
    println!(
        "wrote {}: {} ({frames} pairs of views, azimuths {:?}°)",
        path.display(),
        sc.name,
        scene.azimuths
    );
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
        "graspable (by P1 or P2): {} of {} two-feature sets, {} of {} three-feature sets",
        plan.graspable_sets(1),
        plan.counts.two_feature,
        plan.graspable_sets(2),
        plan.counts.three_feature
    );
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
