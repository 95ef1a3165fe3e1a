//! The ROS 2 node (shell): subscribes to the views' clouds and to `/tf_static` and `/tf`, runs
//! a [`Session`] over them, plans on a [`Worker`] thread, and publishes `~/grasp_plan`,
//! `~/grasps` (moveit_msgs/Grasp), `~/markers` and `~/labels/<view>`. It serves planning on
//! request: the `~/plan_grasps` service (moveit_msgs/srv/GraspPlanning) and the
//! `~/grasp_planning` action (grasping_msgs/action/GraspPlanning), in either `mode`.

use crate::node::args::{self, RosArgs};
use crate::node::clock::wall_ns;
use crate::node::parameter_services::{self, Parameters};
use crate::node::params::{configure, declared_parameters, Mode, NodeParams, WireMapping};
use crate::node::request_endpoints::{
    cancel_info, result_response, service_response, status_enum, Caller, Requests,
    ACTION_READS_PER_POLL,
};
use crate::node::requests::{CancelOutcome, ResultNow, Source};
use crate::node::worker::{JobResult, Worker};
use crate::session::tf::RefusedTransform;
use crate::session::PairOutput;
use crate::session::{view_name, Arrival, Refusal, Session};
use crate::wire::depth;
use crate::wire::moveit::Answer;
use crate::wire::msgs::grasping_msgs::action::{
    GraspPlanningFeedback, GraspPlanningGoal, GraspPlanningResult,
};
use crate::wire::msgs::moveit_msgs::msg::MoveItErrorCodes;
use crate::wire::msgs::moveit_msgs::srv::{GraspPlanningRequest, GraspPlanningResponse};
use crate::wire::msgs::preshape_msgs::msg::{GraspList, GraspPlan};
use crate::wire::msgs::sensor_msgs::msg::{CameraInfo, Image, JointState, PointCloud2};
use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use crate::wire::msgs::visualization_msgs::msg::MarkerArray;
use crate::wire::{convert, dds, qos};
use crate::RosError;
use ros2_client::action::{
    ActionServer, CancelGoalResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::CancelGoalResponseEnum;
use ros2_client::builtin_interfaces::Time;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{
    ActionTypeName, Name, NodeName, NodeOptions, Publisher, ServiceTypeName, Subscription,
};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// Runs the node until SIGINT or SIGTERM.
pub fn run(ros: &RosArgs) -> Result<(), RosError> {
    let (name, ns, params) = configure(ros, "preshape")?;
    let mut node = ros_node(&ns, &name, &params, ros.enclave.as_deref())?;
    let resolve = |t: &str| args::resolve(t, &ns, &name, &ros.remaps);
    let io = Endpoints::new(&mut node, &params, &resolve)?;
    eprintln!(
        "[preshape] node {ns}{}{name} on DDS ({} mode); clouds {:?} -> {}, {}, {}; service {}, action {}",
        if ns.ends_with('/') { "" } else { "/" },
        match params.mode {
            Mode::Continuous => "continuous",
            Mode::OnRequest => "on_request",
        },
        io.cloud_topics,
        resolve("~/grasp_plan"),
        resolve("~/grasps"),
        resolve("~/markers"),
        resolve("~/plan_grasps"),
        resolve("~/grasp_planning"),
    );
    let (worker, results) = Worker::spawn(params.clone());
    let rt = dds::runtime(2)?;
    let result = rt.block_on(serve(node, &io, &params, &worker, results));
    worker.stop();
    eprintln!("[preshape] shut down");
    result
}

/// The node with rosout. Its parameters are declared for the graph and served by
/// [`parameter_services::Services`], not by ros2-client, which would let any peer set `use_sim_time`
/// and answer requests of any size.
fn ros_node(
    ns: &str,
    name: &str,
    params: &NodeParams,
    enclave: Option<&str>,
) -> Result<dds::DdsNode, RosError> {
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false);
    for (n, v) in declared_parameters(params) {
        options = options.declare_parameter(&n, v);
    }
    let node_name = NodeName::new(ns, name).map_err(|e| RosError::dds("node name", e))?;
    dds::DdsNode::new(node_name, options, enclave)
}

