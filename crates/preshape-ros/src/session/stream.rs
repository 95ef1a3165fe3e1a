//! A planning session over a stream of messages, as the node and `replay` both run it:
//! transforms from `/tf_static` and `/tf` → the views' clouds paired by stamp → a [`Job`], the
//! pair with each cloud's sensor pose in the planning frame, ready for [`Job::plan`].

use super::job::{plan_pair, PairOutput};
use crate::session::pairing::{Pairer, Push};
use crate::session::tf::{RefusedTransform, TfBuffer};
use crate::wire::msgs::sensor_msgs::msg::PointCloud2;
use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use crate::RosError;
use nalgebra::Isometry3;
use preshape_core::config::PlannerConfig;
use preshape_core::segmentation::SegmentationParams;

/// The striper views' cloud topics, unless configured otherwise.
pub const DEFAULT_CLOUD_TOPICS: [&str; 2] = ["/striper/view_a/points", "/striper/view_b/points"];
/// The frame plans are made and published in.
pub const DEFAULT_PLANNING_FRAME: &str = "world";
/// Largest stamp difference within a pair of views, s.
pub const DEFAULT_PAIR_TOLERANCE: f64 = 0.05;
/// The most points a cloud may have (a 1024 × 1024 image).
pub const DEFAULT_MAX_POINTS: u64 = 1 << 20;

/// How a session pairs and places clouds; the node's parameters and `replay`'s options both
/// start from [`SessionConfig::default`].
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// One topic per view.
    pub cloud_topics: Vec<String>,
    /// Every cloud's frame must reach this one through the transforms.
    pub planning_frame: String,
    /// Largest stamp difference within a pair, s.
    pub pair_tolerance: f64,
    /// Clouds with more points are refused.
    pub max_points: u64,
    /// Plan a view alone when its partner comes too late to pair with it.
    pub plan_single_view: bool,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            cloud_topics: DEFAULT_CLOUD_TOPICS.map(String::from).to_vec(),
            planning_frame: DEFAULT_PLANNING_FRAME.into(),
            pair_tolerance: DEFAULT_PAIR_TOLERANCE,
            max_points: DEFAULT_MAX_POINTS,
            plan_single_view: false,
        }
    }
}

/// A view's short name from its topic: `/striper/view_a/points` → `view_a` (the labelled cloud
/// goes out on `labels/<view>`).
pub fn view_name(topic: &str) -> String {
    // `/striper/view_a/points` → view_a; `/camera/depth/image_rect_raw` → camera.
    let generic = |s: &str| s == "points" || s.starts_with("depth") || s.starts_with("image");
    topic
        .trim_matches('/')
        .split('/')
        .rev()
        .find(|s| !generic(s))
        .unwrap_or("view")
        .to_string()
}

/// A pair of views (or one cloud a request brought) ready to plan.
pub struct Job {
    /// One cloud per view, in view order, with its sensor pose in the planning frame.
    pub clouds: Vec<(PointCloud2, Isometry3<f64>)>,
    /// The newest receive (or log) time of the pair's clouds, ns.
    pub received: u64,
}

impl Job {
    /// Segments and plans the pair ([`plan_pair`]).
    pub fn plan(
        &self,
        planning_frame: &str,
        cfg: &PlannerConfig,
        seg: &SegmentationParams,
        max_points: u64,
    ) -> Result<PairOutput, RosError> {
        let refs: Vec<(&PointCloud2, Isometry3<f64>)> =
            self.clouds.iter().map(|(c, p)| (c, *p)).collect();
        plan_pair(&refs, planning_frame, cfg, seg, max_points)
    }
}

/// Why a cloud was not planned.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// The cloud itself: malformed, or older than the last pair.
    Cloud(String),
    /// Its frame does not reach the planning frame through the transforms received so far.
    NoTransform {
        /// The cloud's frame.
        frame: String,
        /// The planning frame.
        target: String,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Refusal::Cloud(why) => f.write_str(why),
            Refusal::NoTransform { frame, target } => {
                write!(f, "no transform from {frame} to {target}")
            }
        }
    }
}

/// What a cloud's arrival led to.
pub enum Arrival {
    /// Kept; waiting for the other views.
    Waiting,
    /// A pair to plan.
    Job(Job),
    /// Refused, each cloud with its reason.
    Refused(Vec<Refusal>),
}

/// Transforms and pairing state of one stream of messages.
pub struct Session {
    tf: TfBuffer,
    pairer: Pairer,
    planning_frame: String,
}

impl Session {
    /// A session with no transforms and no clouds yet.
    pub fn new(cfg: &SessionConfig) -> Self {
        let mut pairer = Pairer::new(cfg.cloud_topics.len(), cfg.pair_tolerance, cfg.max_points);
        pairer.single_view = cfg.plan_single_view;
        Session {
            tf: TfBuffer::default(),
            pairer,
            planning_frame: cfg.planning_frame.clone(),
        }
    }

    /// Takes a `/tf_static` (`fixed`) or `/tf` message received at `received` (ns since the
    /// epoch; the bag's log time in replay); returns the transforms it refused.
    pub fn add_transforms(
        &mut self,
        m: &TFMessage,
        received: u64,
        fixed: bool,
    ) -> Vec<RefusedTransform> {
        self.tf.add(m, received, fixed)
    }

    /// The jumps back in time since the last call, (last pair's stamp, new cloud's) ns: each
    /// cleared the pairing state. The node logs them; replay reports them.
    pub fn take_time_jumps(&mut self) -> Vec<(i64, i64)> {
        self.pairer.take_jumps()
    }

    /// Takes view `view`'s cloud, received at `received` (ns since the epoch; the bag's log
    /// time in replay; 0: unknown).
    pub fn add_cloud(&mut self, view: usize, cloud: PointCloud2, received: u64) -> Arrival {
        let pair = match self.pairer.push(view, cloud, received) {
            Push::Waiting => return Arrival::Waiting,
            Push::Rejected(why) => return Arrival::Refused(vec![Refusal::Cloud(why)]),
            Push::Pair(p) => p,
        };
        let received = pair.iter().map(|(_, t)| *t).max().unwrap_or(0);
        let mut clouds = Vec::with_capacity(pair.len());
        let mut refused = Vec::new();
        for (c, _) in pair {
            match self.tf.lookup(&c.header.frame_id, &self.planning_frame) {
                Some(p) => clouds.push((c, p)),
                None => refused.push(Refusal::NoTransform {
                    frame: c.header.frame_id.clone(),
                    target: self.planning_frame.clone(),
                }),
            }
        }
        if !refused.is_empty() || clouds.is_empty() {
            return Arrival::Refused(refused);
        }
        Arrival::Job(Job { clouds, received })
    }

    /// A job of one cloud that came with a request (not paired, not checked against the
    /// stream's stamps): placed by the transforms received so far.
    pub fn job_for_cloud(&self, cloud: PointCloud2, received: u64) -> Result<Job, Refusal> {
        match self.tf.lookup(&cloud.header.frame_id, &self.planning_frame) {
            Some(p) => Ok(Job {
                clouds: vec![(cloud, p)],
                received,
            }),
            None => Err(Refusal::NoTransform {
                frame: cloud.header.frame_id.clone(),
                target: self.planning_frame.clone(),
            }),
        }
    }
}
