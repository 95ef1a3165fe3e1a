"""Independent ROS 2 tooling reads Preshape's bags.

rosbags (AnyReader) and mcap-ros2-support each decode every message of the shipped bags and of a
replay output from the schemas embedded in the files; values are checked against geometry
computed here and against the Rust side's own summary of what it published.
"""

import json
import pathlib
import subprocess

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
BAGS = sorted((ROOT / "bags").glob("*.mcap"))

from hand import JOINTS, TIP_RADIUS, fingertips, quat_matrix


def read_rosbags(path):
    out = []
    with AnyReader([path]) as reader:
        for conn, stamp, raw in reader.messages():
            out.append((conn.topic, stamp, reader.deserialize(raw, conn.msgtype)))
    return out


def read_mcap_ros2(path):
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.append((channel.topic, message.log_time, decoded, schema.name))
    return out


@pytest.mark.parametrize("bag", BAGS, ids=[b.stem for b in BAGS])
def test_shipped_bags_decode_and_table_points_lie_on_the_table(bag):
    a = read_rosbags(bag)
    b = read_mcap_ros2(bag)
    # The striper's bags: 3 pairs of 256 x 256 views; the depth camera's: 2 pairs of 640 x 480.
    # camera_single_*: one camera alone.
    camera = bag.stem.startswith("camera_")
    cameras = 1 if bag.stem.startswith("camera_single_") else 2
    pairs, (w, h) = (2, (640, 480)) if camera else (3, (256, 256))
    assert len(a) == len(b) == 1 + cameras * pairs  # /tf_static and the sets of views
    tf = {}
    for topic, _, msg in a:
        if topic == "/tf_static":
            for t in msg.transforms:
                tr, q = t.transform.translation, t.transform.rotation
                tf[t.child_frame_id] = (quat_matrix(q.x, q.y, q.z, q.w), np.array([tr.x, tr.y, tr.z]))
                assert t.header.frame_id == "world"
    if camera:
        assert set(tf) == {f"camera_{c}_depth_optical_frame" for c in "ab"[:cameras]}
    else:
        assert set(tf) == {"striper_view_a_optical", "striper_view_b_optical"}
    for (topic, stamp, m1), (topic2, stamp2, m2, schema) in zip(a, b):
        assert topic == topic2 and stamp == stamp2
        if topic == "/tf_static":
            continue
        assert schema == "sensor_msgs/msg/PointCloud2"
        assert (m1.width, m1.height, m1.point_step, m1.row_step) == (w, h, 16, 16 * w)
        assert [f.name for f in m1.fields] == ["x", "y", "z", "label"]
        assert bytes(m1.data) == bytes(m2.data)
        pts = np.frombuffer(bytes(m1.data), dtype=np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("l", "<u4")]))
        r, t = tf[m1.header.frame_id]
        table = pts[pts["l"] == 1]
        xyz = np.stack([table["x"], table["y"], table["z"]], axis=1).astype(np.float64)
        world = xyz @ r.T + t
        assert len(world) > 20000
        if camera:
            # A pinhole: every point on its pixel's ray, x/z = (u - cx)/f with f = 600 px and
            # the centre mid-image; depth noise 1.5 mm at 0.5 m growing as z^2, 1 mm units.
            valid = np.isfinite(pts["z"])
            u = np.tile(np.arange(w), h)[valid]
            assert np.abs(pts["x"][valid] / pts["z"][valid] * 600 + (w - 1) / 2 - u).max() < 0.01
            sigma = 0.0015 * (xyz[:, 2] / 0.5) ** 2
            assert np.all(np.abs(world[:, 2]) < 5.5 * sigma + 0.0005)
        else:
            # Depth noise 0.3 mm and 256 levels over 200 mm: 4σ plus half a level, times cos 45°.
            assert np.abs(world[:, 2]).max() < (4 * 0.0003 + 0.0004) * 0.7072 + 1e-4


def test_replay_output_decodes_and_matches_the_planner():
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: build with cargo build --release first")
    src = ROOT / "bags" / "polyhedron.mcap"
    out = ROOT / "target" / "peer-replay.mcap"
    summary = ROOT / "target" / "peer-replay.json"
    subprocess.run([str(BIN), "replay", str(src), "--out", str(out), "--summary", str(summary)], check=True, capture_output=True)
    expected = json.loads(summary.read_text())
    a = read_rosbags(out)
    b = read_mcap_ros2(out)
    assert len(a) == len(b)
    topics = {t for t, _, _ in a}
    assert {"/preshape/grasp_plan", "/preshape/grasps", "/preshape/markers", "/preshape/labels/view_a",
            "/preshape/labels/view_b", "/tf_static"} <= topics
    # moveit_msgs/Grasp lists, decoded from the bag's own schema: one per plan, the same grasps.
    lists = [m for t, _, m in a if t == "/preshape/grasps"]
    for gl, plan in zip(lists, [m for t, _, m in a if t == "/preshape/grasp_plan"]):
        assert gl.header.stamp == plan.header.stamp
        assert [g.id for g in gl.grasps] == [g.id for g in plan.grasps]
        for g, pg in zip(gl.grasps, plan.grasps):
            assert list(g.grasp_posture.points[-1].positions) == list(pg.grasp_posture.points[-1].positions)
            assert g.allowed_touch_objects == [f"object_{pg.object}"]
    plans = [m for t, _, m in a if t == "/preshape/grasp_plan"]
    plans_b = [m for t, _, m, _ in b if t == "/preshape/grasp_plan"]
    assert len(plans) == len(expected) == 3
    for plan, plan_b, want in zip(plans, plans_b, expected):
        assert plan.header.frame_id == "world"
        assert len(plan.patches) == want["patches"]
        assert plan.two_feature_sets == want["two_feature_sets"] and plan.three_feature_sets == want["three_feature_sets"]
        assert len(plan.attempts) == want["attempts"]
        assert [g.id for g in plan.grasps] == [g["id"] for g in want["grasps"]] == [g.id for g in plan_b.grasps]
        assert len(plan.grasps) > 0
        for g, w in zip(plan.grasps, want["grasps"]):
            assert g.strategy == w["strategy"] and g.aperture == w["aperture"] and g.abduction == w["abduction"]
            assert g.min_friction_coefficient == w["min_friction_coefficient"]
            p = g.wrist_pose.pose
            assert [p.position.x, p.position.y, p.position.z] == w["position"]
            assert [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] == w["orientation_xyzw"]
            assert list(g.grasp_posture.joint_names) == JOINTS
            # The published contact posture through the published wrist pose, by the hand model
            # written out above: its fingertip centres end the published paths, one fingertip
            # radius (or more, for a contact on the distal pad) from the contact points.
            tips = fingertips([p.position.x, p.position.y, p.position.z],
                              [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w],
                              list(g.grasp_posture.points[-1].positions))
            for c, cw in zip(g.contacts, w["contacts"]):
                tip = tips[c.digit]
                end = c.path[-1]
                assert np.linalg.norm(tip - [end.x, end.y, end.z]) < 1e-9
                gap = np.linalg.norm(tip - [c.point.x, c.point.y, c.point.z])
                assert gap >= TIP_RADIUS - 5e-4
                if c.kind == 1:  # a tip contact: the sphere touches
                    assert abs(gap - TIP_RADIUS) < 5e-4
                assert [c.point.x, c.point.y, c.point.z] == cw["point"] and c.digit == cw["digit"]