type PlanningServer = Server<GraspPlanningRequest, GraspPlanningResponse>;
type PlanningAction = ActionServer<GraspPlanningGoal, GraspPlanningResult, GraspPlanningFeedback>;

/// Every topic, service and action the node serves.
struct Endpoints {
    /// Every view's topic, the cloud topics first.
    cloud_topics: Vec<String>,
    clouds: Vec<Subscription<PointCloud2>>,
    /// The depth views' images and camera infos, after the cloud views.
    depths: Vec<(Subscription<Image>, Subscription<CameraInfo>)>,
    tf_static: Subscription<TFMessage>,
    tf: Subscription<TFMessage>,
    plan: Publisher<GraspPlan>,
    grasps: Publisher<GraspList>,
    markers: Publisher<MarkerArray>,
    labels: Vec<Publisher<PointCloud2>>,
    /// `~/best_grasp/joint_states`, when `publish_best_grasp_joints`.
    best_joints: Option<Publisher<JointState>>,
    /// `/tf` and the frame name, when `publish_best_grasp_tf`.
    best_tf: Option<(Publisher<TFMessage>, String)>,
    /// `~/plan_grasps`.
    service: PlanningServer,
    /// `~/grasp_planning`.
    action: PlanningAction,
    /// `~/get_parameters`, `~/set_parameters`, …
    parameter_services: parameter_services::Services,
}

/// The RPC-over-DDS mapping the service and the action speak (`service_mapping`).
fn service_mapping(params: &NodeParams) -> ServiceMapping {
    match params.service_mapping {
        WireMapping::Enhanced => ServiceMapping::Enhanced,
        WireMapping::Cyclone => ServiceMapping::Cyclone,
    }
}

impl Endpoints {
    fn new(
        node: &mut dds::DdsNode,
        params: &NodeParams,
        resolve: &dyn Fn(&str) -> String,
    ) -> Result<Self, RosError> {
        let views = params.view_topics();
        let cloud_topics: Vec<String> = views.iter().map(|t| resolve(t)).collect();
        let mut clouds = Vec::new();
        for t in &cloud_topics[..params.cloud_topics.len()] {
            clouds.push(dds::subscribe(node, t, qos::sensor_data())?);
        }
        let mut depths = Vec::new();
        for t in &cloud_topics[params.cloud_topics.len()..] {
            let info = camera_info_topic(t);
            depths.push((
                dds::subscribe(node, t, qos::sensor_data())?,
                dds::subscribe(node, &info, qos::sensor_data())?,
            ));
        }
        let mut labels = Vec::new();
        for t in &views {
            let topic = resolve(&format!("~/labels/{}", view_name(t)));
            labels.push(dds::publisher(node, &topic, qos::clouds())?);
        }
        let name = |t: &str| {
            let full = resolve(t);
            Name::parse(&full).map_err(|e| RosError::topic(&full, e))
        };
        let service = node
            .create_server(
                service_mapping(params),
                &name("~/plan_grasps")?,
                &ServiceTypeName::new("moveit_msgs", "GraspPlanning"),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| RosError::dds("service ~/plan_grasps", e))?;
        let action = node
            .create_action_server(
                service_mapping(params),
                &name("~/grasp_planning")?,
                &ActionTypeName::new("grasping_msgs", "GraspPlanning"),
                ros2_client::action::ActionServerQosPolicies {
                    goal_service: qos::services(),
                    result_service: qos::services(),
                    cancel_service: qos::services(),
                    feedback_publisher: qos::services(),
                    status_publisher: qos::action_status(),
                },
            )
            .map_err(|e| RosError::dds("action ~/grasp_planning", e))?;
        // rclcpp's parameter services QoS (rmw_qos_profile_parameters: reliable, keep last 1000).
        let parameter_services =
            parameter_services::Services::new(node, ServiceMapping::Enhanced, qos::reliable(1000))?;
        Ok(Endpoints {
            tf_static: dds::subscribe(node, "/tf_static", qos::latched())?,
            tf: dds::subscribe(node, "/tf", qos::transforms())?,
            plan: dds::publisher(node, &resolve("~/grasp_plan"), qos::plans())?,
            grasps: dds::publisher(node, &resolve("~/grasps"), qos::plans())?,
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
            depths,
            labels,
            service,
            action,
            parameter_services,
        })
    }

