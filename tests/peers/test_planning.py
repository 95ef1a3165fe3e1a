"""MoveIt 2's way of asking for grasps, from an independent DDS implementation: a Cyclone DDS peer
(types from the .msg/.srv/.action files, nothing from the Rust code) calls the node's
moveit_msgs/srv/GraspPlanning service and grasping_msgs/action/GraspPlanning action in a private
network namespace, in both planning modes. The returned moveit_msgs/Grasp are checked here: the
wrist pose and postures through the hand's forward kinematics (written out in hand.py) reproduce
the contacts the GraspPlan publishes; approach and retreat are unit vectors in a named frame; the
ids are the GraspPlan's."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from hand import JOINTS, TIP_RADIUS, fingertips

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
CYCLONE = """<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="8MB"/></Internal></Domain></CycloneDDS>"""
SUCCESS, INVALID_OBJECT_NAME, UNABLE_TO_AQUIRE_SENSOR_DATA = 1, -19, -5
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6


def run_peer(tmp_path, mode, mapping="enhanced"):
    assert BIN.exists(), "build with cargo build --release first"
    log = tmp_path / "node.log"
    script = (
        "ip link set lo up && ip link set lo multicast on && "
        f"{BIN} node --ros-args -p mode:={mode} -p service_mapping:={mapping} -p max_contact_force:=12.5 > {log} 2>&1 & N=$!; "
        f"{sys.executable} {ROOT / 'tests/peers/planning_peer.py'} {ROOT / 'bags/cuboid.mcap'} /preshape {mode} {mapping}; R=$?; "
        "kill -INT $N; wait $N; exit $R"
    )
    env = dict(os.environ, CYCLONEDDS_URI=CYCLONE, PYTHONPATH=str(ROOT / "tests/peers"), ROS_DISTRO="jazzy",
               RUST_LOG="error")
    env.pop("ROS_DOMAIN_ID", None)
    try:
        out = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True, env=env,
                             timeout=240)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"timed out; peer: {e.stderr}; node: {log.read_text()}")
    assert out.returncode == 0, out.stderr + log.read_text()
    return json.loads(out.stdout.strip().splitlines()[-1]), log.read_text()


def check_grasps(grasps, plan, touch):
    """Each moveit_msgs/Grasp against the GraspPlan grasp of the same id."""
    by_id = {g["id"]: g for g in plan["grasps"]}
    for g in grasps:
        pg = by_id[g["id"]]
        assert g["frame"] == plan["frame"] == "world"
        assert g["joints"] == JOINTS
        # Forward kinematics of the closed posture: fingertip centres end the published paths,
        # a fingertip radius from tip contacts; of the preshape: they start them.
        final = fingertips(g["position"], g["orientation"], g["final"])
        pre = fingertips(g["position"], g["orientation"], g["pre"])
        for c in pg["contacts"]:
            assert np.linalg.norm(final[c["digit"]] - c["end"]) < 1e-6
            assert np.linalg.norm(pre[c["digit"]] - c["start"]) < 1e-6
            gap = np.linalg.norm(final[c["digit"]] - c["point"])
            assert gap >= TIP_RADIUS - 5e-4
            if c["kind"] == 1:
                assert abs(gap - TIP_RADIUS) < 5e-4
        t = g["translations"]
        for k in ("approach", "retreat", "place_retreat"):
            assert t[k]["frame"] == "world"
            assert abs(np.linalg.norm(t[k]["vector"]) - 1.0) < 1e-6
        # The approach is the collision-checked one; placing backs out along it; the retreat
        # lifts off the table (its normal is +z in world).
        assert np.allclose(t["approach"]["vector"], pg["approach"], atol=1e-6)
        assert abs(t["approach"]["desired"] - pg["approach_distance"]) < 1e-6 and pg["approach_distance"] > 0
        assert 0 < t["approach"]["min"] <= t["approach"]["desired"]
        assert np.allclose(t["place_retreat"]["vector"], -np.array(pg["approach"]), atol=1e-6)
        assert np.allclose(t["retreat"]["vector"], [0, 0, 1], atol=1e-3)
        assert abs(t["retreat"]["desired"] - 0.10) < 1e-6 and abs(t["retreat"]["min"] - 0.02) < 1e-6
        assert g["max_contact_force"] == 12.5
        assert g["touch"] == [touch]
        assert 0 < g["quality"] <= 1


@pytest.mark.parametrize("mode,mapping", [("continuous", "enhanced"), ("on_request", "enhanced"),
                                          ("on_request", "cyclone")])
def test_moveit_planning_service_and_action(tmp_path, mode, mapping):
    """Each mode; and the on_request case again as a client on rmw_cyclonedds would speak: every
    reply must echo that client's request header (its guid and the request's number)."""
    out, log = run_peer(tmp_path, mode, mapping)
    # No data yet: the service says so; a goal on the latest pair is accepted and ends aborted.
    assert out["no_data"]["code"] == UNABLE_TO_AQUIRE_SENSOR_DATA, out["no_data"]
    assert "no pair of clouds" in out["no_data"]["message"]
    nd = out["goal_no_data"]
    assert nd["accepted"] and nd["status"] == ABORTED and nd["grasps"] == []
    if mapping == "cyclone":
        assert out["echoes"] and all(ok for ok, _ in out["echoes"])
        seqs = [n for _, n in out["echoes"]]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    if mode == "on_request":
        assert out["plans_before_request"] == 0, "on_request must not plan before a request"
    else:
        assert out["plans_before_request"] == 3
    plan = out["plan"]
    # The service: the latest pair's grasps, the cuboid's 24 (8 top-down, 16 from the sides), as
    # GraspPlan and GraspList list them.
    s = out["service"]
    assert s["code"] == SUCCESS, s["message"]
    assert [g["id"] for g in s["grasps"]] == plan["ids"] == out["list_ids"]
    assert len(s["grasps"]) == 24
    check_grasps(s["grasps"], plan, "object_1")
    inv = out["invalid"]
    assert inv["code"] == INVALID_OBJECT_NAME and inv["grasps"] == 0 and "nope" in inv["message"]
    # One object on the table: asked for by name, the same grasps; another name is no object.
    assert [o for o, _ in out["plan_objects"]] == [1]
    assert out["object_1"]["code"] == SUCCESS and out["object_1"]["ids"] == plan["ids"]
    o2 = out["object_2"]
    assert o2["code"] == INVALID_OBJECT_NAME and o2["ids"] == [] and "object_1" in o2["message"], o2
    # The action on the latest pair: the same plan, not planned again.
    gl = out["goal_latest"]
    assert gl["accepted"] and gl["status"] == SUCCEEDED
    assert [g["id"] for g in gl["grasps"]] == plan["ids"]
    # The action on a cloud it brought (one view): planned for it, named as the goal names it.
    # One striper view never shows two opposed faces of the cuboid: its grasps, if any, are on
    # the sides it infers (objects.hidden_faces); without grasps the goal ends aborted.
    gc = out["goal_cloud"]
    assert gc["accepted"]
    cp = out["cloud_plan"]
    assert cp["frames"] == [cp["view_a"]] and cp["patches"] >= 3
    assert gc["status"] == (SUCCEEDED if gc["grasps"] else ABORTED)
    for g in gc["grasps"]:
        assert g["touch"] == ["box"] and g["frame"] == "world"
    # Feedback carried the grasps of each goal that found some.
    fb = {tuple(f["id"]): f["grasps"] for f in out["feedback"]}
    assert fb.get(tuple(gl["id"])) == len(gl["grasps"])
    # Cancel at once: canceled with no grasps if the cancel came while planning, else it had ended.
    gx = out["goal_canceled"]
    assert gx["accepted"]
    if gx["cancel"]["code"] == 0:
        assert gx["cancel"]["canceling"] == [gx["id"]]
        assert gx["status"] == CANCELED and gx["grasps"] == []
    else:
        assert gx["cancel"]["code"] == 3 and gx["status"] in (SUCCEEDED, ABORTED)
    assert out["cancel_unknown"] == 2
    assert out["goal_unknown_frame"]["accepted"] is False
    gb = out["goal_broken_cloud"]
    assert gb["accepted"] and gb["status"] == ABORTED and gb["grasps"] == []
    assert "goal refused: its object's point_cluster: no transform from nowhere to world" in log
    assert "a goal's cloud not planned: view 0" in log and "data holds 100 bytes" in log
    assert out["service_after"] == {"code": SUCCESS, "grasps": 24}
    # A burst of ten goals with clouds (within the services' DDS history of 10): every one
    # answered, at least the queue's four accepted, any beyond refused with the reason logged,
    # and every accepted one ended with a result.
    b = out["burst"]
    assert len(b["accepted"]) == 10 and sum(b["accepted"]) >= 4
    assert len(b["statuses"]) == sum(b["accepted"]) and set(b["statuses"]) <= {SUCCEEDED, ABORTED}
    if not all(b["accepted"]):
        assert "goals' clouds are waiting to be planned" in log
    # The status topic lists the goals with their end states.
    st = {tuple(s["id"]): s["status"] for s in out["status"]}
    assert st.get(tuple(gl["id"])) == SUCCEEDED
    # Plans: the stream's (continuous) or the one the first request asked for, and each cloud's.
    assert out["plans_total"] == (3 if mode == "continuous" else 1) + 2
