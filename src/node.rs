//! The ROS 2 node (shell): subscribes to the two striper clouds and to `/tf_static` and `/tf`,
//! pairs the views, plans on a worker thread, and publishes `~/grasp_plan`, `~/markers` and
//! `~/labels/<view>`. While the worker is busy a newer pair replaces the waiting one (counted),
//! so memory stays bounded: one pair planning, at most one waiting.

use crate::config::{PlannerConfig, PlannerParams};
use crate::hand::HandModel;
use crate::msgs::preshape_msgs::msg::GraspPlan;
use crate::msgs::sensor_msgs::msg::PointCloud2;
use crate::msgs::tf2_msgs::msg::TFMessage;
use crate::msgs::visualization_msgs::msg::MarkerArray;
use crate::msgs::RosMessage;
use crate::pairing::{Pairer, Push};
use crate::pipeline::{plan_pair, PairOutput};
use crate::replay::TfBuffer;
use crate::rosargs::{self, RosArgs};
use crate::segmentation::SegmentationParams;
use nalgebra::Isometry3;
use ros2_client::{
    ros2::{policy, QosPolicyBuilder},
    Context, MessageTypeName, Name, NodeName, NodeOptions,
};
use serde::Deserialize;
use std::sync::{Arc, Condvar, Mutex};

/// The node's parameters (ROS 2 parameter names; nested maps are dotted names).
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    pub planning_frame: String,
    /// The striper views' cloud topics (remappable like any topic).
    pub cloud_topics: Vec<String>,
    /// Largest stamp difference within a pair, s.
    pub pair_tolerance: f64,
    /// Plan from one view when the other view's cloud comes too late to pair with it.
    pub plan_single_view: bool,
    pub max_points: u64,
    pub hand: HandModel,
    pub planner: PlannerParams,
    pub segmentation: SegmentationParams,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            planning_frame: "world".into(),
            cloud_topics: vec![
                "/striper/view_a/points".into(),
                "/striper/view_b/points".into(),
            ],
            pair_tolerance: 0.05,
            plan_single_view: false,
            max_points: 1 << 20,
            hand: HandModel::default(),
            planner: PlannerParams::default(),
            segmentation: SegmentationParams::default(),
        }
    }
}

/// Node name, namespace and parameters from `--ros-args` and parameter files.
pub fn configure(
    ros: &RosArgs,
    default_name: &str,
) -> Result<(String, String, NodeParams), String> {
    let name = ros
        .node_name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    let ns = ros.namespace.clone().unwrap_or_else(|| "/".to_string());
    let mut map = serde_yaml_ng::Mapping::new();
    for f in &ros.params_files {
        let text = std::fs::read_to_string(f).map_err(|e| format!("{f}: {e}"))?;
        let p = rosargs::node_parameters(&text, &ns, &name).map_err(|e| format!("{f}: {e}"))?;
        for (k, v) in p {
            map.insert(k, v);
        }
    }
    for (k, v) in &ros.params {
        rosargs::set_dotted(&mut map, k, v.clone());
    }
    let params: NodeParams = serde_yaml_ng::from_value(serde_yaml_ng::Value::Mapping(map))
        .map_err(|e| format!("parameters: {e}"))?;
    params.hand.validate().map_err(|e| e.to_string())?;
    params.planner.validate().map_err(|e| e.to_string())?;
    if params.cloud_topics.is_empty() {
        return Err("parameter cloud_topics: at least one cloud topic".into());
    }
    Ok((name, ns, params))
}

