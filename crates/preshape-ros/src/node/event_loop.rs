//! The ROS 2 node (shell): subscribes to the views' clouds and to `/tf_static` and `/tf`, runs
//! a [`Session`] over them, plans on a [`Worker`] thread, and publishes `~/grasp_plan`,
//! `~/grasps` (moveit_msgs/Grasp), `~/markers` and `~/labels/<view>`. It serves planning on
//! request: the `~/plan_grasps` service (moveit_msgs/srv/GraspPlanning) and the
//! `~/grasp_planning` action (grasping_msgs/action/GraspPlanning), in either `mode`.

use crate::node::args::{self, LogLevel, RosArgs};
use crate::node::clock::{NodeClock, Tick};
use crate::node::endpoints::{camera_info_topic, Endpoints, NodeServices};
use crate::node::lifecycle::{Lifecycle, Outcome, State, Step, Transition};
use crate::node::parameter_services::Parameters;
use crate::node::params::{configure, declared_parameters, is_live, Mode, NodeParams};
use crate::node::request_endpoints::{
    cancel_info, result_response, service_response, status_enum, Caller, Requests,
    ACTION_READS_PER_POLL,
};
use crate::node::requests::{CancelOutcome, GoalState, ResultNow, Source};
use crate::node::worker::{JobResult, Worker};
use crate::session::tf::RefusedTransform;
use crate::session::PairOutput;
use crate::session::{Arrival, Refusal, Session};
use crate::wire::dds;
use crate::wire::depth::{self, DepthError};
use crate::wire::moveit::Answer;
use crate::wire::msgs::grasping_msgs::action::GraspPlanningFeedback;
use crate::wire::msgs::moveit_msgs::msg::MoveItErrorCodes;
use crate::wire::msgs::moveit_msgs::srv::GraspPlanningRequest;
use crate::wire::msgs::preshape_msgs::msg::GraspList;
use crate::wire::msgs::sensor_msgs::msg::{CameraInfo, Image, PointCloud2};
use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use crate::RosError;
use ros2_client::action::{CancelGoalResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse};
use ros2_client::action_msgs::CancelGoalResponseEnum;
use ros2_client::builtin_interfaces::Time;
use ros2_client::{NodeName, NodeOptions, RmwRequestId};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// Runs the node until SIGINT or SIGTERM.
pub fn run(ros: &RosArgs) -> Result<(), RosError> {
    let c = configure(ros, "preshape")?;
    let (name, ns, params) = (c.name, c.namespace, c.params);
    let log = Log::new(&ros.logging, &ns, &name);
    if !c.ignored.is_empty() {
        log.line(
            LogLevel::Warn,
            &format!(
                "ignoring overrides of parameters the node does not declare: {}",
                c.ignored.join(", ")
            ),
        );
    }
    let mut node = ros_node(&ns, &name, &params, ros)?;
    let resolve = |t: &str| args::resolve(t, &ns, &name, &ros.remaps);
    let own = NodeServices::new(&mut node, params.managed)?;
    let sep = if ns.ends_with('/') { "" } else { "/" };
    let io = match params.managed {
        true => {
            let text = format!("managed node {ns}{sep}{name} on DDS: unconfigured; its endpoints are made at configure");
            say(&node, &log, LogLevel::Info, &text);
            None
        }
        false => {
            let io = Endpoints::new(&mut node, &params, &resolve)?;
            let what = endpoints_line(&io, &params, &resolve);
            say(
                &node,
                &log,
                LogLevel::Info,
                &format!("node {ns}{sep}{name} on DDS {what}"),
            );
            Some(io)
        }
    };
    let (worker, results) = Worker::spawn(params.clone());
    let rt = dds::runtime(2)?;
    let shell = Shell {
        own: &own,
        worker: &worker,
        log,
        resolve: &resolve,
    };
    let result = rt.block_on(serve(node, io, &params, shell, results));
    worker.stop();
    log.line(LogLevel::Info, "shut down");
    result
}

/// What the endpoints are, for the log.
fn endpoints_line(io: &Endpoints, params: &NodeParams, resolve: &dyn Fn(&str) -> String) -> String {
    format!(
        "({} mode); clouds {:?} -> {}, {}, {}; service {}, action {}",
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
    )
}

/// What lasts the node's whole run, whatever its lifecycle state.
struct Shell<'a> {
    own: &'a NodeServices,
    worker: &'a Worker,
    log: Log,
    resolve: &'a dyn Fn(&str) -> String,
}

/// What a managed node keeps from one configuration to the next: its parameters and state.
struct Kept {
    parameters: Parameters,
    lifecycle: Lifecycle,
    limit: LogLimit,
}

