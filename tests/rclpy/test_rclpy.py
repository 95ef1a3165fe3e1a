"""The node as a ROS 2 user meets it through rclpy on Fast DDS: its graph names and /rosout, clouds
and depth images in, every output decoded by rclpy's own type support, the planning service and
action through rclpy's clients, live parameters with /parameter_events, the managed node's
lifecycle against rcl_lifecycle's own graph, and simulated time from an rclpy /clock. The
messages' types come from colcon's build of msg/ (moveit_msgs, grasping_msgs, preshape_msgs,
tf2_msgs) and the wheels (sensor_msgs, visualization_msgs, lifecycle_msgs, rosgraph_msgs)."""

import math
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from action_msgs.msg import GoalStatus, GoalStatusArray
from geometry_msgs.msg import TransformStamped
from grasping_msgs.msg import Object
from moveit_msgs.msg import CollisionObject
from grasping_msgs.action import GraspPlanning as GraspPlanningAction
from lifecycle_msgs.msg import Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from moveit_msgs.srv import GraspPlanning
from preshape_msgs.msg import GraspList, GraspPlan
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.lifecycle import LifecycleNode
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from conftest import LATCHED, RELIABLE, BagPublisher, call, spin_for, spin_until

SUCCESS, INVALID_OBJECT_NAME = 1, -19
BAG = "cuboid.mcap"


class Inbox:
    """Every message rclpy takes on a topic."""

    def __init__(self, node, ty, topic, qos=RELIABLE):
        self.items = []
        self.sub = node.create_subscription(ty, topic, self.items.append, qos)
        self.node = node

    def close(self):
        self.node.destroy_subscription(self.sub)


def wait_for_node(ros, name="/preshape", timeout=30.0):
    def seen():
        return any(f"{ns.rstrip('/')}/{n}" == name for n, ns in ros.get_node_names_and_namespaces())
    spin_until(ros, seen, timeout, f"node {name} in the graph")


def test_graph_names_types_and_rosout(ros, preshape):
    rosout = Inbox(ros, Log, "/rosout", LATCHED)
    p = preshape()
    wait_for_node(ros)
    want_pubs = {"/preshape/grasp_plan": "preshape_msgs/msg/GraspPlan",
                 "/preshape/grasps": "preshape_msgs/msg/GraspList",
                 "/preshape/markers": "visualization_msgs/msg/MarkerArray",
                 "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
                 "/rosout": "rcl_interfaces/msg/Log"}
    want_subs = {"/striper/view_a/points": "sensor_msgs/msg/PointCloud2",
                 "/tf_static": "tf2_msgs/msg/TFMessage", "/tf": "tf2_msgs/msg/TFMessage"}

    def listed(get, want):
        have = dict((t, ts) for t, ts in get("preshape", "/"))
        return all(want[t] in have.get(t, []) for t in want)
    spin_until(ros, lambda: listed(ros.get_publisher_names_and_types_by_node, want_pubs)
               and listed(ros.get_subscriber_names_and_types_by_node, want_subs), 30, "the node's endpoints")
    services = dict(ros.get_service_names_and_types_by_node("preshape", "/"))
    assert services["/preshape/plan_grasps"] == ["moveit_msgs/srv/GraspPlanning"]
    assert services["/preshape/set_parameters"] == ["rcl_interfaces/srv/SetParameters"]
    assert "/preshape/get_state" not in services, "an unmanaged node has no lifecycle services"
    spin_until(ros, lambda: any(m.name == "preshape" and "on DDS" in m.msg for m in rosout.items), 30,
               "the node's start line on /rosout")
    rosout.close()
    assert "panicked" not in p.stop()


