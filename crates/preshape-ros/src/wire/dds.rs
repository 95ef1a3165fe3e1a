//! The DDS participant as ROS 2 users expect it (ROS_DOMAIN_ID, localhost-only discovery), and
//! the small steps every node and tool takes on it: nodes, topics, runtimes.

use crate::wire::msgs::RosMessage;
use crate::RosError;
use ros2_client::dds::rustdds::{DomainParticipant, Topic, TopicKind};
use ros2_client::qos::History;
use ros2_client::ros2::{policy, QosPolicies, QosPolicyBuilder};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

/// ROS_DOMAIN_ID and whether discovery stays on this host (ROS_LOCALHOST_ONLY=1 or
/// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). ros2-client reads neither.
pub fn dds_environment() -> Result<(u16, bool), RosError> {
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(RosError::DomainId(v))?,
        _ => 0,
    };
    let local = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v == "1")
        || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .is_ok_and(|v| v.eq_ignore_ascii_case("LOCALHOST"));
    Ok((domain, local))
}

/// The files of an SROS2 enclave, as `ros2 security create_enclave` writes them.
const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// SROS2 as rcl reads it: with `ROS_SECURITY_ENABLE=true`, the enclave directory
/// `$ROS_SECURITY_KEYSTORE/enclaves/<enclave>`, the enclave from
/// `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--enclave`, else `/`. With
/// `ROS_SECURITY_STRATEGY=Enforce` a missing keystore or file is an error; otherwise
/// (Permissive, rcl's default) the participant runs without security and says so.
pub fn security_enclave(enclave: Option<&str>) -> Result<Option<std::path::PathBuf>, RosError> {
    let var = |n: &str| std::env::var(n).ok().filter(|v| !v.is_empty());
    if var("ROS_SECURITY_ENABLE").as_deref() != Some("true") {
        return Ok(None);
    }
    let enforce = var("ROS_SECURITY_STRATEGY").as_deref() == Some("Enforce");
    let missing = |why: String| match enforce {
        true => Err(RosError::Security(why)),
        false => {
            eprintln!("[preshape] SROS2 (Permissive): {why}; running without security");
            Ok(None)
        }
    };
    let Some(keystore) = var("ROS_SECURITY_KEYSTORE") else {
        return missing("ROS_SECURITY_KEYSTORE is not set".into());
    };
    let enclave = var("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .or(enclave.map(str::to_string))
        .unwrap_or_else(|| "/".into());
    if !enclave.starts_with('/') || enclave.split('/').any(|p| p == "..") {
        return Err(RosError::Security(format!(
            "enclave {enclave:?} is not an absolute name"
        )));
    }
    let dir = std::path::Path::new(&keystore)
        .join("enclaves")
        .join(enclave.trim_start_matches('/'));
    let absent: Vec<&str> = ENCLAVE_FILES
        .iter()
        .copied()
        .filter(|f| !dir.join(f).is_file())
        .collect();
    if !absent.is_empty() {
        return missing(format!(
            "enclave {enclave} ({}) lacks {}",
            dir.display(),
            absent.join(", ")
        ));
    }
    Ok(Some(dir))
}

/// A ROS 2 context on a new DDS participant in the environment's domain.
pub fn context() -> Result<Context, RosError> {
    context_in(None)
}

/// A ROS 2 context on a new DDS participant in the environment's domain, an authenticated
/// one in `enclave` (or the environment's) when SROS2 is enabled ([`security_enclave`]).
pub fn context_in(enclave: Option<&str>) -> Result<Context, RosError> {
    let (domain, local) = dds_environment()?;
    let mut b = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain);
    if local {
        b = b.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
    }
    if let Some(dir) = security_enclave(enclave)? {
        use ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles as Files;
        // sros2 writes the enclave's key unencrypted.
        b = b.builtin_security(Files::with_ros_default_names(dir, String::new()));
    }
    let dp = b.build().map_err(|e| RosError::dds("DDS participant", e))?;
    Context::from_domain_participant(dp).map_err(|e| RosError::dds("ROS 2 context", e))
}

/// A ROS 2 node with the DDS participant under it. Topics are made on the participant itself
/// ([`topic`]), so they carry the resource limits that ros2-client's QoS profiles cannot express.
pub(crate) struct DdsNode {
    node: ros2_client::Node,
    name: NodeName,
    participant: DomainParticipant,
}

