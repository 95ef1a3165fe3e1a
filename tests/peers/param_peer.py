"""A Cyclone DDS peer that leans on the Preshape node's parameter services: it sets use_sim_time
(which the node must refuse like every other parameter), reads it back, sends a request of 2 000
parameters (more than the node takes, small enough for DDS to deliver), then a SetParameters
request of COUNT parameters REPEATS times (default 1), sampling the node's memory (its /proc
status) for 3 s after each, and once more 10 s after the last. Usage:
param_peer.py NODE_PID COUNT [REPEATS [BAG]]; with BAG it then publishes the bag and counts
the plans that come back. Prints a JSON summary. Run it where
the node runs, inside a private network namespace."""

import json
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import peer
import rosidl

pid, count = int(sys.argv[1]), int(sys.argv[2])
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 1
bag = sys.argv[4] if len(sys.argv) > 4 else None
dp = DomainParticipant(0)
q = peer.reliable


def endpoints(service, ty):
    rq = DataWriter(dp, Topic(dp, f"rq/preshape/{service}Request", rosidl.get(f"rcl_interfaces/{ty}_Request"), qos=q), qos=q)
    rr = DataReader(dp, Topic(dp, f"rr/preshape/{service}Reply", rosidl.get(f"rcl_interfaces/{ty}_Response"), qos=q), qos=q)
    return rq, rr


def call(ends, req, timeout=20.0):
    rq, rr = ends
    rq.write(req)
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = rr.take(N=1)
        if got:
            return got[0]
        time.sleep(0.02)
    return None


def rss_kib():
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))


Value = rosidl.get("rcl_interfaces/ParameterValue")
Param = rosidl.get("rcl_interfaces/Parameter")
SetReq = rosidl.get("rcl_interfaces/SetParameters_Request")
GetReq = rosidl.get("rcl_interfaces/GetParameters_Request")
set_ends, get_ends = endpoints("set_parameters", "SetParameters"), endpoints("get_parameters", "GetParameters")
time.sleep(2.0)  # discovery

out = {"rss_before_kib": rss_kib()}
r = call(set_ends, SetReq(parameters=[Param(name="use_sim_time", value=Value(type=1, bool_value=True))]))
out["use_sim_time_set"] = None if r is None else [[x.successful, x.reason] for x in r.results]
r = call(get_ends, GetReq(names=["use_sim_time", "mode"]))
out["read_back"] = None if r is None else [[v.type, v.bool_value, v.string_value] for v in r.values]
many = SetReq(parameters=[Param(name=f"q{i:06d}", value=Value(type=3, double_value=float(i))) for i in range(2000)])
r = call(set_ends, many)
out["many_results"] = None if r is None else len(r.results)
flood = SetReq(parameters=[Param(name=f"p{i:06d}", value=Value(type=3, double_value=float(i))) for i in range(count)])
out["flood_results"], out["rss_after_kib"] = [], []
for _ in range(repeats):
    r = call(set_ends, flood, timeout=2.0)
    out["flood_results"].append(None if r is None else len(r.results))
    out["flood_reasons"] = None if r is None else sorted({x.reason for x in r.results})[:3]
    for _ in range(6):
        out["rss_after_kib"].append(rss_kib())
        time.sleep(0.5)
time.sleep(10.0)
out["rss_settled_kib"] = rss_kib()
r = call(get_ends, GetReq(names=["mode"]))
out["still_serving"] = None if r is None else [v.string_value for v in r.values]
if bag:
    plans = DataReader(dp, Topic(dp, "rt/preshape/grasp_plan", rosidl.get("preshape_msgs/GraspPlan"), qos=q), qos=q)
    writers, messages = peer.bag_writers(dp, bag)
    time.sleep(1.0)  # discovery of the new endpoints
    out["planned_after"] = peer.plan_bag(writers, messages, plans)
print(json.dumps(out))