    /// Publishes a plan: GraspPlan, its grasps as moveit_msgs/Grasp, markers; for a pair of the
    /// stream also the labelled views and the best grasp's hand. Returns the outputs a write
    /// failed on: a subscriber that left the writer's window unacknowledged (stalled, or gone
    /// without a word) costs it that sample, never the others their plans.
    fn publish(&self, out: PairOutput, grasps: GraspList, stream: bool) -> Vec<&'static str> {
        let mut failed = Vec::new();
        let mut check = |what: &'static str, sent: bool| {
            if !sent {
                failed.push(what);
            }
        };
        // The best grasp's hand for RViz: its preshape and wrist, stamped as its plan.
        if let (true, Some(g)) = (stream, out.plan.grasps.first()) {
            let header = &out.grasp_plan.header;
            if let Some(p) = &self.best_joints {
                check(
                    "~/best_grasp/joint_states",
                    p.publish(convert::preshape_joint_state(g, header)).is_ok(),
                );
            }
            if let Some((p, frame)) = &self.best_tf {
                check(
                    "/tf",
                    p.publish(convert::wrist_transform(g, header, frame))
                        .is_ok(),
                );
            }
        }
        check("~/grasp_plan", self.plan.publish(out.grasp_plan).is_ok());
        check("~/grasps", self.grasps.publish(grasps).is_ok());
        check("~/markers", self.markers.publish(out.markers).is_ok());
        if stream {
            for (p, l) in self.labels.iter().zip(out.labels) {
                check("~/labels/*", p.publish(l).is_ok());
            }
        }
        failed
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