/// The parameters as ROS 2 parameters: nested maps become dotted names.
pub fn declared_parameters(params: &NodeParams) -> Vec<(String, ros2_client::ParameterValue)> {
    use ros2_client::ParameterValue as P;
    use serde_yaml_ng::Value;
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, P)>) {
        let value = match v {
            Value::Mapping(m) => {
                for (k, v) in m {
                    let key = k.as_str().unwrap_or_default();
                    let name = if prefix.is_empty() {
                        key.to_string()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    walk(&name, v, out);
                }
                return;
            }
            Value::Bool(b) => P::Boolean(*b),
            Value::Number(n) if n.is_i64() || n.is_u64() => {
                P::Integer(n.as_i64().unwrap_or(i64::MAX))
            }
            Value::Number(n) => P::Double(n.as_f64().unwrap_or(f64::NAN)),
            Value::String(s) => P::String(s.clone()),
            Value::Sequence(items) if items.iter().all(|i| i.is_string()) => P::StringArray(
                items
                    .iter()
                    .filter_map(|i| i.as_str().map(str::to_string))
                    .collect(),
            ),
            Value::Sequence(items) => {
                P::DoubleArray(items.iter().filter_map(|i| i.as_f64()).collect())
            }
            _ => return,
        };
        out.push((prefix.to_string(), value));
    }
    let mut out = Vec::new();
    if let Ok(v) = serde_yaml_ng::to_value(params) {
        walk("", &v, &mut out);
    }
    out
}

/// ROS_DOMAIN_ID and whether discovery stays on this host (ROS_LOCALHOST_ONLY=1 or
/// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
pub fn dds_environment() -> Result<(u16, bool), String> {
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(format!("ROS_DOMAIN_ID={v} is not a domain id (0..=232)"))?,
        _ => 0,
    };
    let local = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v == "1")
        || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .is_ok_and(|v| v.eq_ignore_ascii_case("LOCALHOST"));
    Ok((domain, local))
}

pub fn context() -> Result<Context, String> {
    let (domain, local) = dds_environment()?;
    let mut b = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain);
    if local {
        b = b.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
    }
    let dp = b.build().map_err(|e| format!("DDS participant: {e:?}"))?;
    Context::from_domain_participant(dp).map_err(|e| format!("ROS 2 context: {e:?}"))
}

pub fn reliable(depth: i32) -> ros2_client::QosProfile {
    let q = QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::ros2::Duration::from_millis(100),
        })
        .history(policy::History::KeepLast { depth })
        .durability(policy::Durability::Volatile)
        .build();
    (&q).into()
}

pub fn latched() -> ros2_client::QosProfile {
    let q = QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::ros2::Duration::from_millis(100),
        })
        .history(policy::History::KeepLast { depth: 100 })
        .durability(policy::Durability::TransientLocal)
        .build();
    (&q).into()
}

/// The QoS the command-line tools (play, echo, record) use on a topic: latched for /tf_static,
/// as tf2's static broadcaster publishes it, reliable with a short history elsewhere.
fn tool_qos(topic: &str) -> ros2_client::QosProfile {
    if topic == "/tf_static" {
        latched()
    } else {
        reliable(10)
    }
}

/// A plain node named `/name` for a command-line tool, on its own DDS participant.
fn tool_node(name: &str) -> Result<ros2_client::Node, String> {
    context()?
        .new_node(
            NodeName::new("/", name).map_err(|e| format!("node name {name}: {e:?}"))?,
            NodeOptions::new(),
        )
        .map_err(|e| format!("node {name}: {e:?}"))
}

fn runtime(workers: usize) -> Result<tokio::runtime::Runtime, String> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers)
        .enable_all()
        .build()
        .map_err(|e| format!("tokio runtime: {e}"))
}

/// The refusals whose transform (parent, child) has not been refused before: /tf may repeat a
/// bad transform at 100 Hz, and the log should say so once.
fn first_refusals(
    warned: &mut std::collections::HashSet<(String, String)>,
    refused: Vec<crate::replay::RefusedTransform>,
) -> Vec<crate::replay::RefusedTransform> {
    refused
        .into_iter()
        .filter(|r| warned.insert((r.parent.clone(), r.child.clone())))
        .collect()
}