/// Why the serving of one state ended.
enum Leave {
    /// SIGINT, SIGTERM, or the worker gone.
    Exit,
    /// A change the event loop makes outside that state's loop: configure, cleanup, shutdown.
    Change(RmwRequestId, Transition),
}

/// Where the node's log lines go, from which level: rcl's logging arguments applied to the
/// node's logger (`ns.name`, dots for slashes).
#[derive(Debug, Clone, Copy)]
struct Log {
    level: LogLevel,
    rosout: bool,
    stdout: bool,
}

impl Log {
    fn new(l: &args::Logging, ns: &str, name: &str) -> Self {
        let ns = ns.trim_matches('/').replace('/', ".");
        let logger = if ns.is_empty() {
            name.to_string()
        } else {
            format!("{ns}.{name}")
        };
        let own = l.other_levels.iter().rev().find(|(n, _)| *n == logger);
        Log {
            level: own.map_or(l.level, |(_, level)| *level),
            rosout: l.rosout,
            stdout: l.stdout,
        }
    }

    /// A line on the terminal, when the level and `--disable-stdout-logs` allow.
    fn line(&self, level: LogLevel, text: &str) {
        if self.stdout && level >= self.level {
            eprintln!("[preshape] {text}");
        }
    }
}

/// The node with rosout. Its parameters are declared for the graph and served by
/// [`parameter_services::Services`], not by ros2-client, which would let any peer set `use_sim_time`
/// and answer requests of any size.
fn ros_node(
    ns: &str,
    name: &str,
    params: &NodeParams,
    ros: &RosArgs,
) -> Result<dds::DdsNode, RosError> {
    let enclave = ros.enclave.as_deref();
    let mut options = NodeOptions::new()
        .enable_rosout(ros.logging.rosout)
        .start_parameter_services(false);
    for (n, v) in declared_parameters(params) {
        options = options.declare_parameter(&n, v);
    }
    let node_name = NodeName::new(ns, name).map_err(|e| RosError::dds("node name", e))?;
    // ros2-client makes /rosout and a /parameter_events writer of its own with the node.
    dds::announce_type_hash("rt/rosout", "rcl_interfaces/msg/Log");
    dds::announce_type_hash("rt/parameter_events", "rcl_interfaces/msg/ParameterEvent");
    dds::DdsNode::new(node_name, options, enclave)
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

/// The node's states, one after another: while configured (always, unmanaged) the event loop of
/// [`Serving`]; before configure (or once finalized) only the node's own services. A managed
/// node's configure, cleanup and shutdown run here, between the two.
async fn serve(
    mut node: dds::DdsNode,
    mut io: Option<Endpoints>,
    params: &NodeParams,
    shell: Shell<'_>,
    mut results: tokio::sync::mpsc::Receiver<JobResult>,
) -> Result<(), RosError> {
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let spin = tokio::spawn(spinner.spin());
    let mut shutdown = dds::Shutdown::listen()?;
    // ros2-client's action server reads without waiting (its async wrapper waits on result
    // requests without bound and keeps unknown ones): poll it, and the parameter services,
    // 100 times a second.
    let mut tick = tokio::time::interval(std::time::Duration::from_millis(10));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut kept = Kept {
        parameters: Parameters::of_node(params),
        lifecycle: Lifecycle::default(),
        limit: LogLimit::default(),
    };
    kept.parameters.set_unconfigured(params.managed);
    loop {
        let leave = match &io {
            Some(io) => {
                let mut s = Serving::new(&node, io, &shell, &mut kept);
                let leave = s.run(&mut shutdown, &mut tick, &mut results).await;
                s.farewell();
                leave
            }
            None => unconfigured(&node, &shell, &mut kept, &mut shutdown, &mut tick).await,
        };
        let Leave::Change(id, t) = leave else { break };
        let (ok, edges) = kept.lifecycle.change(t, |step| match step {
            Step::Configure => configure_endpoints(&mut node, &mut io, &shell, &kept.parameters),
            _ => {
                // Cleanup, shutdown, or an error's undoing: the endpoints go.
                io = None;
                Outcome::Success
            }
        });
        kept.parameters.set_unconfigured(io.is_none());
        changed(&node, &shell, &kept.lifecycle, id, ok, &edges);
    }
    node.stop_spinner();
    let _ = spin.await;
    Ok(())
}

/// Configure: the endpoints from the parameters as set now, and the worker told of them.
fn configure_endpoints(
    node: &mut dds::DdsNode,
    io: &mut Option<Endpoints>,
    shell: &Shell<'_>,
    parameters: &Parameters,
) -> Outcome {
    let Some(params) = parameters.current() else {
        return Outcome::Failure;
    };
    match Endpoints::new(node, params, shell.resolve) {
        Ok(e) => {
            let what = endpoints_line(&e, params, shell.resolve);
            say(
                node,
                &shell.log,
                LogLevel::Info,
                &format!("configured {what}"),
            );
            shell.worker.update(params.clone());
            *io = Some(e);
            Outcome::Success
        }
        Err(e) => {
            say(
                node,
                &shell.log,
                LogLevel::Error,
                &format!("configure failed: {e}"),
            );
            Outcome::Error
        }
    }
}

/// A change made: its answer, its edges on `~/transition_event`, a log line.
fn changed(
    node: &dds::DdsNode,
    shell: &Shell<'_>,
    l: &Lifecycle,
    id: RmwRequestId,
    ok: bool,
    edges: &[Transition],
) {
    let Some(services) = &shell.own.lifecycle else {
        return;
    };
    services.answer(id, ok);
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    services.announce(edges, stamp);
    let path: Vec<&str> = edges.iter().map(|e| e.goal.label()).collect();
    let first = edges.first().map_or("", |e| e.label);
    let level = if ok { LogLevel::Info } else { LogLevel::Warn };
    let text = format!(
        "lifecycle: {first}: {} (now {})",
        path.join(" -> "),
        l.state().label()
    );
    say(node, &shell.log, level, &text);
}

/// A change request that cannot start from this state: answered `false`, with the reason in
/// the log.
fn refuse_change(node: &dds::DdsNode, shell: &Shell<'_>, id: RmwRequestId, why: &str) {
    if let Some(services) = &shell.own.lifecycle {
        services.answer(id, false);
    }
    say(
        node,
        &shell.log,
        LogLevel::Warn,
        &format!("lifecycle: {why}"),
    );
}

/// A managed node before configure or once finalized: its parameters and lifecycle served,
/// nothing else; until a change that makes or unmakes endpoints, or the end.
async fn unconfigured(
    node: &dds::DdsNode,
    shell: &Shell<'_>,
    kept: &mut Kept,
    shutdown: &mut dds::Shutdown,
    tick: &mut tokio::time::Interval,
) -> Leave {
    loop {
        tokio::select! {
            _ = shutdown.recv() => return Leave::Exit,
            _ = tick.tick() => {}
        }
        serve_parameters(node, shell, kept);
        let Some(services) = &shell.own.lifecycle else {
            return Leave::Exit;
        };
        for (id, t) in services.serve(&kept.lifecycle) {
            match kept.lifecycle.requested(t.id, &t.label) {
                Ok(t) if t.label == "configure" => return Leave::Change(id, t),
                Ok(t) => {
                    // Shutdown: nothing to unmake.
                    let (ok, edges) = kept.lifecycle.change(t, |_| Outcome::Success);
                    changed(node, shell, &kept.lifecycle, id, ok, &edges);
                }
                Err(why) => refuse_change(node, shell, id, &why.to_string()),
            }
        }
    }
}

/// The parameter services and `~/get_type_description` answered; what was set goes on
/// `/parameter_events` and in the log. Returns whether any request came that was refused,
/// applied or described, and the changes.
fn serve_parameters(
    node: &dds::DdsNode,
    shell: &Shell<'_>,
    kept: &mut Kept,
) -> (bool, Vec<(String, ros2_client::ParameterValue)>) {
    let described = shell.own.serve_type_descriptions();
    let (said, changed) = shell.own.parameters.serve(&mut kept.parameters);
    for why in &said {
        if let Some(more) = kept.limit.line("parameters") {
            say(node, &shell.log, LogLevel::Warn, &format!("{why}{more}"));
        }
    }
    let parameters = &kept.parameters;
    if changed.is_empty() {
        return (described || !said.is_empty(), changed);
    }
    let event = ros2_client::parameters::raw::ParameterEvent {
        stamp: Time::now(),
        node: node.fully_qualified_name(),
        new_parameters: Vec::new(),
        changed_parameters: changed
            .iter()
            .map(|(name, value)| ros2_client::parameters::raw::Parameter {
                name: name.clone(),
                value: value.clone().into(),
            })
            .collect(),
        deleted_parameters: Vec::new(),
    };
    if let Err(e) = shell.own.parameter_events.publish(event) {
        say(
            node,
            &shell.log,
            LogLevel::Warn,
            &format!("/parameter_events: {e:?}"),
        );
    }
    let list: Vec<String> = changed
        .iter()
        .map(|(n, v)| format!("{n} = {v:?}"))
        .collect();
    let when = match parameters
        .current()
        .is_some_and(|_| !changed.iter().all(|(n, _)| is_live(n)))
    {
        true => "read at configure",
        false => "applied from the next pair",
    };
    say(
        node,
        &shell.log,
        LogLevel::Info,
        &format!("parameters set, {when}: {}", list.join(", ")),
    );
    (true, changed)
}

/// A log line to the terminal and, as rcl's arguments allow, to `/rosout`.
fn say(node: &dds::DdsNode, log: &Log, level: LogLevel, text: &str) {
    log.line(level, text);
    if log.rosout && level >= log.level {
        ros2_client::rosout!(**node, level, "{}", text);
    }
}

/// The next `/clock` time, ns; never without `use_sim_time`.
async fn next_clock(io: &Endpoints) -> u64 {
    match &io.clock {
        Some(c) => loop {
            if let Ok((m, _)) = c.async_take().await {
                return m.clock.as_nanos().max(0) as u64;
            }
        },
        None => std::future::pending().await,
    }
}

/// Whichever view's cloud or depth image arrives first.
async fn next_view(io: &Endpoints) -> (usize, Option<ViewMessage>) {
    type Next<'a> = std::pin::Pin<
        Box<dyn std::future::Future<Output = (usize, Option<ViewMessage>)> + Send + 'a>,
    >;
    let n = io.clouds.len();
    let mut futs: Vec<Next> = Vec::new();
    for (i, c) in io.clouds.iter().enumerate() {
        futs.push(Box::pin(async move {
            let m = c.async_take().await.ok();
            (i, m.map(|(m, _)| ViewMessage::Cloud(m)))
        }));
    }
    for (k, (d, _)) in io.depths.iter().enumerate() {
        futs.push(Box::pin(async move {
            let m = d.async_take().await.ok();
            (n + k, m.map(|(m, _)| ViewMessage::Depth(m)))
        }));
    }
    select_all(futs).await
}

/// A log line to the terminal and to /rosout.
macro_rules! say {
    ($s:expr, $lvl:ident, $($arg:tt)+) => {
        $s.say(ros2_client::ros2::LogLevel::$lvl, format!($($arg)+))
    };
}

/// What the event loop keeps between events: the session, the requests, the counts, and
/// what the log has said.
struct Serving<'a, 'k> {
    node: &'a dds::DdsNode,
    io: &'a Endpoints,
    shell: &'a Shell<'a>,
    kept: &'k mut Kept,
    /// The parameters as configured, the live ones as set since.
    params: NodeParams,
    /// Planning and publishing (always, unmanaged; from activate to deactivate, managed).
    active: bool,
    worker: &'a Worker,
    session: Session,
    requests: Requests,
    tf_warned: HashSet<(String, String)>,
    pairs: u64,
    rejected: u64,
    published: u64,
    camera_infos: Vec<Option<CameraInfo>>,
    /// When a view or a goal last came, and whether the heap was trimmed since.
    busy_at: std::time::Instant,
    trimmed: bool,
    log: Log,
    /// The wall clock, or simulated time from `/clock`.
    clock: NodeClock,
    /// With simulated time and no `/clock` yet: each view's latest message, held.
    held: Vec<Option<ViewMessage>>,
    /// A lifecycle change to make outside this loop (cleanup, shutdown).
    leave: Option<Leave>,
}

impl<'a, 'k> Serving<'a, 'k> {
    fn new(
        node: &'a dds::DdsNode,
        io: &'a Endpoints,
        shell: &'a Shell<'a>,
        kept: &'k mut Kept,
    ) -> Self {
        let params = kept.parameters.current().cloned().unwrap_or_default();
        let active = shell.own.lifecycle.is_none() || kept.lifecycle.state() == State::Active;
        Serving {
            node,
            io,
            shell,
            active,
            worker: shell.worker,
            session: Session::new(&params.session()),
            requests: Requests::new(&params),
            tf_warned: HashSet::new(),
            pairs: 0,
            rejected: 0,
            published: 0,
            camera_infos: vec![None; io.depths.len()],
            busy_at: std::time::Instant::now(),
            trimmed: false,
            log: shell.log,
            clock: NodeClock::new(params.use_sim_time),
            held: Vec::new(),
            leave: None,
            params,
            kept,
        }
    }

    /// The event loop: transforms and clouds into the session, pairs to the worker, requests
    /// served, results out; until the end or a change made outside it.
    async fn run(
        &mut self,
        shutdown: &mut dds::Shutdown,
        tick: &mut tokio::time::Interval,
        results: &mut tokio::sync::mpsc::Receiver<JobResult>,
    ) -> Leave {
        let io = self.io;
        loop {
            tokio::select! {
                _ = shutdown.recv() => return Leave::Exit,
                m = io.tf_static.async_take() => if let Ok((m, _)) = m { self.on_transforms(&m, true) },
                m = io.tf.async_take() => if let Ok((m, _)) = m { self.on_transforms(&m, false) },
                t = next_clock(io) => self.on_clock(t),
                (view, m) = next_view(io) => if let Some(m) = m { self.on_view(view, m) },
                r = io.service.async_receive_request() => self.on_service_request(r),
                _ = tick.tick() => self.on_tick(),
                r = results.recv() => match r {
                    Some((source, res)) => self.on_result(source, res),
                    None => return Leave::Exit,
                },
            }
            if let Some(leave) = self.leave.take() {
                return leave;
            }
        }
    }

    /// The last line: the tallies, which the once-a-second limit may have kept from the last
    /// plan's line.
    fn farewell(&mut self) {
        // A pair still waiting for its transforms was not planned.
        self.rejected += self.session.abandon().len() as u64;
        let (published, pairs, rejected) = (self.published, self.pairs, self.rejected);
        let what = match self.shell.own.lifecycle {
            Some(_) => "endpoints made at configure closed",
            None => "shutting down",
        };
        say!(
            self,
            Info,
            "{what}: {published} plans published, {pairs} pairs, {rejected} rejected"
        );
    }

    fn say(&self, level: LogLevel, text: String) {
        say(self.node, &self.log, level, &text);
    }

    /// `Some` for a line of kind `key` at most once a second, saying how many like it were
    /// not logged.
    fn once_a_second(&mut self, key: &'static str) -> Option<String> {
        self.kept.limit.line(key)
    }

    fn on_transforms(&mut self, m: &TFMessage, latched: bool) {
        // Before the first /clock, transforms are kept as of time 0.
        let now = self.clock.now().unwrap_or(0);
        let refused = self.session.add_transforms(m, now, latched);
        self.on_waiting_pair();
        let topic = if latched { "/tf_static" } else { "/tf" };
        for why in first_refusals(&mut self.tf_warned, refused) {
            say!(
                self,
                Warn,
                "{topic}: {why} (each pair of frames logged once, the first 100 pairs)"
            );
        }
    }

    /// A `/clock` time: the first lets the held views in; one that goes back clears the `/tf`
    /// transforms, as tf2 does.
    fn on_clock(&mut self, t: u64) {
        match self.clock.tick(t) {
            Tick::On => {}
            Tick::First => {
                say!(
                    self,
                    Info,
                    "/clock: simulated time starts at {:.3} s",
                    t as f64 * 1e-9
                );
                for (view, m) in std::mem::take(&mut self.held).into_iter().enumerate() {
                    if let Some(m) = m {
                        self.on_view(view, m);
                    }
                }
            }
            Tick::Back(before) => {
                self.session.clear_dynamic_transforms();
                let (from, to) = (before as f64 * 1e-9, t as f64 * 1e-9);
                say!(self, Warn, "/clock jumped back from {from:.3} s to {to:.3} s: /tf transforms cleared, as tf2 clears its buffer");
            }
        }
        self.on_waiting_pair();
    }

    fn on_view(&mut self, view: usize, m: ViewMessage) {
        self.busy();
        if !self.active {
            // Inactive: taken and dropped, as a lifecycle node's callbacks do nothing then.
            return;
        }
        let Some(now) = self.clock.now() else {
            return self.hold(view, m);
        };
        let cloud = match m {
            ViewMessage::Cloud(c) => c,
            ViewMessage::Depth(image) => match self.depth_cloud(view, &image) {
                Ok(c) => c,
                Err(why) => {
                    self.rejected += 1;
                    if let Some(more) = self.once_a_second("refused") {
                        let (topic, frame) = (&self.io.cloud_topics[view], &image.header.frame_id);
                        say!(
                            self,
                            Warn,
                            "{topic} ({frame}): {why} [{} rejected]{more}",
                            self.rejected
                        );
                    }
                    return;
                }
            },
        };
        let frame = cloud.header.frame_id.clone();
        let arrival = self.session.add_cloud(view, cloud, now);
        for (from, to) in self.session.take_time_jumps() {
            let (from, to) = (from as f64 * 1e-9, to as f64 * 1e-9);
            say!(self, Warn, "time jumped back from {from:.3} s to {to:.3} s: pairing state cleared, as tf2 clears its buffer");
        }
        self.on_arrival(Some((view, &frame)), arrival);
    }

    /// The pair that waited for its transforms, once they came or it waited too long.
    fn on_waiting_pair(&mut self) {
        let Some(now) = self.clock.now() else {
            return;
        };
        if let Some(arrival) = self.session.take_placed(now) {
            self.on_arrival(None, arrival);
        }
    }

    /// A view that came before simulated time began: the latest of each view waits for it.
    fn hold(&mut self, view: usize, m: ViewMessage) {
        if self.held.iter().all(Option::is_none) {
            say!(self, Info, "use_sim_time: waiting for /clock; each view's latest message is held until it comes");
        }
        if self.held.len() <= view {
            self.held.resize_with(view + 1, || None);
        }
        self.held[view] = Some(m);
    }

    /// A pair to the worker, or refusals logged; `source` is the view and frame of the cloud
    /// that just arrived, if one did.
    fn on_arrival(&mut self, source: Option<(usize, &str)>, arrival: Arrival) {
        match arrival {
            Arrival::Waiting => {}
            Arrival::Refused(why) => self.refused(source, why),
            // A pair that waited for its transforms past deactivate.
            Arrival::Job(_) if !self.active => {}
            Arrival::Job(job) => {
                self.pairs += 1;
                if let Some(n) = self.requests.pair(job, self.worker) {
                    if let Some(more) = self.once_a_second("replaced") {
                        say!(self, Info, "worker busy: a newer pair replaced the waiting one [{n} replaced]{more}");
                    }
                }
            }
        }
    }

    /// A depth image as an organized cloud, through the view's latest camera info (drivers send
    /// one per image, or latched).
    fn depth_cloud(&mut self, view: usize, image: &Image) -> Result<PointCloud2, DepthError> {
        let k = view - self.io.clouds.len();
        let (_, infos) = &self.io.depths[k];
        let info = &mut self.camera_infos[k];
        while let Ok(Some((i, _))) = infos.take() {
            *info = Some(i);
        }
        match info {
            Some(i) => depth::cloud(image, i, self.params.max_points),
            None => Err(DepthError::NoCameraInfo {
                topic: camera_info_topic(&self.io.cloud_topics[view]),
            }),
        }
    }

    fn refused(&mut self, source: Option<(usize, &str)>, why: Vec<Refusal>) {
        for w in why {
            self.rejected += 1;
            let Some(more) = self.once_a_second("refused") else {
                continue;
            };
            let n = self.rejected;
            match (w, source) {
                (Refusal::Cloud(c), Some((view, frame))) => say!(
                    self,
                    Warn,
                    "{} ({frame}): {c} [{n} rejected]{more}",
                    self.io.cloud_topics[view]
                ),
                (other, _) => say!(self, Warn, "{other} yet [{n} rejected]{more}"),
            }
        }
    }

    fn on_service_request<E: std::fmt::Debug>(
        &mut self,
        r: Result<(RmwRequestId, GraspPlanningRequest), E>,
    ) {
        match r {
            Ok((id, _)) if !self.active => {
                let a = Answer::failed(MoveItErrorCodes::FAILURE, INACTIVE.into());
                let _ = self.io.service.send_response(id, service_response(&a));
            }
            Ok((id, req)) => {
                if let Some(a) = self.requests.service(&req, id, self.worker) {
                    if let Some(more) = self.once_a_second("service") {
                        say!(
                            self,
                            Info,
                            "~/plan_grasps: {} ({}){more}",
                            a.error.message,
                            a.error.val
                        );
                    }
                    let _ = self.io.service.send_response(id, service_response(&a));
                }
            }
            Err(e) => {
                if let Some(more) = self.once_a_second("bad request") {
                    say!(self, Warn, "~/plan_grasps: unreadable request: {e:?}{more}");
                }
            }
        }
    }

    /// The polled endpoints: the parameter services, then the action's goals, cancels and
    /// result requests.
    fn on_tick(&mut self) {
        self.on_waiting_pair();
        let (said, changed) = serve_parameters(self.node, self.shell, self.kept);
        if said || !changed.is_empty() {
            self.busy();
        }
        if !changed.is_empty() {
            self.on_parameters_set();
        }
        self.serve_lifecycle();
        self.receive_goals();
        self.receive_cancels();
        self.receive_result_requests();
        self.report_dropped_requests();
        self.give_back_memory();
    }

    /// Parameters set by a peer: to the worker for the next job and to the answers' Grasp
    /// fields (serve_parameters announced and logged them).
    fn on_parameters_set(&mut self) {
        let Some(now) = self.kept.parameters.current().cloned() else {
            return;
        };
        self.worker.update(now.clone());
        self.requests.set_export(now.grasp_export());
        self.params = now;
    }

    /// The lifecycle's queries answered; activate and deactivate made here, cleanup and
    /// shutdown handed to [`serve`].
    fn serve_lifecycle(&mut self) {
        let Some(services) = &self.shell.own.lifecycle else {
            return;
        };
        for (id, t) in services.serve(&self.kept.lifecycle) {
            let t = match self.kept.lifecycle.requested(t.id, &t.label) {
                Err(why) => {
                    refuse_change(self.node, self.shell, id, &why.to_string());
                    continue;
                }
                Ok(t) => t,
            };
            if self.leave.is_some() {
                refuse_change(self.node, self.shell, id, "another change is under way");
                continue;
            }
            let to_active = match t.label {
                "activate" => true,
                "deactivate" => false,
                _ => {
                    self.leave = Some(Leave::Change(id, t));
                    continue;
                }
            };
            let (ok, edges) = self.kept.lifecycle.change(t, |_| Outcome::Success);
            self.active = to_active;
            changed(self.node, self.shell, &self.kept.lifecycle, id, ok, &edges);
        }
    }

    fn busy(&mut self) {
        self.busy_at = std::time::Instant::now();
        self.trimmed = false;
    }

    /// Once the node has been at rest for a second (no view, no goal, no refused or applied
    /// request), the heap's free memory
    /// goes back to the system. main.rs keeps freed memory in the heap for speed under load;
    /// at rest, a burst (a flood of large requests) should not leave its high-water mark.
    fn give_back_memory(&mut self) {
        if self.trimmed || self.busy_at.elapsed() < std::time::Duration::from_secs(1) {
            return;
        }
        self.trimmed = true;
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        // SAFETY: malloc_trim only returns free pages of the allocator's heaps to the system.
        unsafe {
            libc::malloc_trim(0);
        }
    }

    /// Samples the DDS layer dropped unread for their size (`wire::qos::limit_requests`,
    /// `limit_topic`).
    fn report_dropped_requests(&mut self) {
        let (dropped, more) = ros2_client::dds::rustdds::take_dropped_samples();
        if !dropped.is_empty() || more > 0 {
            // What the refused samples' fragments took goes back once the flood ends.
            self.busy();
        }
        for d in dropped {
            if let Some(also) = self.once_a_second("oversized request") {
                say!(
                    self,
                    Warn,
                    "a sample of {:.1} MB on {} dropped unread: over the {:.1} MB the node takes{also}",
                    d.bytes as f64 / 1e6,
                    d.topic,
                    d.limit as f64 / 1e6
                );
            }
        }
        if more > 0 {
            if let Some(also) = self.once_a_second("oversized request") {
                say!(
                    self,
                    Warn,
                    "{more} more oversized samples dropped unread{also}"
                );
            }
        }
    }

    fn receive_goals(&mut self) {
        let action = &self.io.action;
        for _ in 0..ACTION_READS_PER_POLL {
            let Ok(Some((req, g))) = action.receive_goal() else {
                break;
            };
            self.busy();
            let reply = |accepted: bool| SendGoalResponse {
                accepted,
                stamp: Time::now(),
            };
            if !self.active {
                let _ = action.send_goal_response(req, reply(false));
                if let Some(more) = self.once_a_second("goal refused") {
                    say!(
                        self,
                        Warn,
                        "~/grasp_planning: goal refused: {INACTIVE}{more}"
                    );
                }
                continue;
            }
            match self.requests.goal(
                g.goal_id,
                g.goal,
                &self.session,
                self.worker,
                self.clock.now(),
            ) {
                Ok(now) => {
                    let _ = action.send_goal_response(req, reply(true));
                    let _ = action.send_goal_statuses(self.requests.statuses());
                    if let Some(a) = now {
                        self.answer_goal(g.goal_id, a);
                    }
                }
                Err(why) => {
                    let _ = action.send_goal_response(req, reply(false));
                    if let Some(more) = self.once_a_second("goal refused") {
                        say!(self, Warn, "~/grasp_planning: goal refused: {why}{more}");
                    }
                }
            }
        }
    }

    fn receive_cancels(&mut self) {
        let action = &self.io.action;
        for _ in 0..ACTION_READS_PER_POLL {
            let Ok(Some((req, c))) = action.receive_cancel_request() else {
                break;
            };
            let Some(c) = cancel_info(&c) else { continue };
            let id = (c.goal_id != GoalId::ZERO).then_some(c.goal_id);
            let (outcome, canceling) = self.requests.goals.cancel(id, c.stamp.to_nanos());
            let return_code = match outcome {
                CancelOutcome::Canceling => CancelGoalResponseEnum::None,
                CancelOutcome::Rejected => CancelGoalResponseEnum::Rejected,
                CancelOutcome::UnknownGoal => CancelGoalResponseEnum::UnknownGoal,
                CancelOutcome::GoalTerminated => CancelGoalResponseEnum::GoalTerminated,
            };
            let goals_canceling = canceling
                .iter()
                .map(|(goal_id, stamp)| GoalInfo {
                    goal_id: *goal_id,
                    stamp: Time::from_nanos(*stamp),
                })
                .collect();
            let _ = action.send_cancel_response(
                req,
                CancelGoalResponse {
                    return_code,
                    goals_canceling,
                },
            );
            if !canceling.is_empty() {
                let _ = action.send_goal_statuses(self.requests.statuses());
            }
        }
    }

    fn receive_result_requests(&mut self) {
        let action = &self.io.action;
        for _ in 0..ACTION_READS_PER_POLL {
            let Ok(Some((req, r))) = action.receive_result_request() else {
                break;
            };
            match self
                .requests
                .goals
                .result_request(r.goal_id, req, std::time::Instant::now())
            {
                ResultNow::Ended(state, a) => {
                    let _ = action.send_result(req, result_response(status_enum(state), &a));
                }
                ResultNow::Unknown => {
                    let none = Answer::failed(MoveItErrorCodes::FAILURE, String::new());
                    let _ =
                        action.send_result(req, result_response(GoalStatusEnum::Unknown, &none));
                }
                ResultNow::Later => {}
            }
        }
    }

    /// A goal's answer: a goal that succeeded gets its grasps as feedback; then its result (a
    /// canceled goal's without grasps) goes to every result request waiting, and the goals'
    /// statuses out.
    fn answer_goal(&mut self, id: GoalId, a: Arc<Answer>) {
        let action = &self.io.action;
        let now = std::time::Instant::now();
        if let Some((state, result, waiting)) = self.requests.goals.finish(id, a, now) {
            if state == GoalState::Succeeded {
                let grasps = result.grasps.clone();
                let _ = action.send_feedback(id, GraspPlanningFeedback { grasps });
            }
            for r in waiting {
                let _ = action.send_result(r, result_response(status_enum(state), &result));
            }
        }
        let _ = action.send_goal_statuses(self.requests.statuses());
    }

    /// A planned (or refused) pair or goal's cloud: its callers answered, its outputs published.
    fn on_result(&mut self, source: Source, res: Result<PairOutput, RosError>) {
        let (answer, callers) = self.requests.done(source, &res);
        for c in callers {
            match c {
                Caller::Service(id) => {
                    let a = self.requests.answer_for(id, &answer);
                    let _ = self.io.service.send_response(id, service_response(&a));
                }
                Caller::Goal(id) => self.answer_goal(id, answer.clone()),
            }
        }
        match res {
            // Deactivated while it was planned: its callers have their answer, nothing goes out.
            Ok(_) if !self.active => {}
            Ok(out) => self.publish(source, out, &answer),
            Err(e) => {
                self.rejected += 1;
                if let Some(more) = self.once_a_second("not planned") {
                    match source {
                        Source::Stream(_) => say!(self, Warn, "pair not planned: {e}{more}"),
                        Source::Request(_) => {
                            say!(self, Warn, "a goal's cloud not planned: {e}{more}")
                        }
                    }
                }
            }
        }
    }

    fn publish(&mut self, source: Source, out: PairOutput, answer: &Answer) {
        self.published += 1;
        let n = out.grasp_plan.grasps.len();
        let list = GraspList {
            header: out.grasp_plan.header.clone(),
            grasps: answer.grasps.clone(),
        };
        let stream = matches!(source, Source::Stream(_));
        let failed = self.io.publish(out, list, stream);
        if let (Some(what), Some(more)) = (failed.first(), self.once_a_second("unsent")) {
            say!(self, Warn, "{what} not sent ({} of this plan's outputs): a subscriber acknowledges nothing (stalled?){more}", failed.len());
        }
        if let Some(more) = self.once_a_second("plan") {
            let (published, pairs) = (self.published, self.pairs);
            match source {
                Source::Stream(_) => say!(
                    self,
                    Info,
                    "plan {published} of {pairs} pairs: {n} grasps{more}"
                ),
                Source::Request(_) if n == 0 => say!(
                    self,
                    Info,
                    "plan of a goal's cloud: no grasp: {}{more}",
                    answer.error.message
                ),
                Source::Request(_) => say!(self, Info, "plan of a goal's cloud: {n} grasps{more}"),
            }
        }
    }
}

/// Why a request gets no plan while a managed node is inactive.
const INACTIVE: &str = "the node is inactive: activate it (lifecycle_msgs/srv/ChangeState) to plan";

/// At most one log line a second of each kind, counting those left out: a flood of bad clouds
/// or a fast camera must not flood the terminal and `/rosout` (rclcpp's `*_THROTTLE`).
#[derive(Default)]
struct LogLimit {
    kinds: HashMap<&'static str, (std::time::Instant, u64)>,
}

impl LogLimit {
    /// `Some` for a line of `kind` at most once a second, saying how many like it were not
    /// logged.
    fn line(&mut self, kind: &'static str) -> Option<String> {
        self.allow(kind, std::time::Instant::now()).map(|n| {
            if n > 0 {
                format!(" ({n} more like it since the last line)")
            } else {
                String::new()
            }
        })
    }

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