impl DdsNode {
    /// Node `name` with `options` on a new participant ([`context_in`] `enclave`).
    pub(crate) fn new(
        name: NodeName,
        options: NodeOptions,
        enclave: Option<&str>,
    ) -> Result<Self, RosError> {
        let ctx = context_in(enclave)?;
        let participant = ctx.domain_participant();
        let node = ctx
            .new_node(name.clone(), options)
            .map_err(|e| RosError::dds(format!("node {}", name.base_name()), e))?;
        Ok(Self {
            node,
            name,
            participant,
        })
    }
}

impl std::ops::Deref for DdsNode {
    type Target = ros2_client::Node;
    fn deref(&self) -> &Self::Target {
        &self.node
    }
}

impl std::ops::DerefMut for DdsNode {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.node
    }
}

/// A plain node named `/name` for a command-line tool, on its own DDS participant.
pub(crate) fn tool_node(name: &str) -> Result<DdsNode, RosError> {
    let node_name =
        NodeName::new("/", name).map_err(|e| RosError::dds(format!("node name {name}"), e))?;
    DdsNode::new(node_name, NodeOptions::new(), None)
}

/// A multi-threaded tokio runtime with `workers` threads.
pub(crate) fn runtime(workers: usize) -> Result<tokio::runtime::Runtime, RosError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers)
        .enable_all()
        .build()
        .map_err(|source| RosError::Io {
            what: "tokio runtime",
            source,
        })
}

/// SIGINT and SIGTERM, listened to from the moment this is made. (A `tokio::signal::ctrl_c()`
/// made afresh on each turn of an event loop misses a signal that comes between two turns: a
/// node polling 100 times a second then ignores a SIGINT now and then.)
pub(crate) struct Shutdown {
    int: tokio::signal::unix::Signal,
    term: tokio::signal::unix::Signal,
}

impl Shutdown {
    /// Starts listening.
    pub(crate) fn listen() -> Result<Self, RosError> {
        use tokio::signal::unix::{signal, SignalKind};
        let on = |kind: SignalKind, what: &'static str| {
            signal(kind).map_err(|source| RosError::Io { what, source })
        };
        Ok(Shutdown {
            int: on(SignalKind::interrupt(), "SIGINT handler")?,
            term: on(SignalKind::terminate(), "SIGTERM handler")?,
        })
    }

    /// Waits for either signal.
    pub(crate) async fn recv(&mut self) {
        tokio::select! {
            _ = self.int.recv() => {}
            _ = self.term.recv() => {}
        }
    }
}

/// The DDS type name of a ROS 2 type name (`pkg/msg/Type`).
pub fn type_name(full: &str) -> MessageTypeName {
    let pkg = full.split('/').next().unwrap_or_default();
    let name = full.rsplit('/').next().unwrap_or_default();
    MessageTypeName::new(pkg, name)
}

/// Which end of a topic an endpoint is: the two are bounded differently ([`topic`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum End {
    Reader,
    Writer,
}

/// Unacknowledged samples a reliable writer of keep-last `depth` may hold before a write waits
/// (or fails, with no blocking time): its depth, as a DDS keep-last history holds, but at least
/// 8, room for a few periods of acknowledgement delay on the two-deep cloud topics.
pub(crate) fn writer_window(depth: usize) -> usize {
    depth.max(8)
}

/// A topic of ROS 2 type `ty` on `node`, for the `end` that will be made on it.
///
/// Made on the participant, not through ros2-client, whose QoS profile has no resource limits,
/// and readers and writers made on the topic with no QoS of their own take its limits. Without
/// them RustDDS 0.15 lets a reliable writer hold 8192 samples no reader has acknowledged (one
/// stalled subscriber of `~/labels/*` grew the node by 1.5 GB in a minute, and `play` grew by
/// gigabytes when the node fell behind), and keeps 64 samples in every topic cache whatever the
/// depth. So a reader's topic keeps `depth` samples and a writer's window is
/// [`writer_window`]`(depth)`. RustDDS makes a full window wait for acknowledgements rather
/// than drop the oldest sample as DDS's keep-last writers do, which is why the node's outputs
/// are published without blocking ([`crate::wire::qos`]).
pub(crate) fn topic(
    node: &mut DdsNode,
    name: &str,
    ty: &str,
    qos: &QosProfile,
    end: End,
) -> Result<Topic, RosError> {
    let parsed = Name::parse(name).map_err(|e| RosError::topic(name, e))?;
    let dds_name = parsed.to_dds_name("rt", &node.name, "");
    announce_type_hash(&dds_name, ty);
    node.participant
        .create_topic(
            dds_name,
            type_name(ty).dds_msg_type(),
            &bounded(qos, end),
            TopicKind::NoKey,
        )
        .map_err(|e| RosError::topic(name, e))
}