/// One slot for the worker: the pair waiting to be planned; a newer pair replaces it.
#[derive(Default)]
struct Slot {
    pending: Option<Vec<(PointCloud2, Isometry3<f64>)>>,
    replaced: u64,
    stop: bool,
}

pub fn type_name(full: &str) -> MessageTypeName {
    let pkg = full.split('/').next().unwrap_or_default();
    let name = full.rsplit('/').next().unwrap_or_default();
    MessageTypeName::new(pkg, name)
}

fn topic_name(full: &str) -> Result<Name, String> {
    Name::parse(full).map_err(|e| format!("topic name {full}: {e:?}"))
}

/// A subscription on `topic` for messages of type `T` (its DDS type name from the .msg).
fn subscribe<T: crate::msgs::RosMessage + 'static>(
    node: &mut ros2_client::Node,
    topic: &str,
    qos: ros2_client::QosProfile,
) -> Result<ros2_client::Subscription<T>, String> {
    let t = node
        .create_topic(&topic_name(topic)?, type_name(T::TYPE_NAME), &qos)
        .map_err(|e| format!("topic {topic}: {e:?}"))?;
    node.create_subscription::<T>(&t, None)
        .map_err(|e| format!("subscribing to {topic}: {e:?}"))
}

/// A publisher on `topic` for messages of type `T`.
fn publish<T: crate::msgs::RosMessage>(
    node: &mut ros2_client::Node,
    topic: &str,
    qos: ros2_client::QosProfile,
) -> Result<ros2_client::Publisher<T>, String> {
    let t = node
        .create_topic(&topic_name(topic)?, type_name(T::TYPE_NAME), &qos)
        .map_err(|e| format!("topic {topic}: {e:?}"))?;
    node.create_publisher::<T>(&t, None)
        .map_err(|e| format!("publishing on {topic}: {e:?}"))
}

