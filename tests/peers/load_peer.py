"""A Cyclone DDS peer that loads the Preshape node: it publishes a bag's pair of clouds again and
again, stamped now, at RATE Hz for SECONDS, counts the GraspPlans that come back, and samples the
node's memory (its /proc status) once a second. With --stall it is instead a stalled subscriber:
it subscribes reliably to the node's labelled clouds for SECONDS and never reads them; a reliable
reader whose history is full acknowledges nothing more, so every labelled cloud stays
unacknowledged in the node's writer.

Usage: load_peer.py BAG NODE_PID RATE SECONDS [--stall | --labels] (--labels: also count the
labelled clouds that come back). Prints a JSON summary. Run it where
the node runs, inside a private network namespace."""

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

bag, pid, rate, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
stall = "--stall" in sys.argv[5:]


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
    time.sleep(seconds + 3.0)
    sys.exit(0)
GraspPlan = rosidl.get("preshape_msgs/GraspPlan")
plans = DataReader(dp, Topic(dp, "rt/preshape/grasp_plan", GraspPlan, qos=peer.reliable), qos=peer.reliable)
labels = []
if "--labels" in sys.argv[5:]:
    PointCloud2 = rosidl.get("sensor_msgs/PointCloud2")
    labels = [DataReader(dp, Topic(dp, f"rt/preshape/labels/{view}", PointCloud2, qos=peer.reliable), qos=peer.reliable)
              for view in ("view_a", "view_b")]
writers, messages = peer.bag_writers(dp, bag)
tf = [m for t, m in messages if t == "/tf_static"]
clouds = [(t, m) for t, m in messages if t != "/tf_static"][:2]
time.sleep(2.0)  # discovery
for m in tf:
    writers["/tf_static"].write(m)

received, labelled, stamps, samples = 0, 0, [], []
start = time.time()
next_pair, next_sample, n = start, start, 0
while time.time() < start + seconds:
    now = time.time()
    if now >= next_pair:
        sec, nsec = int(now), int((now % 1) * 1e9)
        for topic, m in clouds:
            m.header = type(m.header)(stamp=type(m.header.stamp)(sec=sec, nanosec=nsec), frame_id=m.header.frame_id)
            writers[topic].write(m)
        n += 1
        next_pair = start + n / rate
    if now >= next_sample:
        samples.append(rss_kib(pid))
        next_sample += 1.0
    for r in labels:
        labelled += len(r.take(N=10))
    for p in plans.take(N=100):
        received += 1
        stamps.append(time.time())
    time.sleep(min(0.002, max(0.0, next_pair - time.time())))
time.sleep(1.0)
received += len(plans.take(N=100))
gaps = [b - a for a, b in zip(stamps, stamps[1:])]
print(json.dumps({"sent": n, "plans": received, "labels": labelled, "rss_kib": samples, "longest_gap": max(gaps, default=None)}))