def test_clouds_in_every_output_decoded_by_rclpy(ros, preshape):
    plans, lists = Inbox(ros, GraspPlan, "/preshape/grasp_plan"), Inbox(ros, GraspList, "/preshape/grasps")
    markers = Inbox(ros, MarkerArray, "/preshape/markers")
    labels = Inbox(ros, PointCloud2, "/preshape/labels/view_a", RELIABLE)
    preshape()
    bag = BagPublisher(ros, BAG)
    bag.wait_for_node()
    bag.publish_until(lambda: plans.items and lists.items and markers.items and labels.items,
                      "a plan, its grasps, markers and labels")
    plan, grasps = plans.items[0], lists.items[0]
    assert plan.header.frame_id == "world" and len(plan.grasps) > 0
    ids = [g.id for g in plan.grasps]
    assert [g.id for g in grasps.grasps] == ids[:len(grasps.grasps)]
    for g in grasps.grasps:
        assert g.grasp_pose.header.frame_id == "world"
        q = g.grasp_pose.pose.orientation
        assert abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1) < 1e-6
        assert len(g.pre_grasp_posture.joint_names) == len(g.grasp_posture.points[0].positions)
    assert len(markers.items[0].markers) > 0
    cloud = labels.items[0]
    assert "label" in [f.name for f in cloud.fields] and cloud.width * cloud.height > 1000
    bag.destroy()


def look_at(eye, target):
    """A camera optical frame (z forward) at `eye` looking at `target`: rotation matrix."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def quaternion(r):
    """(x, y, z, w) of a rotation matrix (Shepperd's method, the trace branch and the largest
    diagonal's)."""
    t = np.trace(r)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        return ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(1 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i], q[j], q[k], q[3] = s / 4, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s, (r[k, j] - r[j, k]) / s
    return tuple(q)


W, H, F = 320, 240, 400.0
BOX_LO, BOX_HI = np.array([-0.03, -0.02, 0.0]), np.array([0.03, 0.02, 0.08])


def depth_view(eye, r):
    """Depth along the optical axis per pixel of a 60 x 40 x 80 mm box on a 0.4 m table, by ray
    casting (NaN where a ray meets nothing)."""
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    rays = np.stack([(u - (W - 1) / 2) / F, (v - (H - 1) / 2) / F, np.ones_like(u, dtype=float)], -1)
    d = rays @ r.T
    best = np.full((H, W), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -eye[2] / d[..., 2]
        p = eye + d * t[..., None]
        table = (t > 0) & (np.abs(p[..., 0]) <= 0.2) & (np.abs(p[..., 1]) <= 0.2)
        best = np.where(table, t, best)
        lo, hi = (BOX_LO - eye) / d, (BOX_HI - eye) / d
        t0, t1 = np.minimum(lo, hi).max(-1), np.maximum(lo, hi).min(-1)
        hit = t1 >= np.maximum(t0, 0)
        best = np.where(hit & (t0 > 0) & (t0 < best), t0, best)
    # t multiplies a ray whose optical-axis component is 1: t is the depth.
    return np.where(np.isfinite(best), best, np.nan).astype(np.float32)


def test_depth_images_in(ros, preshape):
    topics = ["/cam_0/depth/image_rect_raw", "/cam_1/depth/image_rect_raw"]
    plans = Inbox(ros, GraspPlan, "/preshape/grasp_plan")
    p = preshape("-p", "cloud_topics:=[]", "-p", f"depth_topics:=[{topics[0]}, {topics[1]}]")
    target = np.array([0.0, 0.0, 0.04])
    tf = TFMessage()
    stamp = ros.get_clock().now().to_msg()
    frames = []
    for v, az in enumerate([225.0, 45.0]):
        a, e = math.radians(az), math.radians(45.0)
        eye = target + 0.35 * np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])
        r = look_at(eye, target)
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, "world", f"cam_{v}_optical"
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = eye
        q = quaternion(r)
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
        tf.transforms.append(t)
        frames.append((f"cam_{v}_optical", depth_view(eye, r)))
    tf_pub = ros.create_publisher(TFMessage, "/tf_static", LATCHED)
    tf_pub.publish(tf)
    pubs = [(ros.create_publisher(Image, t, qos_profile_sensor_data),
             ros.create_publisher(CameraInfo, t.rsplit("/", 1)[0] + "/camera_info", qos_profile_sensor_data))
            for t in topics]
    spin_until(ros, lambda: all(i.get_subscription_count() > 0 for i, _ in pubs), 30, "the depth subscriptions")
    for attempt in range(10):
        stamp = ros.get_clock().now().to_msg()
        for (img_pub, info_pub), (frame, z) in zip(pubs, frames):
            img = Image(height=H, width=W, encoding="32FC1", is_bigendian=0, step=4 * W, data=z.tobytes())
            info = CameraInfo(height=H, width=W, distortion_model="plumb_bob", d=[0.0] * 5,
                              k=[F, 0.0, (W - 1) / 2, 0.0, F, (H - 1) / 2, 0.0, 0.0, 1.0],
                              p=[F, 0.0, (W - 1) / 2, 0.0, 0.0, F, (H - 1) / 2, 0.0, 0.0, 0.0, 1.0, 0.0])
            info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
            img.header.stamp = info.header.stamp = stamp
            img.header.frame_id = info.header.frame_id = frame
            info_pub.publish(info)
            img_pub.publish(img)
        end = time.time() + 0.5
        while time.time() < end and not plans.items:
            rclpy.spin_once(ros, timeout_sec=0.05)
        if plans.items:
            break
    assert plans.items, "no plan from depth images: " + p.text()
    plan = plans.items[0]
    assert list(plan.input_frames) == ["cam_0_optical", "cam_1_optical"]
    assert len(plan.grasps) > 0, p.text()
    # Every face the cameras see of the box is a patch: the top and four sides' two visible pairs.
    assert len(plan.patches) >= 4


