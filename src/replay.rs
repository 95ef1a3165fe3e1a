//! Replaying a bag through the pipeline without DDS: transforms from `/tf_static` and `/tf`,
//! clouds paired by stamp, each pair planned; every input message is carried to the output
//! untouched, with the plans, markers and labelled clouds added.

use crate::bag::{BagError, BagMessage, BagWriter};
use crate::config::PlannerConfig;
use crate::msgs::sensor_msgs::msg::PointCloud2;
use crate::msgs::tf2_msgs::msg::TFMessage;
use crate::msgs::{decode, RosMessage};
use crate::pairing::{Pairer, Push};
use crate::pipeline::{plan_pair, PairOutput};
use crate::segmentation::SegmentationParams;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub view_topics: Vec<String>,
    pub planning_frame: String,
    /// Largest stamp difference between the clouds of a pair, s.
    pub pair_tolerance: f64,
    pub max_points: u64,
    /// Output topics are `<prefix>/grasp_plan`, `<prefix>/markers`, `<prefix>/labels/<view>`.
    pub output_prefix: String,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            view_topics: vec![
                "/striper/view_a/points".into(),
                "/striper/view_b/points".into(),
            ],
            planning_frame: "world".into(),
            pair_tolerance: 0.05,
            max_points: 1 << 20,
            output_prefix: "/preshape".into(),
        }
    }
}

/// A transform [`TfBuffer::add`] left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct RefusedTransform {
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    /// x, y, z, w as in the message.
    pub rotation: [f64; 4],
}

impl std::fmt::Display for RefusedTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let ([x, y, z], [qx, qy, qz, qw]) = (self.translation, self.rotation);
        write!(
            f,
            "transform {} -> {} refused: translation ({x}, {y}, {z}), rotation (x y z w) \
             ({qx}, {qy}, {qz}, {qw}) is not a pose",
            self.parent, self.child
        )
    }
}

/// Transforms child → parent, latest wins.
#[derive(Default)]
pub struct TfBuffer {
    parent: HashMap<String, (String, Isometry3<f64>)>,
}

impl TfBuffer {
    /// Takes the message's transforms. Those that are not a pose (a non-finite number, or a
    /// rotation quaternion that is not unit) are left out, and a reason for each is returned:
    /// planning with them would give NaN patches and no grasp. tf2 ignores the same ones.
    pub fn add(&mut self, m: &TFMessage) -> Vec<RefusedTransform> {
        let mut refused = Vec::new();
        for t in &m.transforms {
            let (tr, q) = (&t.transform.translation, &t.transform.rotation);
            let strip = |s: &str| s.trim_start_matches('/').to_string();
            let (parent, child) = (strip(&t.header.frame_id), strip(&t.child_frame_id));
            let quat = Quaternion::new(q.w, q.x, q.y, q.z);
            let finite = [tr.x, tr.y, tr.z, q.w, q.x, q.y, q.z]
                .iter()
                .all(|v| v.is_finite());
            // tf2's BufferCore::setTransform tolerance: |q·q − 1| < 0.01 (TF_NAN_INPUT and
            // TF_DENORMALIZED_QUATERNION there).
            if !finite || (quat.norm_squared() - 1.0).abs() >= 0.01 {
                refused.push(RefusedTransform {
                    parent,
                    child,
                    translation: [tr.x, tr.y, tr.z],
                    rotation: [q.x, q.y, q.z, q.w],
                });
                continue;
            }
            let iso = Isometry3::from_parts(
                Translation3::new(tr.x, tr.y, tr.z),
                UnitQuaternion::from_quaternion(quat),
            );
            self.parent.insert(child, (parent, iso));
        }
        refused
    }

    /// The pose of `frame` in `target` (T_target_frame), following parents.
    pub fn lookup(&self, frame: &str, target: &str) -> Option<Isometry3<f64>> {
        let (mut f, mut acc) = (
            frame.trim_start_matches('/').to_string(),
            Isometry3::identity(),
        );
        for _ in 0..32 {
            if f == target {
                return Some(acc);
            }
            let (p, iso) = self.parent.get(&f)?;
            acc = iso * acc;
            f = p.clone();
        }
        None
    }
}

#[derive(Debug, Default)]
pub struct ReplayStats {
    pub messages: usize,
    pub pairs: usize,
    /// Reason → count of clouds or pairs not planned.
    pub rejected: BTreeMap<String, usize>,
    /// Why reading stopped before the end of the bag (a truncated or corrupt file); what came
    /// before was replayed.
    pub stopped: Option<String>,
}