/// Runs the node until SIGINT or SIGTERM.
pub fn run(ros: &RosArgs) -> Result<(), String> {
    let (name, ns, params) = configure(ros, "preshape")?;
    let cfg = PlannerConfig {
        hand: params.hand,
        planner: params.planner,
    };
    let ctx = context()?;
    // Parameters are visible through the parameter services; they are fixed while the node
    // runs (the validator accepts only the values the node started with).
    let declared = declared_parameters(&params);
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
    let mut node = ctx
        .new_node(
            NodeName::new(&ns, &name).map_err(|e| format!("node name: {e:?}"))?,
            options,
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let resolve = |t: &str| rosargs::resolve(t, &ns, &name, &ros.remaps);
    let cloud_topics: Vec<String> = params.cloud_topics.iter().map(|t| resolve(t)).collect();
    let out_plan = resolve("~/grasp_plan");
    let out_markers = resolve("~/markers");
    let mut cloud_subs = Vec::new();
    for t in &cloud_topics {
        cloud_subs.push(subscribe::<PointCloud2>(&mut node, t, reliable(2))?);
    }
    let tf_static = subscribe::<TFMessage>(&mut node, "/tf_static", latched())?;
    let tf_sub = subscribe::<TFMessage>(&mut node, "/tf", reliable(100))?;
    let plan_pub = publish::<GraspPlan>(&mut node, &out_plan, reliable(10))?;
    let markers_pub = publish::<MarkerArray>(&mut node, &out_markers, reliable(10))?;
    let mut label_pubs = Vec::new();
    for t in &params.cloud_topics {
        let view = t
            .trim_matches('/')
            .split('/')
            .rev()
            .find(|s| *s != "points")
            .unwrap_or("view")
            .to_string();
        label_pubs.push(publish::<PointCloud2>(
            &mut node,
            &resolve(&format!("~/labels/{view}")),
            reliable(2),
        )?);
    }
    eprintln!(
        "[preshape] node {ns}{}{name} on DDS; clouds {cloud_topics:?} -> {out_plan}, {out_markers}",
        if ns.ends_with('/') { "" } else { "/" }
    );

    // The worker: plans the waiting pair, hands results back to the event loop.
    let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
    let (tx, mut rx) = tokio::sync::mpsc::channel::<Result<PairOutput, String>>(4);
    let worker = {
        let slot = slot.clone();
        let (frame, seg, maxp) = (
            params.planning_frame.clone(),
            params.segmentation,
            params.max_points,
        );
        std::thread::spawn(move || loop {
            let job = {
                let (m, cv) = &*slot;
                let mut s = m.lock().expect("slot lock");
                while s.pending.is_none() && !s.stop {
                    s = cv.wait(s).expect("slot lock");
                }
                if s.stop {
                    return;
                }
                s.pending.take().expect("a pending pair")
            };
            let refs: Vec<(&PointCloud2, Isometry3<f64>)> =
                job.iter().map(|(c, p)| (c, *p)).collect();
            let res = plan_pair(&refs, &frame, &cfg, &seg, maxp).map_err(|e| e.to_string());
            if tx.blocking_send(res).is_err() {
                return;
            }
        })
    };

    let rt = runtime(2)?;
    let spinner = node.spinner().map_err(|e| format!("spinner: {e:?}"))?;
    // Logs go to the terminal and to /rosout.
    macro_rules! say {
        ($lvl:ident, $($arg:tt)+) => {{
            let text = format!($($arg)+);
            eprintln!("[preshape] {text}");
            ros2_client::rosout!(node, ros2_client::ros2::LogLevel::$lvl, "{}", text);
        }};
    }
    let result = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let mut tf = TfBuffer::default();
        let mut tf_warned = std::collections::HashSet::new();
        let mut pairer = Pairer::new(cloud_subs.len(), params.pair_tolerance, params.max_points);
        pairer.single_view = params.plan_single_view;
        let (mut pairs, mut rejected, mut published) = (0u64, 0u64, 0u64);
        let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).map_err(|e| e.to_string())?;
        let recv_cloud = |i: usize| cloud_subs[i].async_take();
        loop {
            let take_any = async {
                // Whichever view's cloud arrives first.
                let futs: Vec<_> = (0..cloud_subs.len()).map(|i| Box::pin(async move { (i, recv_cloud(i).await) })).collect();
                futures_select_all(futs).await
            };
            tokio::select! {
                _ = tokio::signal::ctrl_c() => break,
                _ = sigterm.recv() => break,
                m = tf_static.async_take() => if let Ok((m, _)) = m {
                    for why in first_refusals(&mut tf_warned, tf.add(&m)) {
                        say!(Warn, "/tf_static: {why} (logged once per transform)");
                    }
                },
                m = tf_sub.async_take() => if let Ok((m, _)) = m {
                    for why in first_refusals(&mut tf_warned, tf.add(&m)) {
                        say!(Warn, "/tf: {why} (logged once per transform)");
                    }
                },
                (view, m) = take_any => {
                    let Ok((cloud, _)) = m else { continue };
                    let frame = cloud.header.frame_id.clone();
                    match pairer.push(view, cloud, 0) {
                        Push::Waiting => {}
                        Push::Rejected(why) => {
                            rejected += 1;
                            say!(Warn, "{} ({frame}): {why} [{rejected} rejected]", cloud_topics[view]);
                        }
                        Push::Pair(pair) => {
                            let mut with_pose = Vec::new();
                            let wanted = pair.len();
                            for (c, _) in pair {
                                match tf.lookup(&c.header.frame_id, &params.planning_frame) {
                                    Some(p) => with_pose.push((c, p)),
                                    None => {
                                        rejected += 1;
                                        say!(Warn, "no transform from {} to {} yet [{rejected} rejected]", c.header.frame_id, params.planning_frame);
                                    }
                                }
                            }
                            if with_pose.len() == wanted {
                                pairs += 1;
                                let (m, cv) = &*slot;
                                let mut s = m.lock().expect("slot lock");
                                if s.pending.replace(with_pose).is_some() {
                                    s.replaced += 1;
                                    say!(Info, "worker busy: a newer pair replaced the waiting one [{} replaced]", s.replaced);
                                }
                                cv.notify_one();
                            }
                        }
                    }
                }
                r = rx.recv() => match r {
                    Some(Ok(out)) => {
                        published += 1;
                        let n = out.grasp_plan.grasps.len();
                        let _ = plan_pub.publish(out.grasp_plan);
                        let _ = markers_pub.publish(out.markers);
                        for (p, l) in label_pubs.iter().zip(out.labels) {
                            let _ = p.publish(l);
                        }
                        say!(Info, "plan {published} of {pairs} pairs: {n} grasps");
                    }
                    Some(Err(e)) => { rejected += 1; say!(Warn, "pair not planned: {e}"); }
                    None => break,
                },
            }
        }
        node.stop_spinner();
        let _ = spin.await;
        Ok::<(), String>(())
    });
    {
        let (m, cv) = &*slot;
        m.lock().expect("slot lock").stop = true;
        cv.notify_all();
    }
    let _ = worker.join();
    eprintln!("[preshape] shut down");
    result
}

