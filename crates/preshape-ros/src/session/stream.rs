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
/// How long a pair whose frames do not reach the planning frame yet waits for the transforms,
/// ns of receive time. A driver's `/tf_static` can arrive after its first images (DDS orders
/// samples per topic, not across topics); tf2's message filters hold messages likewise.
pub const TRANSFORM_WAIT: u64 = 1_000_000_000;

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
    /// The last pair whose transforms had not all arrived, with its receive time: at most one,
    /// so what waits is bounded by one pair of `max_points` clouds.
    unplaced: Option<(Vec<PointCloud2>, u64)>,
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
            unplaced: None,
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

    /// Forgets the `/tf` transforms (not the static ones), as tf2 does when the clock jumps
    /// back.
    pub fn clear_dynamic_transforms(&mut self) {
        self.tf.clear_dynamic();
    }

    /// The jumps back in time since the last call, (last pair's stamp, new cloud's) ns: each
    /// cleared the pairing state. The node logs them; replay reports them.
    pub fn take_time_jumps(&mut self) -> Vec<(i64, i64)> {
        self.pairer.take_jumps()
    }

    /// Takes view `view`'s cloud, received at `received` (ns since the epoch; the bag's log
    /// time in replay; 0: unknown). A pair whose transforms have not all arrived waits for
    /// them ([`Session::take_placed`]); a newer such pair refuses the one waiting.
    pub fn add_cloud(&mut self, view: usize, cloud: PointCloud2, received: u64) -> Arrival {
        let pair = match self.pairer.push(view, cloud, received) {
            Push::Waiting => return Arrival::Waiting,
            Push::Rejected(why) => return Arrival::Refused(vec![Refusal::Cloud(why)]),
            Push::Pair(p) => p,
        };
        let received = pair.iter().map(|(_, t)| *t).max().unwrap_or(0);
        let clouds: Vec<_> = pair.into_iter().map(|(c, _)| c).collect();
        if clouds.is_empty() {
            return Arrival::Refused(Vec::new());
        }
        match self.place(clouds, received) {
            Ok(job) => Arrival::Job(job),
            Err(clouds) => {
                let replaced = self.abandon();
                self.unplaced = Some((clouds, received));
                match replaced.is_empty() {
                    true => Arrival::Waiting,
                    false => Arrival::Refused(replaced),
                }
            }
        }
    }

    /// The waiting pair, once the transforms that place it have arrived (a job), or once it
    /// has waited [`TRANSFORM_WAIT`] by `now` (refused); `None` while it still waits or when
    /// none does. Call it after transforms arrive and now and then.
    pub fn take_placed(&mut self, now: u64) -> Option<Arrival> {
        let (clouds, received) = self.unplaced.take()?;
        match self.place(clouds, received) {
            Ok(job) => Some(Arrival::Job(job)),
            Err(clouds) if now >= received.saturating_add(TRANSFORM_WAIT) => {
                Some(Arrival::Refused(self.no_transform(&clouds)))
            }
            Err(clouds) => {
                self.unplaced = Some((clouds, received));
                None
            }
        }
    }

    /// Gives up the waiting pair (at the end of a stream): why each of its clouds was not
    /// placed; empty when none waits.
    pub fn abandon(&mut self) -> Vec<Refusal> {
        match self.unplaced.take() {
            Some((clouds, _)) => self.no_transform(&clouds),
            None => Vec::new(),
        }
    }

    /// The pair with each cloud's pose in the planning frame, or the clouds back when a frame
    /// does not reach it yet.
    fn place(&self, clouds: Vec<PointCloud2>, received: u64) -> Result<Job, Vec<PointCloud2>> {
        let poses: Option<Vec<_>> = clouds
            .iter()
            .map(|c| self.tf.lookup(&c.header.frame_id, &self.planning_frame))
            .collect();
        match poses {
            Some(p) if !clouds.is_empty() => Ok(Job {
                clouds: clouds.into_iter().zip(p).collect(),
                received,
            }),
            _ => Err(clouds),
        }
    }

    fn no_transform(&self, clouds: &[PointCloud2]) -> Vec<Refusal> {
        let unplaced = clouds.iter().filter(|c| {
            self.tf
                .lookup(&c.header.frame_id, &self.planning_frame)
                .is_none()
        });
        unplaced
            .map(|c| Refusal::NoTransform {
                frame: c.header.frame_id.clone(),
                target: self.planning_frame.clone(),
            })
            .collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::builtin_interfaces::msg::Time;
    use crate::wire::msgs::geometry_msgs::msg::{Quaternion, TransformStamped};
    use crate::wire::msgs::std_msgs::msg::Header;
    use crate::wire::pointcloud;

    fn cloud(frame: &str, t: f64) -> PointCloud2 {
        let h = Header {
            stamp: Time::from_secs(t),
            frame_id: frame.into(),
        };
        pointcloud::build(h, 1, 1, &[[0.0, 0.0, 0.3]], &[0])
    }

    /// `frame` 1 m above `world`.
    fn placed(frame: &str) -> TFMessage {
        let mut t = TransformStamped {
            child_frame_id: frame.into(),
            ..Default::default()
        };
        t.header.frame_id = "world".into();
        t.transform.translation.z = 1.0;
        t.transform.rotation = Quaternion {
            w: 1.0,
            ..Default::default()
        };
        TFMessage {
            transforms: vec![t],
        }
    }

    fn one_view() -> Session {
        Session::new(&SessionConfig {
            cloud_topics: vec!["/cam/points".into()],
            ..Default::default()
        })
    }

    const S: u64 = 1_000_000_000;

    #[test]
    fn a_pair_waits_for_transforms_that_come_after_it() {
        let mut s = one_view();
        assert!(matches!(
            s.add_cloud(0, cloud("cam", 10.0), 10 * S),
            Arrival::Waiting
        ));
        assert!(s.take_placed(10 * S + 1).is_none(), "still waiting");
        s.add_transforms(&placed("cam"), 10 * S + 2, true);
        let Some(Arrival::Job(job)) = s.take_placed(10 * S + 2) else {
            panic!("the pair is placed once its transform has come");
        };
        assert_eq!(job.received, 10 * S);
        assert!((job.clouds[0].1.translation.z - 1.0).abs() < 1e-12);
        assert!(s.take_placed(20 * S).is_none() && s.abandon().is_empty());
    }

    #[test]
    fn a_waiting_pair_is_refused_when_it_waited_too_long_or_a_newer_one_comes() {
        let mut s = one_view();
        let _ = s.add_cloud(0, cloud("cam", 10.0), 10 * S);
        assert!(s.take_placed(10 * S + TRANSFORM_WAIT - 1).is_none());
        let Some(Arrival::Refused(why)) = s.take_placed(10 * S + TRANSFORM_WAIT) else {
            panic!("refused after TRANSFORM_WAIT");
        };
        assert_eq!(why[0].to_string(), "no transform from cam to world");
        // A newer unplaced pair refuses the one waiting, and is itself given up at the end.
        let _ = s.add_cloud(0, cloud("cam", 12.0), 12 * S);
        let Arrival::Refused(why) = s.add_cloud(0, cloud("other", 12.1), 12 * S + S / 10) else {
            panic!("the older waiting pair is refused");
        };
        assert_eq!(why.len(), 1);
        assert_eq!(
            s.abandon()[0].to_string(),
            "no transform from other to world"
        );
        // A placed frame is not waited for.
        s.add_transforms(&placed("cam"), 13 * S, true);
        assert!(matches!(
            s.add_cloud(0, cloud("cam", 13.0), 13 * S),
            Arrival::Job(_)
        ));
    }
}
