"""A Cyclone DDS peer for the Preshape node: publishes /tf_static and the two striper clouds of a
bag, then waits for one preshape_msgs/GraspPlan (and, given a third argument, one
sensor_msgs/JointState on that topic) and prints a JSON summary. Run it where the
node runs, inside a private network namespace."""

import json
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import peer
import rosidl

bag, plan_topic = sys.argv[1], sys.argv[2]
joints_topic = sys.argv[3] if len(sys.argv) > 3 else None
reliable = peer.reliable

dp = DomainParticipant(0)
GraspPlan = rosidl.get("preshape_msgs/GraspPlan")
reader = DataReader(dp, Topic(dp, "rt" + plan_topic, GraspPlan, qos=reliable), qos=reliable)
joints_reader = None
if joints_topic:
    JointState = rosidl.get("sensor_msgs/JointState")
    joints_reader = DataReader(dp, Topic(dp, "rt" + joints_topic, JointState, qos=reliable), qos=reliable)

writers, messages = peer.bag_writers(dp, bag)

time.sleep(2.0)  # discovery
for topic, msg in messages:
    writers[topic].write(msg)
    time.sleep(0.3)

deadline = time.time() + 60
plan, joints = None, None
while time.time() < deadline:
    got = reader.take(N=1) if plan is None else []
    if got:
        p = got[0]
        plan = {
            "frame": p.header.frame_id,
            "patches": len(p.patches),
            "two": p.two_feature_sets,
            "three": p.three_feature_sets,
            "grasps": [{"id": g.id, "strategy": g.strategy, "aperture": g.aperture, "mu": g.min_friction_coefficient,
                        "joints": list(g.grasp_posture.joint_names), "contacts": [c.digit for c in g.contacts],
                        "pre": list(g.pre_grasp_posture.points[0].positions)} for g in p.grasps],
        }
    if joints_reader is not None and joints is None:
        got = joints_reader.take(N=1)
        if got:
            joints = {"name": list(got[0].name), "position": list(got[0].position)}
    if plan is not None and (joints_reader is None or joints is not None):
        if joints is not None:
            plan["joint_state"] = joints
        print(json.dumps(plan))
        sys.exit(0)
    time.sleep(0.1)
print("no GraspPlan received" if plan is None else "no JointState received", file=sys.stderr)
sys.exit(1)