/// The first of several futures to finish (a small select_all, to avoid another dependency).
async fn futures_select_all<F: std::future::Future + Unpin>(mut futs: Vec<F>) -> F::Output {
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

// `with_known_type!(name, T => body, otherwise)`: the message types `play`, `echo` and `record`
// know, by ROS 2 type name; build.rs writes one arm per type under msg/.
include!(concat!(env!("OUT_DIR"), "/known_types.rs"));

type Sender = Box<dyn Fn(&[u8]) -> Result<(), String>>;

/// Publishes a bag's messages on DDS with their recorded timing (like `ros2 bag play`), after
/// `delay` seconds for discovery. Topics of unknown types are skipped with a warning.
pub fn play(path: &std::path::Path, delay: f64, rate: f64) -> Result<(), String> {
    // Two passes over the memory-mapped bag, one message at a time: the topics first (their
    // publishers must exist before the discovery delay), then the publishing.
    let reader = crate::bag::BagReader::open(path).map_err(|e| e.to_string())?;
    let mut channels: Vec<(String, String)> = Vec::new();
    let (mut t0, mut stopped) = (None, None);
    for m in reader.messages() {
        match m {
            Ok(m) => {
                t0.get_or_insert(m.log_time);
                if !channels.iter().any(|(t, _)| *t == m.topic) {
                    channels.push((m.topic, m.schema_name));
                }
            }
            Err(e) => stopped = Some(e.to_string()),
        }
    }
    let mut node = tool_node("preshape_play")?;
    let mut senders: std::collections::HashMap<String, Sender> = std::collections::HashMap::new();
    for (name, schema_name) in &channels {
        let topic = node
            .create_topic(&topic_name(name)?, type_name(schema_name), &tool_qos(name))
            .map_err(|e| format!("{e:?}"))?;
        let sender: Option<Sender> = with_known_type!(schema_name.as_str(), T => {
            let p = node.create_publisher::<T>(&topic, None).map_err(|e| format!("{e:?}"))?;
            Some(Box::new(move |data: &[u8]| {
                let msg: T = crate::msgs::decode(data).map_err(|e| e.to_string())?;
                p.publish(msg).map_err(|e| format!("{e:?}"))
            }) as Sender)
        }, {
            eprintln!("[play] skipping {name} ({schema_name}): type not known to preshape");
            None
        });
        if let Some(s) = sender {
            senders.insert(name.clone(), s);
        }
    }
    let rt = runtime(1)?;
    let spinner = node.spinner().map_err(|e| format!("{e:?}"))?;
    let mut published = 0usize;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        tokio::time::sleep(std::time::Duration::from_secs_f64(delay.max(0.0))).await;
        let start = tokio::time::Instant::now();
        let t0 = t0.unwrap_or(0);
        for m in reader.messages() {
            // A read error ends the bag (the first pass has kept it for the report).
            let Ok(m) = m else { break };
            published += 1;
            let due = start
                + std::time::Duration::from_nanos(
                    ((m.log_time.saturating_sub(t0)) as f64 / rate.max(1e-3)) as u64,
                );
            tokio::time::sleep_until(due).await;
            if let Some(s) = senders.get(&m.topic) {
                if let Err(e) = s(&m.data) {
                    eprintln!("[play] {}: {e}", m.topic);
                }
            }
        }
        // Give reliable writers time to deliver before the participant goes away.
        tokio::time::sleep(std::time::Duration::from_secs(1)).await;
        node.stop_spinner();
        let _ = spin.await;
    });
    eprintln!(
        "[play] published {published} messages from {}",
        path.display()
    );
    match stopped {
        Some(why) => Err(format!("reading stopped after {published} messages: {why}")),
        None => Ok(()),
    }
}

