"""A Cyclone DDS peer that sends the Preshape node planning goals (grasping_msgs/GraspPlanning,
the enhanced mapping) whose clouds are larger than the node plans on: COUNT goals whose cloud
weighs more than a planning request may (the DDS layer must drop them unread), then COUNT whose
cloud is light enough to arrive but has more points than max_points (the node must refuse
them). It first has the node plan the bag's clouds and takes its memory then as idle (its
/proc status), samples it after each goal and 10 s after the last, then has it plan the bag
again. Usage: goal_flood_peer.py BAG
NODE_PID MAX_POINTS COUNT. Prints a JSON summary. Run it where the node runs, inside a private
network namespace."""

import json
import sys
import time
import uuid

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import peer
import rosidl

bag, pid, max_points, count = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
dp = DomainParticipant(0)
q = peer.reliable
act = "/preshape/grasp_planning/_action"
SendGoal = rosidl.get("grasping_msgs/GraspPlanning_SendGoal_Request")
goal_rq = DataWriter(dp, Topic(dp, f"rq{act}/send_goalRequest", SendGoal, qos=q), qos=q)
goal_rr = DataReader(dp, Topic(dp, f"rr{act}/send_goalReply", rosidl.get("grasping_msgs/GraspPlanning_SendGoal_Response"), qos=q), qos=q)
plans = DataReader(dp, Topic(dp, "rt/preshape/grasp_plan", rosidl.get("preshape_msgs/GraspPlan"), qos=q), qos=q)
Goal, Object = rosidl.get("grasping_msgs/GraspPlanning_Goal"), rosidl.get("grasping_msgs/Object")
UUID, PointCloud2 = rosidl.get("unique_identifier_msgs/UUID"), rosidl.get("sensor_msgs/PointCloud2")
bag_writers, messages = peer.bag_writers(dp, bag)
view_a = [m for t, m in messages if t.endswith("view_a/points")][-1]


def rss_kib():
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))


def cloud(points):
    """`points` xyz float32 points (16 bytes each) in view_a's frame, as one row."""
    c = PointCloud2(**{k: getattr(view_a, k) for k in view_a.__annotations__})
    c.width, c.height, c.point_step, c.row_step = points, 1, 16, 16 * points
    c.data = bytes(16 * points)
    return c


def send_goal(c, timeout):
    """Sends a goal with cloud `c`; True or False as the node answers, None without answer."""
    gid = UUID(uuid=list(uuid.uuid4().bytes))
    goal_rq.write(SendGoal(goal_id=gid, goal=Goal(object=Object(name="box", header=c.header, point_cluster=c),
                                                  group_name="hand")))
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = goal_rr.take(N=1)
        if got:
            return got[0].accepted
        time.sleep(0.02)
    return None


def plan_the_bag():
    """Publishes the bag's clouds; the grasp counts of the plans that come within 30 s."""
    return peer.plan_bag(bag_writers, messages, plans, skip=("/tf_static",))


time.sleep(2.5)  # discovery
for topic, msg in messages:
    if topic == "/tf_static":
        bag_writers[topic].write(msg)
# Idle is the node at rest after it has planned: what planning itself takes is not a flood's.
out = {"planned_before": plan_the_bag()}
time.sleep(2.0)
out.update({"rss_before_kib": rss_kib(), "heavy": [], "many": [], "rss_after_kib": []})
heavy = cloud(max_points * 64 // 16 + 100_000)  # over max_points x 64 bytes + 1 MiB
many = cloud(max_points * 3)  # 48 bytes a max point: under the byte limit
for kind, c, timeout in (("heavy", heavy, 3.0), ("many", many, 10.0)):
    for _ in range(count):
        out[kind].append(send_goal(c, timeout))
        out["rss_after_kib"].append(rss_kib())
time.sleep(10.0)
out["rss_settled_kib"] = rss_kib()
out["planned_after"] = plan_the_bag()
print(json.dumps(out))
