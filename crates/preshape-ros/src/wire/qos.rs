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
    best_effort(2)
}

/// `/clock` in: rclcpp's clock profile (best effort, keep last 1), which takes a reliable
/// publisher's clock too; only the latest time matters.
pub fn clock() -> QosProfile {
    best_effort(1)
}

/// Best effort, volatile, keeping the latest `depth`.
fn best_effort(depth: i32) -> QosProfile {
    let q = QosPolicyBuilder::new()
        .reliability(policy::Reliability::BestEffort)
        .history(policy::History::KeepLast { depth })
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

/// A managed node's `~/transition_event`: rcl's default publisher profile (reliable, volatile,
/// keep last 10), as rcl_lifecycle publishes it.
pub fn transition_events() -> QosProfile {
    never_waiting(reliable(10))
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

/// The most a request to the node's parameter services weighs, serialized: it acts on at most
/// 1024 parameters (`node::parameter_services`), under a kilobyte each.
pub const PARAMETER_REQUEST_BYTES: usize = 1 << 20;

/// The most a `/tf` or `/tf_static` message weighs: some 10 000 transforms (a robot's tree
/// has hundreds).
pub const TRANSFORMS_BYTES: usize = 1 << 20;

/// The most a message of a small fixed-size type weighs (CameraInfo, an action's cancel and
/// result requests): what a peer sends beyond it is no such message.
pub const SMALL_MESSAGE_BYTES: usize = 64 << 10;

/// Bytes a point may take in a planning request's cloud (x, y, z, colour, normal and padding
/// fit in 64; the node reads only x, y, z).
pub const MAX_POINT_BYTES: usize = 64;

/// Headers, meshes and the rest of a planning request besides its cloud.
const REQUEST_OVERHEAD_BYTES: usize = 1 << 20;

/// The most a planning request (`~/plan_grasps`, a `~/grasp_planning` goal) weighs when its
/// cloud has at most `max_points` points; a view's cloud or depth image weighs less.
pub fn planning_request_bytes(max_points: u64) -> usize {
    let points = usize::try_from(max_points).unwrap_or(usize::MAX);
    points
        .saturating_mul(MAX_POINT_BYTES)
        .saturating_add(REQUEST_OVERHEAD_BYTES)
}

/// Bounds in bytes what the node's reader of `service`'s requests (its fully qualified name)
/// holds: a request over `bytes` is dropped by the DDS layer from its first fragment, never
/// assembled nor kept (the caller gets no answer, the node logs a warning); a taken request is
/// forgotten at once; and requests waiting to be taken hold at most four such requests' bytes
/// besides the newest. QoS depths bound requests in count only, and one request may be large.
pub fn limit_requests(service: &str, bytes: usize) {
    limit_dds_topic(&request_topic(service), bytes);
}

/// The same bounds on the node's subscription to `topic` (a resolved ROS topic name): the
/// views' clouds and depth images, whose size a publisher chooses.
pub fn limit_topic(topic: &str, bytes: usize) {
    limit_dds_topic(&format!("rt{topic}"), bytes);
}

fn limit_dds_topic(dds_topic: &str, bytes: usize) {
    use ros2_client::dds::rustdds::{set_byte_limits, ByteLimits};
    let limits = ByteLimits {
        sample: bytes,
        cached: bytes.saturating_mul(4),
    };
    set_byte_limits(dds_topic, limits);
}

/// The DDS topic of a service's requests, as ros2-client and rmw name it: `rq` + the fully
/// qualified name + `Request`.
pub(crate) fn request_topic(service: &str) -> String {
    format!("rq{service}Request")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_topics_are_named_as_rmw_names_them() {
        // rmw_dds_common's mangling: rq/<fully qualified service name>Request, an action's
        // goal service under <action>/_action/send_goal.
        assert_eq!(
            request_topic("/preshape/set_parameters"),
            "rq/preshape/set_parametersRequest"
        );
        assert_eq!(
            request_topic("/ns/preshape/grasp_planning/_action/send_goal"),
            "rq/ns/preshape/grasp_planning/_action/send_goalRequest"
        );
        let name = ros2_client::Name::parse("/preshape/set_parameters").unwrap();
        let node = ros2_client::NodeName::new("/", "preshape").unwrap();
        assert_eq!(
            name.to_dds_name("rq", &node, "Request"),
            request_topic("/preshape/set_parameters")
        );
    }

    #[test]
    fn a_planning_request_may_carry_max_points_points() {
        assert_eq!(planning_request_bytes(1000), 64_000 + (1 << 20));
        assert_eq!(planning_request_bytes(u64::MAX), usize::MAX);
    }
}