/// YAML of a message, with any array longer than 32 elements shown by its length (as
/// `ros2 topic echo` does with --no-arr for long data).
pub fn to_yaml<T: serde::Serialize>(msg: &T) -> String {
    fn elide(v: serde_yaml_ng::Value) -> serde_yaml_ng::Value {
        use serde_yaml_ng::Value;
        match v {
            Value::Sequence(s) if s.len() > 32 => {
                Value::String(format!("<sequence of {} elements>", s.len()))
            }
            Value::Sequence(s) => Value::Sequence(s.into_iter().map(elide).collect()),
            Value::Mapping(m) => {
                Value::Mapping(m.into_iter().map(|(k, v)| (k, elide(v))).collect())
            }
            other => other,
        }
    }
    let v = serde_yaml_ng::to_value(msg).unwrap_or(serde_yaml_ng::Value::Null);
    serde_yaml_ng::to_string(&elide(v)).unwrap_or_default()
}

/// Prints a topic's messages as YAML (like `ros2 topic echo`), `count` of them (0: until
/// interrupted), or fails after `timeout` seconds without one.
pub fn echo(topic: &str, ty: &str, count: usize, timeout: f64) -> Result<(), String> {
    let node = tool_node(&format!("preshape_echo_{}", std::process::id()))?;
    let rt = runtime(1)?;
    if ty == "rcl_interfaces/msg/Log" {
        return echo_as::<ros2_client::Log>(node, ty, rt, topic, count, timeout);
    }
    with_known_type!(ty, T => echo_as::<T>(node, ty, rt, topic, count, timeout), Err(format!("echo: unknown type {ty}")))
}

fn echo_as<T: serde::de::DeserializeOwned + serde::Serialize + 'static>(
    mut node: ros2_client::Node,
    ty: &str,
    rt: tokio::runtime::Runtime,
    topic: &str,
    count: usize,
    timeout: f64,
) -> Result<(), String> {
    let t = node
        .create_topic(&topic_name(topic)?, type_name(ty), &tool_qos(topic))
        .map_err(|e| format!("{e:?}"))?;
    let sub = node
        .create_subscription::<T>(&t, None)
        .map_err(|e| format!("{e:?}"))?;
    let spinner = node.spinner().map_err(|e| format!("{e:?}"))?;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let mut seen = 0usize;
        let res = loop {
            let next = tokio::time::timeout(
                std::time::Duration::from_secs_f64(timeout),
                sub.async_take(),
            );
            tokio::select! {
                _ = tokio::signal::ctrl_c() => break Ok(()),
                r = next => match r {
                    Err(_) => break Err(format!("no message on {topic} within {timeout} s")),
                    Ok(Err(e)) => eprintln!("[echo] {e:?}"),
                    Ok(Ok((m, _))) => {
                        println!("{}---", to_yaml(&m));
                        seen += 1;
                        if count > 0 && seen >= count {
                            break Ok(());
                        }
                    }
                },
            }
        };
        node.stop_spinner();
        let _ = spin.await;
        res
    })
}

