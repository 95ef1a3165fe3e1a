//! The QoS profiles the node and the tools use, by what they carry.

use ros2_client::ros2::{policy, QosPolicyBuilder};
use ros2_client::QosProfile;

/// Reliable, volatile, keeping the last `depth` samples.
pub fn reliable(depth: i32) -> QosProfile {
    keep_last(depth, policy::Durability::Volatile)
}

/// Reliable and transient local, keeping the last `depth` samples for late joiners.
fn transient_local(depth: i32) -> QosProfile {
    keep_last(depth, policy::Durability::TransientLocal)
}

/// Reliable, keeping the last `depth` samples; a write waits up to 100 ms for room.
/// [`crate::wire::dds::topic`] adds the resource limits that bound what each end holds.
fn keep_last(depth: i32, durability: policy::Durability) -> QosProfile {
    let q = QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::ros2::Duration::from_millis(100),
        })
        .history(policy::History::KeepLast { depth })
        .durability(durability)
        .build();
    (&q).into()
}

/// `q` for one of the node's outputs: a write that finds the writer's window full of samples
/// some subscriber has not acknowledged fails at once instead of waiting. A stalled subscriber
/// then costs the node lost outputs, logged, never a stalled event loop; RustDDS 0.15 has no
/// keep-last writer that would drop the oldest sample instead.
pub fn never_waiting(q: QosProfile) -> QosProfile {
    q.reliability_reliable(ros2_client::qos::WhenFull::Fail)
}

/// What tf2's static broadcaster publishes `/tf_static` with, so a late subscriber still gets
/// every static transform.
pub fn latched() -> QosProfile {
    transient_local(100)
}

/// The labelled clouds out: two per view, as a newer pair replaces an older one.
pub fn clouds() -> QosProfile {
    reliable(2)
}

/// Clouds, depth images and camera infos in: best effort, keeping the latest two, as rclcpp's
/// sensor-data profile. A best-effort reader matches the reliable publishers some drivers have
/// as well as the best-effort ones most use (a reliable reader would miss those), and a cloud
/// the node cannot take in time is lost rather than repaired: with two reliable 640 × 480
/// clouds at 15 Hz (147 MB/s) repairs queued behind each other and plans came seconds late
/// (`node_latency` bench, p99 0.7–6 s; best effort 0.38–0.42 s).
pub fn sensor_data() -> QosProfile {
    let q = QosPolicyBuilder::new()
        .reliability(policy::Reliability::BestEffort)
        .history(policy::History::KeepLast { depth: 2 })
        .durability(policy::Durability::Volatile)
        .build();
    (&q).into()
}

/// `/tf`: transforms come fast and in bursts.
pub fn transforms() -> QosProfile {
    reliable(100)
}

/// GraspPlan and MarkerArray out.
pub fn plans() -> QosProfile {
    reliable(10)
}

/// Service requests and replies, and action feedback: rmw's services default (reliable,
/// volatile, keep last 10).
pub fn services() -> QosProfile {
    reliable(10)
}

/// Action goal status: as rcl_action publishes it (reliable, transient local, keep last 1), so
/// a client that joins late still sees where its goal is.
pub fn action_status() -> QosProfile {
    transient_local(1)
}

/// What the command-line tools (play, echo, record) use on a topic: latched for `/tf_static`,
/// as tf2's static broadcaster publishes it, reliable with a short history elsewhere.
pub fn for_tool(topic: &str) -> QosProfile {
    if topic == "/tf_static" {
        latched()
    } else {
        reliable(10)
    }
}