def test_planning_service_and_action_through_rclpy_clients(ros, preshape):
    preshape("-p", "mode:=on_request")
    bag = BagPublisher(ros, BAG)
    bag.wait_for_node()
    bag.publish(skip=[t for t in bag.pubs if t != "/tf_static"])
    bag.spin(3.5)  # past Fast DDS's heartbeat: /tf_static is in (publish_until)
    bag.publish(skip=["/tf_static"])
    service = ros.create_client(GraspPlanning, "/preshape/plan_grasps")
    # The target by no name: the latest pair's plan, as MoveIt's pick pipeline asks.
    answer = call(ros, service, GraspPlanning.Request(group_name="hand", target=CollisionObject(id="")), 60)
    assert answer.error_code.val == SUCCESS, answer.error_code.message
    assert len(answer.grasps) > 0
    assert all(g.grasp_pose.header.frame_id == "world" for g in answer.grasps)
    unknown = call(ros, service, GraspPlanning.Request(group_name="hand", target=CollisionObject(id="nope")))
    assert unknown.error_code.val == INVALID_OBJECT_NAME
    # The action plans the cloud its goal carries: one depth camera's view of a prism.
    camera = BagPublisher(ros, "camera_single_prism.mcap")
    camera.publish(skip=[t for t in camera.pubs if t != "/tf_static"])
    camera.spin(3.5)
    cloud = next(m for t, m in camera.messages if t != "/tf_static")
    goal = GraspPlanningAction.Goal(group_name="hand",
                                    object=Object(name="box", header=cloud.header, point_cluster=cloud))
    action = ActionClient(ros, GraspPlanningAction, "/preshape/grasp_planning")
    spin_until(ros, lambda: action.server_is_ready(), 30, "the action server")
    feedback = []
    sent = action.send_goal_async(goal, feedback_callback=feedback.append)
    spin_until(ros, sent.done, 30, "the goal's acceptance")
    handle = sent.result()
    assert handle.accepted
    result = handle.get_result_async()
    spin_until(ros, result.done, 60, "the goal's result")
    assert result.result().status == GoalStatus.STATUS_SUCCEEDED
    grasps = result.result().result.grasps
    assert len(grasps) > 0
    spin_until(ros, lambda: feedback, 10, "the goal's feedback")
    assert [g.id for g in feedback[0].feedback.grasps] == [g.id for g in grasps]
    # A goal canceled at once: accepted, then canceled or already done, never lost.
    sent = action.send_goal_async(goal)
    spin_until(ros, sent.done, 30, "the second goal's acceptance")
    cancel = sent.result().cancel_goal_async()
    spin_until(ros, cancel.done, 30, "the cancel's answer")
    result = sent.result().get_result_async()
    spin_until(ros, result.done, 60, "the canceled goal's result")
    assert result.result().status in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED)
    action.destroy()
    ros.destroy_client(service)
    bag.destroy()
    camera.destroy()


