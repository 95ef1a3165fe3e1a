"""A Cyclone DDS peer that floods the Preshape node's /tf: COUNT transforms with new frame names
(1000 a message), then as many NaN transforms with new names, sampling the node's memory (its
/proc status). It then waits WAIT seconds and publishes a bag's /tf_static and clouds, stamped
now, every 2 s until the GraspPlan comes. Usage: tf_flood_peer.py BAG NODE_PID COUNT WAIT. Prints a
JSON summary. Run it where the node runs, inside a private network namespace."""

import json
import math
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import peer
import rosidl

bag, pid, count, wait = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])


def rss_kib():
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))


dp = DomainParticipant(0)
TFMessage = rosidl.get("tf2_msgs/TFMessage")
Stamped = rosidl.get("geometry_msgs/TransformStamped")
Transform, Vector3, Quaternion = (rosidl.get(f"geometry_msgs/{t}") for t in ("Transform", "Vector3", "Quaternion"))
Header, Time = rosidl.get("std_msgs/Header"), rosidl.get("builtin_interfaces/Time")
tf = DataWriter(dp, Topic(dp, "rt/tf", TFMessage, qos=peer.reliable), qos=peer.reliable)
plans = DataReader(dp, Topic(dp, "rt/preshape/grasp_plan", rosidl.get("preshape_msgs/GraspPlan"), qos=peer.reliable),
                   qos=peer.reliable)
writers, messages = peer.bag_writers(dp, bag)
time.sleep(2.0)  # discovery


def flood(prefix, value):
    now = time.time()
    stamp = Time(sec=int(now), nanosec=0)
    for start in range(0, count, 1000):
        tf.write(TFMessage(transforms=[
            Stamped(header=Header(stamp=stamp, frame_id="world"), child_frame_id=f"{prefix}{k}",
                    transform=Transform(translation=Vector3(x=value, y=0.0, z=0.0),
                                        rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)))
            for k in range(start, min(count, start + 1000))]))
        time.sleep(0.01)


out = {"rss_before_kib": rss_kib()}
flood("flood_", 1.0)
flood("nan_", math.nan)
samples = []
end = time.time() + wait
while time.time() < end:
    samples.append(rss_kib())
    time.sleep(0.5)
out["rss_kib"] = samples
# The bag's frames and clouds, freshly stamped, every 2 s until a plan comes (a node slow to
# work through the flood has its flood frames stale later; the deadline is a hang guard).
deadline, got, next_send = time.time() + 30, None, 0.0
while time.time() < deadline and got is None:
    if time.time() >= next_send:
        now = time.time()
        for topic, m in messages:
            if topic != "/tf_static":
                m.header = type(m.header)(stamp=Time(sec=int(now), nanosec=int((now % 1) * 1e9)), frame_id=m.header.frame_id)
            writers[topic].write(m)
        next_send = now + 2.0
    g = plans.take(N=1)
    got = g[0] if g else None
    time.sleep(0.05)
out["plan_grasps"] = None if got is None else len(got.grasps)
out["rss_after_kib"] = rss_kib()
print(json.dumps(out))
