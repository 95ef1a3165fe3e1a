"""SROS2 (issue 14): with ROS_SECURITY_ENABLE=true, ROS_SECURITY_STRATEGY=Enforce and a keystore
made here with openssl as `ros2 security` lays one out (sros2_keystore.py), the node joins only
as an authenticated participant. In a private network namespace, first the peers without
credentials: a Cyclone DDS peer publishing the cuboid's clouds 20 times and counting plans, and
`preshape echo` without security; neither gets anything and the node plans nothing. Then the
peers with credentials (enclave /tools): `preshape play` of the cuboid bag and `preshape echo`
of ~/grasp_plan, which gets the plan. The node still shuts down cleanly."""

import json
import os
import pathlib
import re
import subprocess
import sys

from sros2_keystore import make

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
CYCLONE = """<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="8MB"/></Internal></Domain></CycloneDDS>"""


def test_only_authenticated_peers_reach_the_node(tmp_path):
    assert BIN.exists(), "build with cargo build --release first"
    keystore = make(tmp_path / "keystore", ["/preshape", "/tools"])
    log, before = tmp_path / "node.log", tmp_path / "before.log"
    secure = f"ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE={keystore}"
    peer = f"{sys.executable} {ROOT / 'tests/peers/load_peer.py'} {ROOT / 'bags/cuboid.mcap'}"
    script = (
        "ip link set lo up && ip link set lo multicast on && "
        f"{secure} ROS_SECURITY_ENCLAVE_OVERRIDE=/preshape {BIN} node > {log} 2>&1 & N=$!; "
        # Without credentials: 20 pairs of clouds at 2 Hz from Cyclone, and a plain echo.
        f"{BIN} echo /preshape/grasp_plan --count 1 --timeout 12 > {tmp_path}/plain.txt 2>&1; echo $? > {tmp_path}/plain.rc & P=$!; "
        f"{peer} $N 2 20 > {tmp_path}/cyclone.json; "
        f"wait $P; cp {log} {before}; "
        # With credentials.
        f"{secure} ROS_SECURITY_ENCLAVE_OVERRIDE=/tools {BIN} echo /preshape/grasp_plan --count 1 --timeout 60 "
        f"> {tmp_path}/secure.txt 2>&1 & E=$!; "
        f"{secure} ROS_SECURITY_ENCLAVE_OVERRIDE=/tools {BIN} play --delay 4 {ROOT / 'bags/cuboid.mcap'} 2>/dev/null; "
        "wait $E; R=$?; kill -INT $N; wait $N; S=$?; [ $R = 0 ] && [ $S = 0 ]"
    )
    env = dict(os.environ, CYCLONEDDS_URI=CYCLONE, PYTHONPATH=str(ROOT / "tests/peers"), ROS_DISTRO="jazzy")
    for k in ("ROS_DOMAIN_ID", "RUST_LOG", "ROS_SECURITY_ENABLE"):
        env.pop(k, None)
    out = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True, env=env, timeout=240)
    text = log.read_text()
    assert out.returncode == 0, out.stderr[-3000:] + text + (tmp_path / "secure.txt").read_text()[-2000:]
    # Without credentials: no plan reached either peer, and none of their clouds was planned.
    cyclone = json.loads((tmp_path / "cyclone.json").read_text().strip().splitlines()[-1])
    assert cyclone["sent"] == 20 and cyclone["plans"] == 0, cyclone
    assert (tmp_path / "plain.rc").read_text().strip() == "1"
    assert "no message on /preshape/grasp_plan" in (tmp_path / "plain.txt").read_text()
    assert "plan" not in before.read_text().split("action /preshape/grasp_planning", 1)[1], before.read_text()
    # With credentials: the cuboid's plan, 24 grasps.
    plan = (tmp_path / "secure.txt").read_text()
    assert "frame_id: world" in plan, plan[-2000:]
    grasps = plan.split("\ngrasps:\n", 1)[1].split("\ntimings:", 1)[0]
    assert len(re.findall(r"^- id: P[12]-", grasps, re.M)) == 24, plan[-3000:]
    assert re.search(r"plan \d+ of \d+ pairs: 24 grasps", text), text