def boundary_distances(plan):
    """Each contact's distance to its plane patch's boundary polygon, in the plane, computed here
    from the published points."""
    patches = {p.id: p for p in plan.patches}
    out = []
    for g in plan.grasps:
        for c in g.contacts:
            patch = patches[c.patch]
            if patch.type != patch.TYPE_PLANE or len(patch.boundary) < 3:
                continue
            n = np.array(patch.parameters[:3])
            q = np.array([c.point.x, c.point.y, c.point.z])
            q = q - (q @ n - patch.parameters[3]) * n
            poly = np.array([[b.x, b.y, b.z] for b in patch.boundary])
            a, b = poly, np.roll(poly, -1, axis=0)
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0, 1)
            out.append(float(np.min(np.linalg.norm(a + ab * t[:, None] - q, axis=1))))
    return out


def test_set_parameters_changes_the_next_plan_and_is_announced(ros, preshape):
    plans = Inbox(ros, GraspPlan, "/preshape/grasp_plan")
    events = Inbox(ros, ParameterEvent, "/parameter_events", RELIABLE)
    preshape()
    bag = BagPublisher(ros, BAG)
    bag.wait_for_node()
    bag.publish_until(lambda: plans.items, "a plan before the set")
    before = boundary_distances(plans.items[-1])
    client = ros.create_client(SetParameters, "/preshape/set_parameters")
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.012)
    answer = call(ros, client, SetParameters.Request(parameters=[Parameter(name="planner.edge_margin", value=value)]))
    assert answer.results[0].successful, answer.results[0].reason
    fixed = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="/elsewhere")
    refused = call(ros, client, SetParameters.Request(parameters=[Parameter(name="planning_frame", value=fixed)]))
    assert not refused.results[0].successful and "fixed" in refused.results[0].reason
    spin_until(ros, lambda: any(e.node == "/preshape" and any(p.name == "planner.edge_margin" and
               abs(p.value.double_value - 0.012) < 1e-12 for p in e.changed_parameters) for e in events.items),
               10, "the set on /parameter_events")
    spin_for(ros, 0.5)
    n = len(plans.items)
    bag.publish(skip=["/tf_static"])
    spin_until(ros, lambda: len(plans.items) > n, 30, "a plan after the set")
    after = boundary_distances(plans.items[-1])
    # Every contact now lies at least the new margin inside its face, where before some did not.
    assert after and min(after) >= 0.012 - 1e-6, sorted(after)[:5]
    assert before and min(before) < 0.012, sorted(before)[:5]
    bag.destroy()


def lifecycle_clients(ros, node="/preshape"):
    return {name: ros.create_client(ty, f"{node}/{name}") for name, ty in [
        ("get_state", GetState), ("change_state", ChangeState), ("get_available_states", GetAvailableStates),
        ("get_available_transitions", GetAvailableTransitions), ("get_transition_graph", GetAvailableTransitions)]}


def graph_of(ros, node):
    c = lifecycle_clients(ros, node)
    states = call(ros, c["get_available_states"], GetAvailableStates.Request()).available_states
    edges = call(ros, c["get_transition_graph"], GetAvailableTransitions.Request()).available_transitions
    return ([(s.id, s.label) for s in states],
            sorted((t.transition.id, t.transition.label, t.start_state.id, t.goal_state.id) for t in edges))


