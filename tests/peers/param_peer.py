"""A Cyclone DDS peer that leans on the Preshape node's parameter services: it sets use_sim_time
(which the node must refuse like every other parameter), reads it back, then sends one
SetParameters request of COUNT parameters and samples the node's memory (its /proc status) for
a few seconds after. Usage: param_peer.py NODE_PID COUNT. Prints a JSON summary. Run it where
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
flood = SetReq(parameters=[Param(name=f"p{i:06d}", value=Value(type=3, double_value=float(i))) for i in range(count)])
r = call(set_ends, flood, timeout=30.0)
out["flood_results"] = None if r is None else len(r.results)
out["flood_reasons"] = None if r is None else sorted({x.reason for x in r.results})[:3]
samples = []
for _ in range(6):
    samples.append(rss_kib())
    time.sleep(0.5)
out["rss_after_kib"] = samples
r = call(get_ends, GetReq(names=["mode"]))
out["still_serving"] = None if r is None else [v.string_value for v in r.values]
print(json.dumps(out))