fn view_name(topic: &str) -> String {
    topic
        .trim_matches('/')
        .split('/')
        .rev()
        .find(|s| *s != "points")
        .unwrap_or("view")
        .to_string()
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
    let mut tf = TfBuffer::default();
    let mut pairer = Pairer::new(opts.view_topics.len(), opts.pair_tolerance, opts.max_points);
    let reject =
        |stats: &mut ReplayStats, why: String| *stats.rejected.entry(why).or_default() += 1;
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
        if m.topic == "/tf_static" || m.topic == "/tf" {
            match decode::<TFMessage>(&m.data) {
                Ok(t) => {
                    for why in tf.add(&t) {
                        reject(&mut stats, format!("{}: {why}", m.topic));
                    }
                }
                Err(e) => reject(
                    &mut stats,
                    format!("{}: undecodable TFMessage ({e})", m.topic),
                ),
            }
            continue;
        }
        let Some(v) = opts.view_topics.iter().position(|t| *t == m.topic) else {
            continue;
        };
        if m.schema_name != <PointCloud2 as RosMessage>::TYPE_NAME {
            reject(
                &mut stats,
                format!(
                    "{}: not sensor_msgs/msg/PointCloud2 but {}",
                    m.topic, m.schema_name
                ),
            );
            continue;
        }
        let cloud: PointCloud2 = match decode(&m.data) {
            Ok(c) => c,
            Err(e) => {
                reject(
                    &mut stats,
                    format!("{}: undecodable PointCloud2 ({e})", m.topic),
                );
                continue;
            }
        };
        let pair = match pairer.push(v, cloud, m.log_time) {
            Push::Waiting => continue,
            Push::Rejected(why) => {
                reject(&mut stats, format!("{}: {why}", m.topic));
                continue;
            }
            Push::Pair(p) => p,
        };
        let mut with_pose = Vec::new();
        for (c, _) in &pair {
            match tf.lookup(&c.header.frame_id, &opts.planning_frame) {
                Some(p) => with_pose.push((c, p)),
                None => {
                    reject(
                        &mut stats,
                        format!(
                            "no transform from {} to {}",
                            c.header.frame_id, opts.planning_frame
                        ),
                    );
                }
            }
        }
        if with_pose.len() < pair.len() || with_pose.is_empty() {
            continue;
        }
        let log_time = pair.iter().map(|(_, t)| *t).max().unwrap();
        match plan_pair(&with_pose, &opts.planning_frame, cfg, seg, opts.max_points) {
            Ok(res) => {
                stats.pairs += 1;
                if let Some(o) = out.as_deref_mut() {
                    o.write(
                        &format!("{}/grasp_plan", opts.output_prefix),
                        log_time,
                        &res.grasp_plan,
                    )?;
                    o.write(
                        &format!("{}/markers", opts.output_prefix),
                        log_time,
                        &res.markers,
                    )?;
                    for (topic, l) in opts.view_topics.iter().zip(&res.labels) {
                        o.write(
                            &format!("{}/labels/{}", opts.output_prefix, view_name(topic)),
                            log_time,
                            l,
                        )?;
                    }
                }
                on_pair(&res, log_time);
            }
            Err(e) => reject(&mut stats, format!("pair not planned: {e}")),
        }
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::geometry_msgs::msg::{Quaternion as Q, Transform, TransformStamped, Vector3};
    use crate::msgs::std_msgs::msg::Header;

    fn tf(parent: &str, child: &str, t: [f64; 3], q_xyzw: [f64; 4]) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Default::default()
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 {
                    x: t[0],
                    y: t[1],
                    z: t[2],
                },
                rotation: Q {
                    x: q_xyzw[0],
                    y: q_xyzw[1],
                    z: q_xyzw[2],
                    w: q_xyzw[3],
                },
            },
        }
    }

    #[test]
    fn transforms_that_are_not_poses_are_refused_with_reasons_and_chains_compose() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mut b = TfBuffer::default();
        let refused = b.add(&TFMessage {
            transforms: vec![
                // base in world: 90° about z, then up 1 m.
                tf("world", "/base", [0.0, 0.0, 1.0], [0.0, 0.0, h, h]),
                // sensor in base: 0.5 m along base x; |q|² = 1.008, inside tf2's tolerance.
                tf("base", "sensor", [0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.004]),
                tf("world", "zero", [0.0; 3], [0.0; 4]),
                tf("world", "nan", [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
                tf("world", "long", [0.0; 3], [0.0, 0.0, 0.0, 1.02]),
            ],
        });
        assert_eq!(refused.len(), 3, "{refused:?}");
        for (why, frame) in refused.iter().zip(["zero", "nan", "long"]) {
            assert_eq!((why.parent.as_str(), why.child.as_str()), ("world", frame));
            assert!(
                why.to_string()
                    .starts_with(&format!("transform world -> {frame} refused")),
                "{why}"
            );
            assert!(b.lookup(frame, "world").is_none());
        }
        // The sensor origin: base x is world y, so (0, 0.5, 1) in the world, by hand.
        let p = b.lookup("sensor", "world").unwrap() * nalgebra::Point3::origin();
        assert!(
            (p - nalgebra::Point3::new(0.0, 0.5, 1.0)).norm() < 1e-12,
            "{p}"
        );
        // The near-unit quaternion was normalised: sensor x is world y.
        let x = b.lookup("sensor", "world").unwrap() * nalgebra::Vector3::x();
        assert!((x - nalgebra::Vector3::y()).norm() < 1e-12, "{x}");
    }
}
