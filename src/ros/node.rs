//! The ROS 2 node (shell): subscribes to the views' clouds and to `/tf_static` and `/tf`, runs
//! a [`Session`] over them, plans each pair on a worker thread, and publishes `~/grasp_plan`,
//! `~/markers` and `~/labels/<view>`. While the worker is busy a newer pair replaces the waiting
//! one (counted), so memory stays bounded: one pair planning, at most one waiting.

use crate::config::PlannerConfig;
use crate::ros::args::{self, RosArgs};
use crate::ros::msgs::preshape_msgs::msg::GraspPlan;
use crate::ros::msgs::sensor_msgs::msg::{JointState, PointCloud2};
use crate::ros::msgs::tf2_msgs::msg::TFMessage;
use crate::ros::msgs::visualization_msgs::msg::MarkerArray;
use crate::ros::params::{configure, declared_parameters, NodeParams};
use crate::ros::session::{view_name, Arrival, Job, Refusal, Session};
use crate::ros::tf::RefusedTransform;
use crate::ros::{convert, dds, qos, PairOutput, RosError};
use ros2_client::{NodeName, NodeOptions, Publisher, Subscription};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Condvar, Mutex};

/// Runs the node until SIGINT or SIGTERM.
pub fn run(ros: &RosArgs) -> Result<(), RosError> {
    let (name, ns, params) = configure(ros, "preshape")?;
    let mut node = ros_node(&ns, &name, &params)?;
    let resolve = |t: &str| args::resolve(t, &ns, &name, &ros.remaps);
    let io = Endpoints::new(&mut node, &params, &resolve)?;
    eprintln!(
        "[preshape] node {ns}{}{name} on DDS; clouds {:?} -> {}, {}",
        if ns.ends_with('/') { "" } else { "/" },
        io.cloud_topics,
        resolve("~/grasp_plan"),
        resolve("~/markers"),
    );
    let (worker, results) = Worker::spawn(params.clone());
    let rt = dds::runtime(2)?;
    let result = rt.block_on(serve(node, &io, &params, &worker, results));
    worker.stop();
    eprintln!("[preshape] shut down");
    result
}

/// The node with rosout and the parameter services. Parameters are fixed while it runs: the
/// validator accepts only the values the node started with.
fn ros_node(ns: &str, name: &str, params: &NodeParams) -> Result<ros2_client::Node, RosError> {
    let declared = declared_parameters(params);
    let fixed = declared.clone();
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(true)
        .parameter_validator(Box::new(move |n: &str, v: &ros2_client::ParameterValue| {
            if fixed.iter().any(|(fname, fv)| fname == n && fv == v) {
                Ok(())
            } else {
                Err(format!(
                    "{n} is fixed while the node runs: restart it with -p {n}:=VALUE"
                ))
            }
        }));
    for (n, v) in declared {
        options = options.declare_parameter(&n, v);
    }
    let node_name = NodeName::new(ns, name).map_err(|e| RosError::dds("node name", e))?;
    dds::context()?
        .new_node(node_name, options)
        .map_err(|e| RosError::dds("node", e))
}

/// Every topic the node subscribes to and publishes on.
struct Endpoints {
    cloud_topics: Vec<String>,
    clouds: Vec<Subscription<PointCloud2>>,
    tf_static: Subscription<TFMessage>,
    tf: Subscription<TFMessage>,
    plan: Publisher<GraspPlan>,
    markers: Publisher<MarkerArray>,
    labels: Vec<Publisher<PointCloud2>>,
    /// `~/best_grasp/joint_states`, when `publish_best_grasp_joints`.
    best_joints: Option<Publisher<JointState>>,
    /// `/tf` and the frame name, when `publish_best_grasp_tf`.
    best_tf: Option<(Publisher<TFMessage>, String)>,
}

impl Endpoints {
    fn new(
        node: &mut ros2_client::Node,
        params: &NodeParams,
        resolve: &dyn Fn(&str) -> String,
    ) -> Result<Self, RosError> {
        let cloud_topics: Vec<String> = params.cloud_topics.iter().map(|t| resolve(t)).collect();
        let mut clouds = Vec::new();
        for t in &cloud_topics {
            clouds.push(dds::subscribe(node, t, qos::clouds())?);
        }
        let mut labels = Vec::new();
        for t in &params.cloud_topics {
            let topic = resolve(&format!("~/labels/{}", view_name(t)));
            labels.push(dds::publisher(node, &topic, qos::clouds())?);
        }
        Ok(Endpoints {
            tf_static: dds::subscribe(node, "/tf_static", qos::latched())?,
            tf: dds::subscribe(node, "/tf", qos::transforms())?,
            plan: dds::publisher(node, &resolve("~/grasp_plan"), qos::plans())?,
            markers: dds::publisher(node, &resolve("~/markers"), qos::plans())?,
            best_joints: match params.publish_best_grasp_joints {
                true => Some(dds::publisher(
                    node,
                    &resolve("~/best_grasp/joint_states"),
                    qos::plans(),
                )?),
                false => None,
            },
            best_tf: match params.publish_best_grasp_tf {
                true => Some((
                    dds::publisher(node, "/tf", qos::transforms())?,
                    params.best_grasp_frame.clone(),
                )),
                false => None,
            },
            cloud_topics,
            clouds,
            labels,
        })
    }

