"""The Rust node and an independent DDS implementation (Cyclone DDS from PyPI), in a private
network namespace: the Cyclone peer publishes a bag's clouds and /tf_static, the node plans, and
the peer's received GraspPlan is checked here."""

import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
CYCLONE = """<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="8MB"/></Internal></Domain></CycloneDDS>"""


def test_cyclone_peer_gets_the_nodes_grasp_plan(tmp_path):
    assert BIN.exists(), "build with cargo build --release first"
    log = tmp_path / "node.log"
    script = (
        "ip link set lo up && ip link set lo multicast on && "
        f"{BIN} node --ros-args -p publish_best_grasp_joints:=true > {log} 2>&1 & N=$!; "
        f"{sys.executable} {ROOT / 'tests/peers/cyclone_peer.py'} {ROOT / 'bags/cuboid.mcap'} /preshape/grasp_plan "
        "/preshape/best_grasp/joint_states; R=$?; "
        "kill -INT $N; wait $N; exit $R"
    )
    env = dict(os.environ, CYCLONEDDS_URI=CYCLONE, PYTHONPATH=str(ROOT / "tests/peers"), ROS_DISTRO="jazzy",
               RUST_LOG="warn,rustdds::network::udp_sender=error,rustdds::network::udp_listener=error")
    env.pop("ROS_DOMAIN_ID", None)
    out = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True, env=env, timeout=180)
    assert out.returncode == 0, out.stderr + log.read_text()
    plan = json.loads(out.stdout.strip().splitlines()[-1])
    # The cuboid: 4 opposed pairs of side faces, no 3-feature set, both strategies on each,
    # from above and from the four side approaches.
    assert plan["frame"] == "world"
    assert (plan["two"], plan["three"]) == (4, 0)
    assert len(plan["grasps"]) == 24
    assert sorted(g["strategy"] for g in plan["grasps"]) == [1] * 12 + [2] * 12
    for g in plan["grasps"]:
        assert g["mu"] < 1e-3
        assert min(abs(g["aperture"] - 0.066), abs(g["aperture"] - 0.086)) < 0.002
        assert g["joints"][0] == "thumb_proximal" and len(g["joints"]) == 11
        assert g["contacts"] == ["thumb", "finger_1", "finger_2"]
    # sensor_msgs/JointState, as Cyclone decodes it: the best grasp's preshape, joint by joint.
    js = plan["joint_state"]
    assert js["name"] == plan["grasps"][0]["joints"]
    assert len(js["position"]) == 11
    assert max(abs(a - b) for a, b in zip(js["position"], plan["grasps"][0]["pre"])) < 1e-9