/// The event loop: transforms and clouds into the session, pairs to the worker, requests
/// served, results out.
async fn serve(
    mut node: dds::DdsNode,
    io: &Endpoints,
    params: &NodeParams,
    worker: &Worker,
    mut results: tokio::sync::mpsc::Receiver<JobResult>,
) -> Result<(), RosError> {
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let spin = tokio::spawn(spinner.spin());
    // Logs go to the terminal and to /rosout.
    macro_rules! say {
        ($lvl:ident, $($arg:tt)+) => {{
            let text = format!($($arg)+);
            eprintln!("[preshape] {text}");
            ros2_client::rosout!(*node, ros2_client::ros2::LogLevel::$lvl, "{}", text);
        }};
    }
    let mut session = Session::new(&params.session());
    let mut requests = Requests::new(params);
    let parameters = Parameters::new(declared_parameters(params));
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
    let mut camera_infos: Vec<Option<CameraInfo>> = vec![None; io.depths.len()];
    let mut shutdown = dds::Shutdown::listen()?;
    // ros2-client's action server reads without waiting (its async wrapper waits on result
    // requests without bound and keeps unknown ones): poll it, and the parameter services,
    // 100 times a second.
    let mut action_tick = tokio::time::interval(std::time::Duration::from_millis(10));
    action_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let answer_goal = |requests: &mut Requests, id: GoalId, a: Arc<Answer>| {
        if !a.grasps.is_empty() {
            let _ = io.action.send_feedback(
                id,
                GraspPlanningFeedback {
                    grasps: a.grasps.clone(),
                },
            );
        }
        if let Some((state, waiting)) =
            requests
                .goals
                .finish(id, a.clone(), std::time::Instant::now())
        {
            for r in waiting {
                let _ = io
                    .action
                    .send_result(r, result_response(status_enum(state), &a));
            }
        }
        let _ = io.action.send_goal_statuses(requests.statuses());
    };
    loop {
        let take_any = async {
            // Whichever view's cloud or depth image arrives first.
            type Next<'a> = std::pin::Pin<
                Box<dyn std::future::Future<Output = (usize, Option<ViewMessage>)> + Send + 'a>,
            >;
            let n = io.clouds.len();
            let mut futs: Vec<Next> = Vec::new();
            for (i, c) in io.clouds.iter().enumerate() {
                futs.push(Box::pin(async move {
                    (
                        i,
                        c.async_take()
                            .await
                            .ok()
                            .map(|(m, _)| ViewMessage::Cloud(m)),
                    )
                }));
            }
            for (k, (d, _)) in io.depths.iter().enumerate() {
                futs.push(Box::pin(async move {
                    (
                        n + k,
                        d.async_take()
                            .await
                            .ok()
                            .map(|(m, _)| ViewMessage::Depth(m)),
                    )
                }));
            }
            select_all(futs).await
        };
        tokio::select! {
            _ = shutdown.recv() => break,
            m = io.tf_static.async_take() => if let Ok((m, _)) = m {
                for why in first_refusals(&mut tf_warned, session.add_transforms(&m, wall_ns(), true)) {
                    say!(Warn, "/tf_static: {why} (each pair of frames logged once, the first 100 pairs)");
                }
            },
            m = io.tf.async_take() => if let Ok((m, _)) = m {
                for why in first_refusals(&mut tf_warned, session.add_transforms(&m, wall_ns(), false)) {
                    say!(Warn, "/tf: {why} (each pair of frames logged once, the first 100 pairs)");
                }
            },
            (view, m) = take_any => {
                let cloud = match m {
                    None => continue,
                    Some(ViewMessage::Cloud(c)) => c,
                    Some(ViewMessage::Depth(image)) => {
                        let (_, infos) = &io.depths[view - io.clouds.len()];
                        let info = &mut camera_infos[view - io.clouds.len()];
                        // The latest camera info; drivers send one per image, or latched.
                        while let Ok(Some((i, _))) = infos.take() {
                            *info = Some(i);
                        }
                        let converted = match info {
                            Some(i) => depth::cloud(&image, i, params.max_points).map_err(|e| e.to_string()),
                            None => Err(format!("no sensor_msgs/CameraInfo yet on {}", camera_info_topic(&io.cloud_topics[view]))),
                        };
                        match converted {
                            Ok(c) => c,
                            Err(why) => {
                                rejected += 1;
                                if let Some(more) = once_a_second("refused") {
                                    say!(Warn, "{} ({}): {why} [{rejected} rejected]{more}", io.cloud_topics[view], image.header.frame_id);
                                }
                                continue;
                            }
                        }
                    }
                };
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
                        if let Some(n) = requests.pair(job, worker) {
                            if let Some(more) = once_a_second("replaced") {
                                say!(Info, "worker busy: a newer pair replaced the waiting one [{n} replaced]{more}");
                            }
                        }
                    }
                }
            }
            r = io.service.async_receive_request() => match r {
                Ok((id, req)) => {
                    if let Some(a) = requests.service(&req, id, worker) {
                        if let Some(more) = once_a_second("service") {
                            say!(Info, "~/plan_grasps: {} ({}){more}", a.error.message, a.error.val);
                        }
                        let _ = io.service.send_response(id, service_response(&a));
                    }
                }
                Err(e) => if let Some(more) = once_a_second("bad request") {
                    say!(Warn, "~/plan_grasps: unreadable request: {e:?}{more}");
                },
            },
            _ = action_tick.tick() => {
                for why in io.parameter_services.serve(&parameters) {
                    if let Some(more) = once_a_second("parameters") {
                        say!(Warn, "{why}{more}");
                    }
                }
                for _ in 0..ACTION_READS_PER_POLL {
                    let Ok(Some((req, g))) = io.action.receive_goal() else { break };
                    let reply = |accepted: bool| SendGoalResponse { accepted, stamp: Time::now() };
                    match requests.goal(g.goal_id, g.goal, &session, worker) {
                        Ok(now) => {
                            let _ = io.action.send_goal_response(req, reply(true));
                            let _ = io.action.send_goal_statuses(requests.statuses());
                            if let Some(a) = now {
                                answer_goal(&mut requests, g.goal_id, a);
                            }
                        }
                        Err(why) => {
                            let _ = io.action.send_goal_response(req, reply(false));
                            if let Some(more) = once_a_second("goal refused") {
                                say!(Warn, "~/grasp_planning: goal refused: {why}{more}");
                            }
                        }
                    }
                }
                for _ in 0..ACTION_READS_PER_POLL {
                    let Ok(Some((req, c))) = io.action.receive_cancel_request() else { break };
                    let Some(c) = cancel_info(&c) else { continue };
                    let id = (c.goal_id != GoalId::ZERO).then_some(c.goal_id);
                    let (outcome, canceling) = requests.goals.cancel(id, c.stamp.to_nanos());
                    let _ = io.action.send_cancel_response(req, CancelGoalResponse {
                        return_code: match outcome {
                            CancelOutcome::Canceling => CancelGoalResponseEnum::None,
                            CancelOutcome::Rejected => CancelGoalResponseEnum::Rejected,
                            CancelOutcome::UnknownGoal => CancelGoalResponseEnum::UnknownGoal,
                            CancelOutcome::GoalTerminated => CancelGoalResponseEnum::GoalTerminated,
                        },
                        goals_canceling: canceling
                            .iter()
                            .map(|(goal_id, stamp)| GoalInfo { goal_id: *goal_id, stamp: Time::from_nanos(*stamp) })
                            .collect(),
                    });
                    if !canceling.is_empty() {
                        let _ = io.action.send_goal_statuses(requests.statuses());
                    }
                }
                for _ in 0..ACTION_READS_PER_POLL {
                    let Ok(Some((req, r))) = io.action.receive_result_request() else { break };
                    match requests.goals.result_request(r.goal_id, req, std::time::Instant::now()) {
                        ResultNow::Ended(state, a) => {
                            let _ = io.action.send_result(req, result_response(status_enum(state), &a));
                        }
                        ResultNow::Unknown => {
                            let none = Answer::failed(MoveItErrorCodes::FAILURE, String::new());
                            let _ = io.action.send_result(req, result_response(GoalStatusEnum::Unknown, &none));
                        }
                        ResultNow::Later => {}
                    }
                }
            }
            r = results.recv() => match r {
                Some((source, res)) => {
                    let (answer, callers) = requests.done(source, &res);
                    for c in callers {
                        match c {
                            Caller::Service(id) => {
                                let a = requests.answer_for(id, &answer);
                                let _ = io.service.send_response(id, service_response(&a));
                            }
                            Caller::Goal(id) => answer_goal(&mut requests, id, answer.clone()),
                        }
                    }
                    match res {
                        Ok(out) => {
                            published += 1;
                            let n = out.grasp_plan.grasps.len();
                            let list = GraspList { header: out.grasp_plan.header.clone(), grasps: answer.grasps.clone() };
                            let stream = matches!(source, Source::Stream(_));
                            let failed = io.publish(out, list, stream);
                            if let (Some(what), Some(more)) = (failed.first(), once_a_second("unsent")) {
                                say!(Warn, "{what} not sent ({} of this plan's outputs): a subscriber acknowledges nothing (stalled?){more}", failed.len());
                            }
                            if let Some(more) = once_a_second("plan") {
                                match source {
                                    Source::Stream(_) => say!(Info, "plan {published} of {pairs} pairs: {n} grasps{more}"),
                                    Source::Request(_) if n == 0 => say!(Info, "plan of a goal's cloud: no grasp: {}{more}", answer.error.message),
                                    Source::Request(_) => say!(Info, "plan of a goal's cloud: {n} grasps{more}"),
                                }
                            }
                        }
                        Err(e) => {
                            rejected += 1;
                            if let Some(more) = once_a_second("not planned") {
                                match source {
                                    Source::Stream(_) => say!(Warn, "pair not planned: {e}{more}"),
                                    Source::Request(_) => say!(Warn, "a goal's cloud not planned: {e}{more}"),
                                }
                            }
                        }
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

/// A depth image topic's camera info, as image_transport pairs them: the sibling `camera_info`
/// (`/camera/depth/image_rect_raw` → `/camera/depth/camera_info`).
fn camera_info_topic(image: &str) -> String {
    match image.rsplit_once('/') {
        Some((ns, _)) => format!("{ns}/camera_info"),
        None => "camera_info".into(),
    }
}

/// What a view brought: a cloud, or a depth image still to be turned into one.
enum ViewMessage {
    Cloud(PointCloud2),
    Depth(Image),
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