    fn publish(&self, out: PairOutput) {
        // The best grasp's hand for RViz: its preshape and wrist, stamped as its plan.
        if let Some(g) = out.plan.grasps.first() {
            let header = &out.grasp_plan.header;
            if let Some(p) = &self.best_joints {
                let _ = p.publish(convert::preshape_joint_state(g, header));
            }
            if let Some((p, frame)) = &self.best_tf {
                let _ = p.publish(convert::wrist_transform(g, header, frame));
            }
        }
        // A subscriber that went away is no reason to stop serving the others.
        let _ = self.plan.publish(out.grasp_plan);
        let _ = self.markers.publish(out.markers);
        for (p, l) in self.labels.iter().zip(out.labels) {
            let _ = p.publish(l);
        }
    }
}

/// The worker thread's one slot: the pair waiting to be planned; a newer pair replaces it.
#[derive(Default)]
struct Slot {
    pending: Option<Job>,
    replaced: u64,
    stop: bool,
}

type PairResult = Result<PairOutput, String>;

/// Segmentation and planning off the DDS event loop, one pair at a time.
struct Worker {
    slot: Arc<(Mutex<Slot>, Condvar)>,
    thread: std::thread::JoinHandle<()>,
}

impl Worker {
    fn spawn(params: NodeParams) -> (Self, tokio::sync::mpsc::Receiver<PairResult>) {
        let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
        let (tx, rx) = tokio::sync::mpsc::channel::<PairResult>(4);
        let shared = slot.clone();
        let cfg: PlannerConfig = params.planner_config();
        let thread = std::thread::spawn(move || {
            while let Some(job) = Self::next(&shared) {
                let res = job
                    .plan(
                        &params.planning_frame,
                        &cfg,
                        &params.segmentation,
                        params.max_points,
                    )
                    .map_err(|e| e.to_string());
                if tx.blocking_send(res).is_err() {
                    return;
                }
            }
        });
        (Worker { slot, thread }, rx)
    }

    /// The next pair to plan, or `None` once stopped.
    fn next(slot: &(Mutex<Slot>, Condvar)) -> Option<Job> {
        let (m, cv) = slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        while s.pending.is_none() && !s.stop {
            s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
        }
        if s.stop {
            None
        } else {
            s.pending.take()
        }
    }

    /// Hands a pair to the worker; returns how many waiting pairs have been replaced so far when
    /// this one replaced another.
    fn offer(&self, job: Job) -> Option<u64> {
        let (m, cv) = &*self.slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        let replaced = s.pending.replace(job).is_some();
        if replaced {
            s.replaced += 1;
        }
        cv.notify_one();
        replaced.then_some(s.replaced)
    }

    fn stop(self) {
        let (m, cv) = &*self.slot;
        m.lock().unwrap_or_else(|p| p.into_inner()).stop = true;
        cv.notify_all();
        let _ = self.thread.join();
    }
}

/// The refusals whose transform (parent, child) has not been refused before: /tf may repeat a
/// bad transform at 100 Hz, and the log should say so once.
/// The refused transforms not logged before (each pair of frames once), up to
/// `MAX_WARNED_TRANSFORMS` pairs: a flood of new names is then counted, not logged.
fn first_refusals(
    warned: &mut HashSet<(String, String)>,
    refused: Vec<RefusedTransform>,
) -> Vec<RefusedTransform> {
    refused
        .into_iter()
        .filter(|r| {
            warned.len() < MAX_WARNED_TRANSFORMS
                && warned.insert((r.parent.clone(), r.child.clone()))
        })
        .collect()
}

/// How many refused transforms are logged one by one.
const MAX_WARNED_TRANSFORMS: usize = 100;