/// Records topics into an MCAP bag (like `ros2 bag record`) until SIGINT, SIGTERM or `duration`
/// seconds. `topics` pairs each topic with its type (`pkg/msg/Type`, one preshape knows).
pub fn record(
    out: &std::path::Path,
    topics: &[(String, String)],
    duration: Option<f64>,
) -> Result<(), String> {
    use crate::bag::{BagMessage, BagWriter};
    let mut node = tool_node(&format!("preshape_record_{}", std::process::id()))?;
    let rt = runtime(2)?;
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<BagMessage>();
    let _guard = rt.enter();
    for (topic, ty) in topics {
        let t = node
            .create_topic(&topic_name(topic)?, type_name(ty), &tool_qos(topic))
            .map_err(|e| format!("{e:?}"))?;
        with_known_type!(ty.as_str(), T => {
            let sub = node.create_subscription::<T>(&t, None).map_err(|e| format!("{e:?}"))?;
            let (tx, topic) = (tx.clone(), topic.clone());
            tokio::spawn(async move {
                while let Ok((m, _)) = sub.async_take().await {
                    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
                    let msg = BagMessage {
                        topic: topic.clone(),
                        schema_name: <T as RosMessage>::TYPE_NAME.into(),
                        schema_encoding: "ros2msg".into(),
                        schema_data: <T as RosMessage>::DEFINITION.as_bytes().to_vec(),
                        message_encoding: "cdr".into(),
                        log_time: now,
                        publish_time: now,
                        data: crate::msgs::encode(&m),
                    };
                    if tx.send(msg).is_err() {
                        break;
                    }
                }
            });
        }, return Err(format!("record: type {ty} of {topic} is not one preshape knows")));
    }
    drop(tx);
    let mut w = BagWriter::create(out).map_err(|e| e.to_string())?;
    let spinner = node.spinner().map_err(|e| format!("{e:?}"))?;
    let n = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .map_err(|e| e.to_string())?;
        let stop = tokio::time::sleep(std::time::Duration::from_secs_f64(duration.unwrap_or(1e9)));
        tokio::pin!(stop);
        let mut n = 0usize;
        loop {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => break,
                _ = sigterm.recv() => break,
                _ = &mut stop => break,
                m = rx.recv() => match m {
                    Some(m) => { w.write_raw(&m).map_err(|e| e.to_string())?; n += 1; }
                    None => break,
                },
            }
        }
        node.stop_spinner();
        let _ = spin.await;
        Ok::<usize, String>(n)
    })?;
    w.finish().map_err(|e| e.to_string())?;
    eprintln!("[record] {n} messages to {}", out.display());
    Ok(())
}

/// The type of a topic by its usual name (what `echo` and `record` assume when not told).
pub fn guess_type(topic: &str) -> &'static str {
    if topic.ends_with("grasp_plan") {
        "preshape_msgs/msg/GraspPlan"
    } else if topic.ends_with("markers") {
        "visualization_msgs/msg/MarkerArray"
    } else if topic.starts_with("/tf") {
        "tf2_msgs/msg/TFMessage"
    } else {
        "sensor_msgs/msg/PointCloud2"
    }
}

