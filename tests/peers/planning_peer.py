"""A Cyclone DDS peer that asks the Preshape node for grasps the way a MoveIt 2 pick pipeline or a
task executive does: the moveit_msgs/srv/GraspPlanning service and the
grasping_msgs/action/GraspPlanning action, spoken in raw DDS (request and reply topics as rmw
names them, the action's send_goal / get_result / cancel_goal services, feedback and status
topics). It publishes a bag's /tf_static and clouds first, then prints one JSON summary of
everything it received. Run it where the node runs, inside a private network namespace."""

import json
import sys
import time
import uuid

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import peer
import rosidl

bag, node, mode, mapping = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
# rmw_cyclonedds puts a request header (client guid, sequence number) in front of every request
# and reply; the "enhanced" mapping (rmw_fastrtps) carries the request id out of band.
CYCLONE = mapping == "cyclone"
CLIENT_GUID = 0x1122334455667788
sequence = [0]
echoes = []
reliable, XCDR1 = peer.reliable, peer.XCDR1
status_qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                 Policy.History.KeepLast(1), XCDR1)
dp = DomainParticipant(0)


def reader(name, ty, qos=reliable):
    return DataReader(dp, Topic(dp, name, rosidl.get(ty), qos=qos), qos=qos)


def writer(name, ty, qos=reliable):
    return DataWriter(dp, Topic(dp, name, rosidl.get(ty), qos=qos), qos=qos)


def rpc_type(ty):
    return rosidl.with_request_header(ty) if CYCLONE else rosidl.get(ty)


def rpc_reader(name, ty):
    return DataReader(dp, Topic(dp, name, rpc_type(ty), qos=reliable), qos=reliable)


def rpc_writer(name, ty):
    return DataWriter(dp, Topic(dp, name, rpc_type(ty), qos=reliable), qos=reliable)


plans = reader(f"rt{node}/grasp_plan", "preshape_msgs/GraspPlan")
lists = reader(f"rt{node}/grasps", "preshape_msgs/GraspList")
srv_rq = rpc_writer(f"rq{node}/plan_graspsRequest", "moveit_msgs/GraspPlanning_Request")
srv_rr = rpc_reader(f"rr{node}/plan_graspsReply", "moveit_msgs/GraspPlanning_Response")
act = f"{node}/grasp_planning/_action"
goal_rq = rpc_writer(f"rq{act}/send_goalRequest", "grasping_msgs/GraspPlanning_SendGoal_Request")
goal_rr = rpc_reader(f"rr{act}/send_goalReply", "grasping_msgs/GraspPlanning_SendGoal_Response")
result_rq = rpc_writer(f"rq{act}/get_resultRequest", "grasping_msgs/GraspPlanning_GetResult_Request")
result_rr = rpc_reader(f"rr{act}/get_resultReply", "grasping_msgs/GraspPlanning_GetResult_Response")
cancel_rq = rpc_writer(f"rq{act}/cancel_goalRequest", "action_msgs/CancelGoal_Request")
cancel_rr = rpc_reader(f"rr{act}/cancel_goalReply", "action_msgs/CancelGoal_Response")
# Every goal that finds grasps sends feedback (the burst's ten among them): deep enough for all.
feedback_qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100), XCDR1)
feedback = reader(f"rt{act}/feedback", "grasping_msgs/GraspPlanning_FeedbackMessage", feedback_qos)
status = reader(f"rt{act}/status", "action_msgs/GoalStatusArray", status_qos)

bag_writers, messages = peer.bag_writers(dp, bag)

