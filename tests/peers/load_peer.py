"""A Cyclone DDS peer that feeds the Preshape node: it publishes a bag's pair of clouds PAIRS times,
stamped now, at most RATE a second, counts the GraspPlans that come back, and samples the node's
memory (its /proc status) after every pair. With --lockstep it waits for each pair's plan before
the next (30 s at most: a liveness bound), so what is counted does not depend on how fast this
machine runs. With --stall it is instead a stalled subscriber: it subscribes reliably to the
node's labelled clouds and never reads them until it is killed; a reliable reader whose history
is full acknowledges nothing more, so every labelled cloud stays unacknowledged in the node's
writer.

Usage: load_peer.py BAG NODE_PID RATE PAIRS [--stall | --lockstep]. Prints a JSON summary. Run
it where the node runs, inside a private network namespace."""

import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import peer
import rosidl

bag, pid, rate, pairs = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
stall, lockstep = "--stall" in sys.argv[5:], "--lockstep" in sys.argv[5:]


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


dp = DomainParticipant(0)
if stall:
    # A process of its own: a reader stuck on a full history must not hold up the counting.
    PointCloud2 = rosidl.get("sensor_msgs/PointCloud2")
    full = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepAll,
               Policy.ResourceLimits(max_samples=1, max_instances=1, max_samples_per_instance=1), peer.XCDR1)
    stalled = [DataReader(dp, Topic(dp, f"rt/preshape/labels/{view}", PointCloud2, qos=full), qos=full)
               for view in ("view_a", "view_b")]
    while True:
        time.sleep(1.0)
GraspPlan = rosidl.get("preshape_msgs/GraspPlan")
plans = DataReader(dp, Topic(dp, "rt/preshape/grasp_plan", GraspPlan, qos=peer.reliable), qos=peer.reliable)
writers, messages = peer.bag_writers(dp, bag)
tf = [m for t, m in messages if t == "/tf_static"]
clouds = [(t, m) for t, m in messages if t != "/tf_static"][:2]
time.sleep(2.0)  # discovery
for m in tf:
    writers["/tf_static"].write(m)

received, samples = 0, []
for n in range(pairs):
    started = time.time()
    sec, nsec = int(started), int((started % 1) * 1e9)
    for topic, m in clouds:
        m.header = type(m.header)(stamp=type(m.header.stamp)(sec=sec, nanosec=nsec), frame_id=m.header.frame_id)
        writers[topic].write(m)
    deadline = started + (30.0 if lockstep else 0.0)
    while True:
        got = len(plans.take(N=100))
        received += got
        if not lockstep or got or time.time() > deadline:
            break
        time.sleep(0.005)
    samples.append(rss_kib(pid))
    time.sleep(max(0.0, started + 1.0 / rate - time.time()))
time.sleep(1.0)
received += len(plans.take(N=100))
print(json.dumps({"sent": pairs, "plans": received, "rss_kib": samples}))