/// Lists a node's parameters, or prints the values of `names` (like `ros2 param list/get`),
/// through its parameter services.
pub fn param(target: &str, names: &[String], timeout: f64) -> Result<Vec<String>, String> {
    use ros2_client::rcl_interfaces::{
        GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    };
    use ros2_client::{ServiceMapping, ServiceTypeName};
    let mut node = tool_node(&format!("preshape_param_{}", std::process::id()))?;
    let qos = reliable(10);
    let (ns, base) = target
        .rsplit_once('/')
        .map(|(a, b)| (if a.is_empty() { "/" } else { a }, b))
        .unwrap_or(("/", target));
    let svc = |s: &str| {
        Name::new(&format!("{}/{base}", ns.trim_end_matches('/')), s).map_err(|e| format!("{e:?}"))
    };
    let rt = runtime(1)?;
    let spinner = node.spinner().map_err(|e| format!("{e:?}"))?;
    let list = node
        .create_client::<ListParametersRequest, ListParametersResponse>(
            ServiceMapping::Enhanced,
            &svc("list_parameters")?,
            &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
            qos.clone(),
            qos.clone(),
        )
        .map_err(|e| format!("{e:?}"))?;
    let get = node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &svc("get_parameters")?,
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            qos.clone(),
            qos,
        )
        .map_err(|e| format!("{e:?}"))?;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let deadline = std::time::Duration::from_secs_f64(timeout);
        let res = tokio::time::timeout(deadline, async {
            // Retry until the service is discovered.
            loop {
                if names.is_empty() {
                    if let Ok(id) = list
                        .async_send_request(ListParametersRequest {
                            prefixes: vec![],
                            depth: 0,
                        })
                        .await
                    {
                        if let Ok(Ok(r)) = tokio::time::timeout(
                            std::time::Duration::from_secs(2),
                            list.async_receive_response(id),
                        )
                        .await
                        {
                            return r.result.names;
                        }
                    }
                } else if let Ok(id) = get
                    .async_send_request(GetParametersRequest {
                        names: names.to_vec(),
                    })
                    .await
                {
                    if let Ok(Ok(r)) = tokio::time::timeout(
                        std::time::Duration::from_secs(2),
                        get.async_receive_response(id),
                    )
                    .await
                    {
                        return names
                            .iter()
                            .zip(r.values)
                            .map(|(n, v)| {
                                format!("{n}: {:?}", ros2_client::ParameterValue::from(v))
                            })
                            .collect();
                    }
                }
                tokio::time::sleep(std::time::Duration::from_millis(200)).await;
            }
        })
        .await
        .map_err(|_| format!("no answer from {target}'s parameter services within {timeout} s"));
        node.stop_spinner();
        let _ = spin.await;
        res
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_declared_with_a_dotted_name() {
        let d = declared_parameters(&NodeParams::default());
        let names: Vec<&str> = d.iter().map(|(n, _)| n.as_str()).collect();
        for want in [
            "planning_frame",
            "pair_tolerance",
            "hand.leeway",
            "hand.link_lengths",
            "hand.joint_limits.abduction",
            "planner.sampling_resolution",
            "segmentation.window",
        ] {
            assert!(names.contains(&want), "{want} missing from {names:?}");
        }
        let leeway = d.iter().find(|(n, _)| n == "hand.leeway").unwrap();
        assert_eq!(leeway.1, ros2_client::ParameterValue::Double(0.005));
    }

    #[test]
    fn every_message_file_names_a_type_play_echo_and_record_know() {
        // Type names from the .msg files themselves, not from the generated code.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
        let mut names = Vec::new();
        let mut add = |dir: std::path::PathBuf, pkg: &str| {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "msg") {
                    let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
                    names.push(format!("{pkg}/msg/{stem}"));
                }
            }
        };
        add(root.join("msg"), "preshape_msgs");
        for e in std::fs::read_dir(root.join("standard")).unwrap() {
            let p = e.unwrap().path();
            if !p.is_dir() {
                continue;
            }
            let pkg = p.file_name().unwrap().to_string_lossy().into_owned();
            add(p, &pkg);
        }
        assert!(names.len() >= 27, "{names:?}");
        for name in &names {
            let resolved: Option<&str> =
                with_known_type!(name.as_str(), T => Some(<T as RosMessage>::TYPE_NAME), None);
            assert_eq!(resolved, Some(name.as_str()));
        }
        let unknown: Option<&str> = with_known_type!("nav_msgs/msg/Odometry", T => Some(<T as RosMessage>::TYPE_NAME), None);
        assert_eq!(unknown, None);
    }
}