def test_the_managed_node_walks_rcl_lifecycles_graph_and_plans_only_while_active(ros, preshape):
    # rclpy's own lifecycle node (rcl_lifecycle's C state machine) is the reference graph.
    reference = LifecycleNode("reference_lifecycle")
    machine = reference._state_machine
    ref = ([(i, label) for i, label in machine.available_states],
           sorted((t[0], t[1], t[2], t[4]) for t in machine.transition_graph))
    reference.destroy_node()
    events = Inbox(ros, TransitionEvent, "/preshape/transition_event")
    plans = Inbox(ros, GraspPlan, "/preshape/grasp_plan")
    preshape("-p", "managed:=true")
    c = lifecycle_clients(ros)
    state = lambda: call(ros, c["get_state"], GetState.Request()).current_state  # noqa: E731
    assert (state().id, state().label) == (1, "unconfigured")
    assert graph_of(ros, "/preshape") == ref
    # Before configure the planning endpoints do not exist.
    assert "/preshape/plan_grasps" not in dict(ros.get_service_names_and_types_by_node("preshape", "/"))

    def change(label):
        return call(ros, c["change_state"], ChangeState.Request(transition=Transition(label=label))).success
    available = lambda: sorted(t.transition.label for t in call(  # noqa: E731
        ros, c["get_available_transitions"], GetAvailableTransitions.Request()).available_transitions)
    assert available() == ["configure", "shutdown"]
    assert not change("activate"), "activate from unconfigured"
    assert change("configure") and state().label == "inactive"
    assert available() == ["activate", "cleanup", "shutdown"]
    bag = BagPublisher(ros, BAG)
    bag.wait_for_node()
    bag.publish()
    bag.spin(3.5)  # past Fast DDS's heartbeat: /tf_static is in (publish_until)
    bag.publish(skip=["/tf_static"])
    spin_for(ros, 2.0)
    assert not plans.items, "planned while inactive"
    assert change("activate") and state().label == "active"
    bag.publish_until(lambda: plans.items, "a plan once active")
    assert change("deactivate") and state().label == "inactive"
    spin_for(ros, 1.0)
    n = len(plans.items)
    bag.publish(skip=["/tf_static"])
    spin_for(ros, 2.0)
    assert len(plans.items) == n, "planned after deactivate"
    assert change("cleanup") and state().label == "unconfigured"
    n = len(plans.items)
    bag.publish(skip=["/tf_static"])
    spin_for(ros, 2.0)
    assert len(plans.items) == n, "planned after cleanup"
    # Configured again, the endpoints are made anew and plan once active; shutdown from active.
    assert change("configure") and change("activate")
    bag.publish_until(lambda: len(plans.items) > n, "a plan after configure and activate again")
    assert change("shutdown") and state().label == "finalized"
    assert available() == []
    assert not change("configure"), "configure once finalized"
    # Two events a change, none for the refused ones.
    spin_until(ros, lambda: len(events.items) >= 14, 10, "fourteen transition events")
    walked = [(e.transition.id, e.start_state.label, e.goal_state.label) for e in events.items]
    assert walked == [(1, "unconfigured", "configuring"), (10, "configuring", "inactive"),
                      (3, "inactive", "activating"), (30, "activating", "active"),
                      (4, "active", "deactivating"), (40, "deactivating", "inactive"),
                      (2, "inactive", "cleaningup"), (20, "cleaningup", "unconfigured"),
                      (1, "unconfigured", "configuring"), (10, "configuring", "inactive"),
                      (3, "inactive", "activating"), (30, "activating", "active"),
                      (7, "active", "shuttingdown"), (50, "shuttingdown", "finalized")], walked
    bag.destroy()


