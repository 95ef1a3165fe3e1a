//! Replaying a bag through the pipeline without DDS: the same [`Session`] as the node
//! (transforms, pairing by stamp, the job per pair); every input message is carried to the
//! output untouched, with the plans, markers and labelled clouds added.

use crate::bag::{BagError, BagMessage, BagWriter};
use crate::session::PairOutput;
use crate::session::{view_name, Arrival, Job, Refusal, Session, SessionConfig};
use crate::wire::moveit::{self, GraspExport};
use crate::wire::msgs::sensor_msgs::msg::PointCloud2;
use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use crate::wire::msgs::{decode, RosMessage};
use preshape_core::config::PlannerConfig;
use preshape_core::segmentation::SegmentationParams;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// What to replay and where the results go.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Topics, planning frame, pairing tolerance and size limit, as the node has them.
    pub session: SessionConfig,
    /// Output topics are `<prefix>/grasp_plan`, `<prefix>/grasps`, `<prefix>/markers`,
    /// `<prefix>/labels/<view>`.
    pub output_prefix: String,
    /// What each moveit_msgs/Grasp on `<prefix>/grasps` says beyond the plan.
    pub grasp_export: GraspExport,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            session: SessionConfig::default(),
            output_prefix: "/preshape".into(),
            grasp_export: GraspExport::default(),
        }
    }
}

/// What a replay did.
#[derive(Debug, Default)]
pub struct ReplayStats {
    /// Messages read.
    pub messages: usize,
    /// Pairs planned.
    pub pairs: usize,
    /// Reason → count of clouds or pairs not planned.
    pub rejected: BTreeMap<String, usize>,
    /// Why reading stopped before the end of the bag (a truncated or corrupt file); what came
    /// before was replayed.
    pub stopped: Option<String>,
    /// Times the clouds' stamps jumped back (a bag of several recordings, a simulator reset):
    /// each cleared the pairing state.
    pub time_jumps: usize,
}

impl ReplayStats {
    fn reject(&mut self, why: String) {
        *self.rejected.entry(why).or_default() += 1;
    }
}

/// Replays `msgs`; calls `on_pair` for each planned pair (with the pair's log time, ns).
pub fn replay<W: Write + Seek>(
    msgs: &[BagMessage],
    opts: &ReplayOptions,
    cfg: &PlannerConfig,
    seg: &SegmentationParams,
    out: Option<&mut BagWriter<W>>,
    on_pair: impl FnMut(&PairOutput, u64),
    progress: impl FnMut(usize),
) -> Result<ReplayStats, BagError> {
    replay_stream(msgs.iter().map(Ok), opts, cfg, seg, out, on_pair, progress)
}

/// [`replay`] over messages as a bag reader yields them ([`crate::bag::BagReader::messages`]),
/// one at a time. A read error ends the replay with what came before it replayed, and the error
/// in [`ReplayStats::stopped`]; errors writing `out` are returned.
pub fn replay_stream<W: Write + Seek, M: std::borrow::Borrow<BagMessage>>(
    msgs: impl IntoIterator<Item = Result<M, BagError>>,
    opts: &ReplayOptions,
    cfg: &PlannerConfig,
    seg: &SegmentationParams,
    mut out: Option<&mut BagWriter<W>>,
    mut on_pair: impl FnMut(&PairOutput, u64),
    mut progress: impl FnMut(usize),
) -> Result<ReplayStats, BagError> {
    let mut stats = ReplayStats::default();
    let topics = &opts.session.cloud_topics;
    let frame = &opts.session.planning_frame;
    let mut session = Session::new(&opts.session);
    for (i, m) in msgs.into_iter().enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                stats.stopped = Some(e.to_string());
                break;
            }
        };
        let m: &BagMessage = m.borrow();
        progress(i);
        stats.messages += 1;
        if let Some(o) = out.as_deref_mut() {
            o.write_raw(m)?;
        }
        let arrival = if m.topic == "/tf_static" || m.topic == "/tf" {
            add_transforms(&mut session, m, &mut stats);
            session.take_placed(m.log_time)
        } else if let Some(v) = topics.iter().position(|t| *t == m.topic) {
            let Some(cloud) = cloud_of(m, &mut stats) else {
                continue;
            };
            let arrival = session.add_cloud(v, cloud, m.log_time);
            stats.time_jumps += session.take_time_jumps().len();
            Some(arrival)
        } else {
            None
        };
        let Some(job) = arrival.and_then(|a| job_of(a, &m.topic, &mut stats)) else {
            continue;
        };
        match job.plan(frame, cfg, seg, opts.session.max_points) {
            Ok(res) => {
                stats.pairs += 1;
                if let Some(o) = out.as_deref_mut() {
                    // A pair placed late goes out when its transforms came, not before.
                    write_outputs(o, opts, job.received.max(m.log_time), &res)?;
                }
                on_pair(&res, job.received);
            }
            Err(e) => stats.reject(format!("pair not planned: {e}")),
        }
    }
    for why in session.abandon() {
        stats.reject(why.to_string());
    }
    Ok(stats)
}

/// A `/tf` or `/tf_static` message into the session, refusals counted.
fn add_transforms(session: &mut Session, m: &BagMessage, stats: &mut ReplayStats) {
    match decode::<TFMessage>(&m.data) {
        Ok(t) => {
            for why in session.add_transforms(&t, m.log_time, m.topic == "/tf_static") {
                stats.reject(format!("{}: {why}", m.topic));
            }
        }
        Err(e) => stats.reject(format!("{}: undecodable TFMessage ({e})", m.topic)),
    }
}

/// The job an arrival brings, or `None` with its refusals counted (`topic`: the message's).
fn job_of(arrival: Arrival, topic: &str, stats: &mut ReplayStats) -> Option<Job> {
    match arrival {
        Arrival::Waiting => None,
        Arrival::Refused(why) => {
            for w in why {
                match w {
                    Refusal::Cloud(c) => stats.reject(format!("{topic}: {c}")),
                    other => stats.reject(other.to_string()),
                }
            }
            None
        }
        Arrival::Job(job) => Some(job),
    }
}

/// The message as a PointCloud2, or `None` with the reason counted.
fn cloud_of(m: &BagMessage, stats: &mut ReplayStats) -> Option<PointCloud2> {
    if m.schema_name != <PointCloud2 as RosMessage>::TYPE_NAME {
        stats.reject(format!(
            "{}: not sensor_msgs/msg/PointCloud2 but {}",
            m.topic, m.schema_name
        ));
        return None;
    }
    match decode(&m.data) {
        Ok(c) => Some(c),
        Err(e) => {
            stats.reject(format!("{}: undecodable PointCloud2 ({e})", m.topic));
            None
        }
    }
}

/// A pair's plan, markers and labelled clouds, at the pair's log time.
fn write_outputs<W: Write + Seek>(
    o: &mut BagWriter<W>,
    opts: &ReplayOptions,
    log_time: u64,
    res: &PairOutput,
) -> Result<(), BagError> {
    let (prefix, topics) = (&opts.output_prefix, &opts.session.cloud_topics);
    o.write(&format!("{prefix}/grasp_plan"), log_time, &res.grasp_plan)?;
    let grasps = moveit::grasp_list(&res.grasp_plan, &opts.grasp_export);
    o.write(&format!("{prefix}/grasps"), log_time, &grasps)?;
    o.write(&format!("{prefix}/markers"), log_time, &res.markers)?;
    for (topic, l) in topics.iter().zip(&res.labels) {
        o.write(
            &format!("{prefix}/labels/{}", view_name(topic)),
            log_time,
            l,
        )?;
    }
    Ok(())
}
