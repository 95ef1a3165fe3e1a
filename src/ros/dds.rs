//! The DDS participant as ROS 2 users expect it (ROS_DOMAIN_ID, localhost-only discovery), and
//! the small steps every node and tool takes on it: nodes, topics, runtimes.

use crate::ros::msgs::RosMessage;
use crate::ros::RosError;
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

/// A ROS 2 context on a new DDS participant in the environment's domain.
pub fn context() -> Result<Context, RosError> {
    let (domain, local) = dds_environment()?;
    let mut b = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain);
    if local {
        b = b.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
    }
    let dp = b.build().map_err(|e| RosError::dds("DDS participant", e))?;
    Context::from_domain_participant(dp).map_err(|e| RosError::dds("ROS 2 context", e))
}

/// A plain node named `/name` for a command-line tool, on its own DDS participant.
pub(crate) fn tool_node(name: &str) -> Result<ros2_client::Node, RosError> {
    context()?
        .new_node(
            NodeName::new("/", name).map_err(|e| RosError::dds(format!("node name {name}"), e))?,
            NodeOptions::new(),
        )
        .map_err(|e| RosError::dds(format!("node {name}"), e))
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

/// A topic of ROS 2 type `ty` on `node`.
pub(crate) fn topic(
    node: &mut ros2_client::Node,
    name: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, RosError> {
    let parsed = Name::parse(name).map_err(|e| RosError::topic(name, e))?;
    node.create_topic(&parsed, type_name(ty), qos)
        .map_err(|e| RosError::topic(name, e))
}

/// A subscription on `name` for messages of type `T` (its DDS type name from the .msg).
pub(crate) fn subscribe<T: RosMessage + 'static>(
    node: &mut ros2_client::Node,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Subscription<T>, RosError> {
    let t = topic(node, name, T::TYPE_NAME, &qos)?;
    let made = node.create_subscription::<T>(&t, None);
    made.map_err(|e| endpoint_error(name, "subscribing", e))
}

/// A publisher on `name` for messages of type `T`.
pub(crate) fn publisher<T: RosMessage>(
    node: &mut ros2_client::Node,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Publisher<T>, RosError> {
    let t = topic(node, name, T::TYPE_NAME, &qos)?;
    let made = node.create_publisher::<T>(&t, None);
    made.map_err(|e| endpoint_error(name, "publishing", e))
}

fn endpoint_error(topic: &str, doing: &str, e: impl std::fmt::Debug) -> RosError {
    RosError::Topic {
        topic: topic.to_string(),
        reason: format!("{doing}: {e:?}"),
    }
}