/// Endpoints made on DDS topic `dds_name` announce the REP 2011 hash of ROS 2 type `ty` in
/// their USER_DATA (`typehash=RIHS01_…;`), as rmw_fastrtps and rmw_cyclonedds do: their peers
/// then report a valid hash for each of the node's endpoints, where they reported it invalid.
pub(crate) fn announce_type_hash(dds_name: &str, ty: &str) {
    if let Some(hash) = crate::wire::msgs::type_hash_of(ty) {
        crate::wire::type_description::record_in_use(&hash, ty);
        let user_data = format!("typehash={hash};").into_bytes();
        ros2_client::dds::rustdds::set_user_data(dds_name, user_data);
    }
}

/// The endpoints of ROS 2 service type `srv` (`pkg/srv/Type`, or an action's
/// `pkg/action/Type_SendGoal`) at fully qualified `service`, a server's or a client's, announce
/// the hash of the request type on its request topic and of the response type on its reply
/// topic, as rmw does.
pub(crate) fn announce_service_hashes(service: &str, srv: &str) {
    let request = crate::wire::qos::request_topic(service);
    announce_type_hash(&request, &format!("{srv}_Request"));
    announce_type_hash(&format!("rr{service}Reply"), &format!("{srv}_Response"));
}

/// What a server of `srv` at fully qualified `service` needs before ros2-client makes it:
/// requests over `request_bytes` dropped unread ([`crate::wire::qos::limit_requests`]) and
/// its topics' type hashes.
pub(crate) fn prepare_server(service: &str, srv: &str, request_bytes: usize) {
    crate::wire::qos::limit_requests(service, request_bytes);
    announce_service_hashes(service, srv);
}

/// `qos` as DDS policies, with the resource limits of its keep-last depth at `end`.
pub(crate) fn bounded(qos: &QosProfile, end: End) -> QosPolicies {
    let base = QosPolicies::from(qos);
    let History::KeepLast { depth } = qos.history else {
        return base;
    };
    let depth = depth.max(1);
    let samples = match end {
        End::Reader => depth,
        End::Writer => writer_window(depth),
    };
    let samples = i32::try_from(samples).unwrap_or(i32::MAX);
    base.modify_by(
        &QosPolicyBuilder::new()
            .resource_limits(policy::ResourceLimits {
                max_samples: samples,
                max_instances: 1,
                max_samples_per_instance: samples,
            })
            .build(),
    )
}

/// A subscription on `name` for messages of type `T` (its DDS type name from the .msg).
pub(crate) fn subscribe<T: RosMessage + 'static>(
    node: &mut DdsNode,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Subscription<T>, RosError> {
    let t = topic(node, name, T::TYPE_NAME, &qos, End::Reader)?;
    let made = node.create_subscription::<T>(&t, None);
    made.map_err(|e| endpoint_error(name, "subscribing", e))
}

/// A publisher of one of the node's outputs on `name`, for messages of type `T`: it never waits
/// for a subscriber ([`crate::wire::qos::never_waiting`]).
pub(crate) fn publisher<T: RosMessage>(
    node: &mut DdsNode,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Publisher<T>, RosError> {
    let qos = crate::wire::qos::never_waiting(qos);
    let t = topic(node, name, T::TYPE_NAME, &qos, End::Writer)?;
    let made = node.create_publisher::<T>(&t, None);
    made.map_err(|e| endpoint_error(name, "publishing", e))
}

fn endpoint_error(topic: &str, doing: &str, e: impl std::fmt::Debug) -> RosError {
    RosError::Topic {
        topic: topic.to_string(),
        reason: format!("{doing}: {e:?}"),
    }
}