def take_one(r, timeout=30.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = r.take(N=1)
        if got:
            return got[0]
        time.sleep(0.02)
    raise SystemExit(f"nothing on {r.topic.name} in {timeout} s")


def send(w, req):
    """Writes a request (numbered, in the cyclone mapping)."""
    if CYCLONE:
        sequence[0] += 1
        req.rmw_client_guid, req.rmw_sequence = CLIENT_GUID, sequence[0]
    w.write(req)


def reply(r):
    got = take_one(r)
    if CYCLONE:
        echoes.append([got.rmw_client_guid == CLIENT_GUID, got.rmw_sequence])
    return got


def call(w, r, req):
    send(w, req)
    return reply(r)


def grasp(g):
    return {
        "id": g.id,
        "frame": g.grasp_pose.header.frame_id,
        "position": [g.grasp_pose.pose.position.x, g.grasp_pose.pose.position.y, g.grasp_pose.pose.position.z],
        "orientation": [g.grasp_pose.pose.orientation.x, g.grasp_pose.pose.orientation.y,
                        g.grasp_pose.pose.orientation.z, g.grasp_pose.pose.orientation.w],
        "joints": list(g.grasp_posture.joint_names),
        "pre": list(g.pre_grasp_posture.points[0].positions),
        "final": list(g.grasp_posture.points[-1].positions),
        "quality": g.grasp_quality,
        "translations": {k: {"frame": t.direction.header.frame_id,
                             "vector": [t.direction.vector.x, t.direction.vector.y, t.direction.vector.z],
                             "desired": t.desired_distance, "min": t.min_distance}
                         for k, t in (("approach", g.pre_grasp_approach), ("retreat", g.post_grasp_retreat),
                                      ("place_retreat", g.post_place_retreat))},
        "max_contact_force": g.max_contact_force,
        "touch": list(g.allowed_touch_objects),
    }


Req = rpc_type("moveit_msgs/GraspPlanning_Request")
CollisionObject = rosidl.get("moveit_msgs/CollisionObject")
UUID = rosidl.get("unique_identifier_msgs/UUID")
Goal = rosidl.get("grasping_msgs/GraspPlanning_Goal")
Object = rosidl.get("grasping_msgs/Object")
SendGoal = rpc_type("grasping_msgs/GraspPlanning_SendGoal_Request")
GetResult = rpc_type("grasping_msgs/GraspPlanning_GetResult_Request")
Cancel = rpc_type("action_msgs/CancelGoal_Request")
GoalInfo = rosidl.get("action_msgs/GoalInfo")


def new_id():
    return UUID(uuid=list(uuid.uuid4().bytes))


def goal(obj, cancel_at_once=False):
    gid = new_id()
    send(goal_rq, SendGoal(goal_id=gid, goal=Goal(object=obj, group_name="hand")))
    c = None
    if cancel_at_once:
        send(cancel_rq, Cancel(goal_info=GoalInfo(goal_id=gid)))
    accepted = reply(goal_rr).accepted
    if cancel_at_once:
        r = reply(cancel_rr)
        c = {"code": r.return_code, "canceling": [list(i.goal_id.uuid) for i in r.goals_canceling]}
    res = call(result_rq, result_rr, GetResult(goal_id=gid)) if accepted else None
    return {"id": list(gid.uuid), "accepted": accepted, "cancel": c,
            "status": res.status if res else None,
            "grasps": [grasp(g) for g in res.result.grasps] if res else []}


time.sleep(2.5)  # discovery of every endpoint
# Before any data: the service says so, and a goal on the latest pair ends aborted.
resp = call(srv_rq, srv_rr, Req())
out = {"no_data": {"code": resp.error_code.val, "message": resp.error_code.message}}
out["goal_no_data"] = goal(Object())
for topic, msg in messages:
    bag_writers[topic].write(msg)
    time.sleep(0.3)
if mode == "continuous":
    # Every pair of the bag planned (however long that takes here), then its GraspLists.
    pairs = sum(1 for t, _ in messages if t.endswith("view_a/points"))
    before = [take_one(plans) for _ in range(pairs)]
    lists_before = [take_one(lists) for _ in range(pairs)]
else:
    # on_request: nothing may be planned, however long one waits; 1.5 s is what is checked.
    time.sleep(1.5)
    before, lists_before = plans.take(N=100), lists.take(N=100)
out["plans_before_request"] = len(before)


resp = call(srv_rq, srv_rr, Req(group_name="hand", target=CollisionObject(id="")))
out["service"] = {"code": resp.error_code.val, "message": resp.error_code.message,
                  "grasps": [grasp(g) for g in resp.grasps]}
# The plan the answer came from, as published: in continuous mode the latest pair's, in
# on_request mode the one planned for this call.
p = before[-1] if mode == "continuous" else take_one(plans)
out["plan"] = {"ids": [g.id for g in p.grasps], "frame": p.header.frame_id, "grasps": [
    {"id": g.id, "contacts": [{"digit": c.digit, "kind": c.kind, "point": [c.point.x, c.point.y, c.point.z],
                               "start": [c.path[0].x, c.path[0].y, c.path[0].z],
                               "end": [c.path[-1].x, c.path[-1].y, c.path[-1].z]} for c in g.contacts],
     "approach": [g.approach_direction.x, g.approach_direction.y, g.approach_direction.z],
     "approach_distance": g.approach_distance} for g in p.grasps]}
gl = lists_before[-1] if mode == "continuous" else take_one(lists)
out["list_ids"] = [g.id for g in gl.grasps]

resp = call(srv_rq, srv_rr, Req(target=CollisionObject(id="nope")))
out["invalid"] = {"code": resp.error_code.val, "message": resp.error_code.message, "grasps": len(resp.grasps)}
# By the object's name as GraspPlan gives it: the cuboid is the plan's only object, object_1.
for name in ("object_1", "object_2"):
    resp = call(srv_rq, srv_rr, Req(target=CollisionObject(id=name)))
    out[name] = {"code": resp.error_code.val, "message": resp.error_code.message,
                 "ids": [g.id for g in resp.grasps]}
out["plan_objects"] = [(o.id, list(o.patches)) for o in p.objects]

out["goal_latest"] = goal(Object())
view_a = [m for t, m in messages if t.endswith("view_a/points")][-1]
out["goal_cloud"] = goal(Object(name="box", header=view_a.header, point_cluster=view_a))
cp = take_one(plans)
out["cloud_plan"] = {"frames": list(cp.input_frames), "patches": len(cp.patches), "view_a": view_a.header.frame_id}
out["goal_canceled"] = goal(Object(name="box", header=view_a.header, point_cluster=view_a), cancel_at_once=True)
# Untrusted goals: a cloud in a frame nobody published is refused; a cloud whose data does not
# match its layout is accepted (the frame is known), fails to plan, and the goal ends aborted.
PointCloud2 = rosidl.get("sensor_msgs/PointCloud2")
lost = PointCloud2(**{k: getattr(view_a, k) for k in view_a.__annotations__})
lost.header = type(view_a.header)(stamp=view_a.header.stamp, frame_id="nowhere")
out["goal_unknown_frame"] = goal(Object(point_cluster=lost))
broken = PointCloud2(**{k: getattr(view_a, k) for k in view_a.__annotations__})
broken.data = list(view_a.data[:100])
out["goal_broken_cloud"] = goal(Object(point_cluster=broken))
time.sleep(0.3)
out["plans_total"] = len(before) + (mode != "continuous") + 1 + len(plans.take(N=100))
# A burst of goals with clouds, none waited for: each is accepted (queued) or rejected, none
# dropped; each accepted one gets its result.
burst = [new_id() for _ in range(10)]
for gid in burst:
    send(goal_rq, SendGoal(goal_id=gid, goal=Goal(object=Object(name="box", header=view_a.header, point_cluster=view_a))))
answers = [reply(goal_rr).accepted for _ in burst]
results = [call(result_rq, result_rr, GetResult(goal_id=gid)).status
           for gid, ok in zip(burst, answers) if ok]
out["burst"] = {"accepted": answers, "statuses": results}
plans.take(N=100)
r = call(cancel_rq, cancel_rr, Cancel(goal_info=GoalInfo(goal_id=new_id())))
out["cancel_unknown"] = r.return_code
time.sleep(0.5)
out["feedback"] = [{"id": list(f.goal_id.uuid), "grasps": len(f.feedback.grasps)} for f in feedback.take(N=100)]
st = status.take(N=10)
out["status"] = [{"id": list(s.goal_info.goal_id.uuid), "status": s.status} for s in st[-1].status_list] if st else []
# Still serving after all that.
resp = call(srv_rq, srv_rr, Req())
out["service_after"] = {"code": resp.error_code.val, "grasps": len(resp.grasps)}
out["echoes"] = echoes
print(json.dumps(out))