/// The event loop: transforms and clouds into the session, pairs to the worker, results out.
async fn serve(
    mut node: ros2_client::Node,
    io: &Endpoints,
    params: &NodeParams,
    worker: &Worker,
    mut results: tokio::sync::mpsc::Receiver<PairResult>,
) -> Result<(), RosError> {
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let spin = tokio::spawn(spinner.spin());
    // Logs go to the terminal and to /rosout.
    macro_rules! say {
        ($lvl:ident, $($arg:tt)+) => {{
            let text = format!($($arg)+);
            eprintln!("[preshape] {text}");
            ros2_client::rosout!(node, ros2_client::ros2::LogLevel::$lvl, "{}", text);
        }};
    }
    let mut session = Session::new(&params.session());
    let mut tf_warned = HashSet::new();
    let mut limit = LogLimit::default();
    // A line of kind `key` at most once a second, saying how many like it were not logged.
    let mut once_a_second = |key: &'static str| {
        limit.allow(key, std::time::Instant::now()).map(|n| {
            if n > 0 {
                format!(" ({n} more like it since the last line)")
            } else {
                String::new()
            }
        })
    };
    let (mut pairs, mut rejected, mut published) = (0u64, 0u64, 0u64);
    let mut sigterm = dds::sigterm()?;
    loop {
        let take_any = async {
            // Whichever view's cloud arrives first.
            let futs: Vec<_> = (0..io.clouds.len())
                .map(|i| Box::pin(async move { (i, io.clouds[i].async_take().await) }))
                .collect();
            select_all(futs).await
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => break,
            _ = sigterm.recv() => break,
            m = io.tf_static.async_take() => if let Ok((m, _)) = m {
                for why in first_refusals(&mut tf_warned, session.add_transforms(&m)) {
                    say!(Warn, "/tf_static: {why} (each pair of frames logged once, the first 100 pairs)");
                }
            },
            m = io.tf.async_take() => if let Ok((m, _)) = m {
                for why in first_refusals(&mut tf_warned, session.add_transforms(&m)) {
                    say!(Warn, "/tf: {why} (each pair of frames logged once, the first 100 pairs)");
                }
            },
            (view, m) = take_any => {
                let Ok((cloud, _)) = m else { continue };
                let frame = cloud.header.frame_id.clone();
                let arrival = session.add_cloud(view, cloud, wall_ns());
                for (from, to) in session.take_time_jumps() {
                    say!(Warn, "time jumped back from {:.3} s to {:.3} s: pairing state cleared, as tf2 clears its buffer", from as f64 * 1e-9, to as f64 * 1e-9);
                }
                match arrival {
                    Arrival::Waiting => {}
                    Arrival::Refused(why) => for w in why {
                        rejected += 1;
                        let Some(more) = once_a_second("refused") else { continue };
                        match w {
                            Refusal::Cloud(c) => say!(Warn, "{} ({frame}): {c} [{rejected} rejected]{more}", io.cloud_topics[view]),
                            other => say!(Warn, "{other} yet [{rejected} rejected]{more}"),
                        }
                    },
                    Arrival::Job(job) => {
                        pairs += 1;
                        if let Some(n) = worker.offer(job) {
                            if let Some(more) = once_a_second("replaced") {
                                say!(Info, "worker busy: a newer pair replaced the waiting one [{n} replaced]{more}");
                            }
                        }
                    }
                }
            }
            r = results.recv() => match r {
                Some(Ok(out)) => {
                    published += 1;
                    let n = out.grasp_plan.grasps.len();
                    io.publish(out);
                    if let Some(more) = once_a_second("plan") {
                        say!(Info, "plan {published} of {pairs} pairs: {n} grasps{more}");
                    }
                }
                Some(Err(e)) => {
                    rejected += 1;
                    if let Some(more) = once_a_second("not planned") {
                        say!(Warn, "pair not planned: {e}{more}");
                    }
                }
                None => break,
            },
        }
    }
    node.stop_spinner();
    let _ = spin.await;
    Ok(())
}

/// At most one log line a second of each kind, counting those left out: a flood of bad clouds
/// or a fast camera must not flood the terminal and `/rosout` (rclcpp's `*_THROTTLE`).
#[derive(Default)]
struct LogLimit {
    kinds: HashMap<&'static str, (std::time::Instant, u64)>,
}

impl LogLimit {
    /// Whether a line of `kind` may go out at `now`, with how many were left out since the last.
    fn allow(&mut self, kind: &'static str, now: std::time::Instant) -> Option<u64> {
        match self.kinds.get_mut(kind) {
            Some((last, skipped)) if now.duration_since(*last).as_secs_f64() < 1.0 => {
                *skipped += 1;
                None
            }
            Some((last, skipped)) => {
                *last = now;
                Some(std::mem::take(skipped))
            }
            None => {
                self.kinds.insert(kind, (now, 0));
                Some(0)
            }
        }
    }
}

/// The first of several futures to finish (a small select_all, to avoid another dependency).
async fn select_all<F: std::future::Future + Unpin>(mut futs: Vec<F>) -> F::Output {
    std::future::poll_fn(move |cx| {
        for f in futs.iter_mut() {
            if let std::task::Poll::Ready(v) = std::pin::Pin::new(f).poll(cx) {
                return std::task::Poll::Ready(v);
            }
        }
        std::task::Poll::Pending
    })
    .await
}

/// The wall clock, ns since the epoch (0 before 1970): what a cloud's stamp is checked against.
fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn log_lines_of_a_kind_are_limited_to_one_a_second_with_a_count() {
        let mut l = LogLimit::default();
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        assert_eq!(l.allow("refused", at(0)), Some(0));
        assert_eq!(l.allow("refused", at(10)), None);
        assert_eq!(l.allow("refused", at(999)), None);
        // Another kind is not held back by the first.
        assert_eq!(l.allow("plan", at(500)), Some(0));
        assert_eq!(l.allow("refused", at(1000)), Some(2));
        assert_eq!(l.allow("refused", at(1500)), None);
        assert_eq!(l.allow("refused", at(2100)), Some(1));
    }
}