def test_sim_time_from_an_rclpy_clock_plans_recorded_stamps(ros, preshape):
    plans = Inbox(ros, GraspPlan, "/preshape/grasp_plan")
    p = preshape("-p", "use_sim_time:=true")
    clock = ros.create_publisher(Clock, "/clock", RELIABLE)
    bag = BagPublisher(ros, BAG)
    bag.wait_for_node()
    # The bag's clouds, restamped 10 minutes ahead of the wall clock: the wall clock would refuse
    # them as from the future; the /clock says it is then.
    ahead = ros.get_clock().now().nanoseconds + 600 * 10 ** 9
    for topic, msg in bag.messages:
        if topic != "/tf_static":
            msg.header.stamp = Time(sec=ahead // 10 ** 9, nanosec=ahead % 10 ** 9)
    spin_until(ros, lambda: clock.get_subscription_count() > 0, 30, "the node's /clock subscription")
    # A simulator's /clock, ticking with the clouds (best effort at the node: a tick may be lost).
    now = Clock(clock=Time(sec=ahead // 10 ** 9, nanosec=ahead % 10 ** 9))
    bag.publish_until(lambda: plans.items, "a plan in simulated time", each=lambda: clock.publish(now))
    plan = plans.items[0]
    assert (plan.header.stamp.sec, plan.header.stamp.nanosec) == (ahead // 10 ** 9, ahead % 10 ** 9)
    assert "ahead" not in p.text(), p.text()
    bag.destroy()


def test_every_topic_of_the_node_announces_rclpys_type_hash(ros, preshape):
    """REP 2011: each endpoint's hash as rclpy sees it in discovery equals the hash rclpy's own
    endpoint of that type announces (rosidl's, from the wheels' and colcon's generated code)."""
    topics = {"/preshape/grasp_plan": (GraspPlan, "pub"), "/preshape/grasps": (GraspList, "pub"),
              "/preshape/markers": (MarkerArray, "pub"), "/preshape/labels/view_a": (PointCloud2, "pub"),
              "/striper/view_a/points": (PointCloud2, "sub"), "/tf_static": (TFMessage, "sub"),
              "/tf": (TFMessage, "sub")}
    topics.update({"/rosout": (Log, "pub"), "/parameter_events": (ParameterEvent, "pub"),
                   "/preshape/transition_event": (TransitionEvent, "pub"),
                   "/preshape/grasp_planning/_action/feedback": (GraspPlanningAction.Impl.FeedbackMessage, "pub"),
                   "/preshape/grasp_planning/_action/status": (GoalStatusArray, "pub")})
    # rclpy's own endpoint at the other end of each topic.
    subs = [ros.create_subscription(ty, t, lambda _: None, RELIABLE) for t, (ty, e) in topics.items() if e == "pub"]
    pubs = [ros.create_publisher(ty, t, RELIABLE) for t, (ty, e) in topics.items() if e == "sub"]
    preshape("-p", "managed:=true")
    # A managed node's planning endpoints are made at configure.
    change = ros.create_client(ChangeState, "/preshape/change_state")
    assert call(ros, change, ChangeState.Request(transition=Transition(label="configure"))).success

    def infos(topic, end):
        get = ros.get_publishers_info_by_topic if end == "pub" else ros.get_subscriptions_info_by_topic
        return get(topic)

    def theirs_and_mine(topic, end):
        node_end = infos(topic, end)
        mine = infos(topic, "sub" if end == "pub" else "pub")
        return ([str(i.topic_type_hash) for i in node_end if i.node_name == "preshape"],
                [str(i.topic_type_hash) for i in mine if i.node_name == "rclpy_peer"])
    spin_until(ros, lambda: all(theirs_and_mine(t, e)[0] for t, (_, e) in topics.items()), 30,
               "the node's endpoints in rclpy's graph")
    for topic, (_, end) in topics.items():
        theirs, mine = theirs_and_mine(topic, end)
        assert mine and mine[0].startswith("RIHS01_") and mine[0] != "RIHS01_" + "0" * 64, (topic, mine)
        assert set(theirs) == {mine[0]}, (topic, theirs, mine)
    for s in subs:
        ros.destroy_subscription(s)
    for p in pubs:
        ros.destroy_publisher(p)
    ros.destroy_client(change)


def test_every_service_of_the_node_announces_rclpys_type_hashes(ros, preshape):
    """REP 2011 for services: the request topic of each of the node's services (its reader)
    carries the hash of the service's request type and the reply topic (its writer) that of the
    response type, as the writer and reader of rclpy's own client of that service do."""
    from action_msgs.srv import CancelGoal
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                    ListParameters, SetParametersAtomically)
    from type_description_interfaces.srv import GetTypeDescription

    impl = GraspPlanningAction.Impl
    services = {"plan_grasps": GraspPlanning, "get_type_description": GetTypeDescription,
                "grasp_planning/_action/send_goal": impl.SendGoalService,
                "grasp_planning/_action/get_result": impl.GetResultService,
                "grasp_planning/_action/cancel_goal": CancelGoal,
                "get_parameters": GetParameters, "get_parameter_types": GetParameterTypes,
                "describe_parameters": DescribeParameters, "list_parameters": ListParameters,
                "set_parameters": SetParameters, "set_parameters_atomically": SetParametersAtomically,
                "get_state": GetState, "change_state": ChangeState,
                "get_available_states": GetAvailableStates,
                "get_available_transitions": GetAvailableTransitions,
                "get_transition_graph": GetAvailableTransitions}
    clients = [ros.create_client(ty, f"/preshape/{s}") for s, ty in services.items()]
    preshape("-p", "managed:=true")
    change = ros.create_client(ChangeState, "/preshape/change_state")
    assert call(ros, change, ChangeState.Request(transition=Transition(label="configure"))).success

    def hashes(topic, node_end):
        """The node's hashes on DDS topic `topic` (at its `node_end`) and rclpy's own."""
        pubs = ros.get_publishers_info_by_topic(topic, no_mangle=True)
        subs = ros.get_subscriptions_info_by_topic(topic, no_mangle=True)
        theirs, mine = (subs, pubs) if node_end == "reader" else (pubs, subs)
        return ({str(i.topic_type_hash) for i in theirs if i.node_name == "preshape"},
                {str(i.topic_type_hash) for i in mine if i.node_name == "rclpy_peer"})
    topics = [(f"rq/preshape/{s}Request", "reader") for s in services]
    topics += [(f"rr/preshape/{s}Reply", "writer") for s in services]
    spin_until(ros, lambda: all(all(hashes(t, e)) for t, e in topics), 30,
               "the node's service endpoints and rclpy's clients in the graph")
    for topic, end in topics:
        theirs, mine = hashes(topic, end)
        assert len(mine) == 1 and next(iter(mine)) != "RIHS01_" + "0" * 64, (topic, mine)
        assert theirs == mine, (topic, theirs, mine)
    # Request and response are different types with different hashes.
    assert hashes("rq/preshape/get_stateRequest", "reader") != hashes("rr/preshape/get_stateReply", "writer")
    for c in [*clients, change]:
        ros.destroy_client(c)


def test_get_type_description_answers_as_rclpys_own_service(ros, preshape):
    """~/get_type_description of the node against the same service of the rclpy node (rcl's,
    from rosidl's generated descriptions), for a type both use."""
    from type_description_interfaces.srv import GetTypeDescription

    sub = ros.create_subscription(GraspPlan, "/preshape/grasp_plan", lambda _: None, RELIABLE)
    preshape()
    spin_until(ros, lambda: any(i.node_name == "preshape" for i in ros.get_publishers_info_by_topic(
        "/preshape/grasp_plan")), 30, "the node's GraspPlan publisher")
    hash_ = next(str(i.topic_type_hash) for i in ros.get_subscriptions_info_by_topic("/preshape/grasp_plan")
                 if i.node_name == "rclpy_peer")
    request = GetTypeDescription.Request(type_name="preshape_msgs/msg/GraspPlan", type_hash=hash_,
                                         include_type_sources=True)
    theirs = ros.create_client(GetTypeDescription, "/preshape/get_type_description")
    mine = ros.create_client(GetTypeDescription, "/rclpy_peer/get_type_description")
    a, b = call(ros, theirs, request), call(ros, mine, request)
    assert b.successful, b.failure_reason
    assert a.successful, a.failure_reason

    def shape(d):
        return [(t.type_name, [(f.name, f.type.type_id, f.type.capacity, f.type.string_capacity,
                                f.type.nested_type_name) for f in t.fields])
                for t in [d.type_description, *d.referenced_type_descriptions]]
    assert shape(a.type_description) == shape(b.type_description)
    assert len(shape(a.type_description)) > 10  # GraspPlan refers to many types
    assert {s.type_name for s in a.type_sources} == {s.type_name for s in b.type_sources}
    wrong = call(ros, theirs, GetTypeDescription.Request(type_name="x/msg/Y", type_hash="RIHS01_" + "0" * 64))
    assert not wrong.successful and "not currently in use" in wrong.failure_reason
    ros.destroy_client(theirs)
    ros.destroy_client(mine)
    ros.destroy_subscription(sub)
