"""Peers that are not friendly, from an independent DDS implementation (Cyclone DDS), each in a
private network namespace with the node:
- a subscriber that stops reading must neither grow the node nor stop it (issue 14, item 3): a
  Cyclone peer feeds the cuboid's pair at 10 Hz (stamped now) and counts the plans, a second one
  subscribes reliably to ~/labels/* and never reads (a reliable reader with a full history
  acknowledges nothing). Before the fix the node's writers kept every unacknowledged labelled
  cloud: 20 MB to 778 MB in 30 s;
- the parameter services (item 6): use_sim_time set by a peer is refused like every other
  parameter (it used to be accepted and read back true), a request of 2 000 parameters gets an
  empty answer and a reason in the log, and eight of 100 000 parameters (5.6 MB each) are
  dropped by the DDS layer unread, leaving the node's memory where it was (issue 33);
- planning goals with oversized clouds (issue 33): dropped unread over the byte limit, refused
  by their points under it, the memory back where it was, the next pairs planned."""

import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
CYCLONE = """<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="8MB"/></Internal></Domain></CycloneDDS>"""
RATE, PAIRS = 10, 200
# The node plans 256 x 256 pairs in ~55 MB; what a stalled subscriber may add is its writers'
# windows (8 labelled clouds of ~1.3 MB per view) and the heap's slack.
MAX_RSS_KIB = 150 * 1024


def in_namespace(tmp_path, peer_commands, node_env="", setup="", node_args=""):
    """Runs the node (with `node_env`, shell assignments, and `node_args`) and `peer_commands`
    (shell, $N the node's pid) in a private network namespace prepared by `setup`; returns the
    last peer's JSON line and the node's log."""
    log = tmp_path / "node.log"
    script = (
        f"ip link set lo up && ip link set lo multicast on && {setup}"
        f"{node_env} {BIN} node {node_args} > {log} 2>&1 & N=$!; {peer_commands}; R=$?; "
        "kill -INT $N; wait $N; exit $R"
    )
    env = dict(os.environ, CYCLONEDDS_URI=CYCLONE, PYTHONPATH=str(ROOT / "tests/peers"), ROS_DISTRO="jazzy",
               RUST_LOG="error")
    env.pop("ROS_DOMAIN_ID", None)
    out = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True, env=env, timeout=180)
    text = log.read_text()
    assert out.returncode == 0, out.stderr[-3000:] + text
    return json.loads(out.stdout.strip().splitlines()[-1]), text


def test_a_stalled_subscriber_neither_grows_nor_stops_the_node(tmp_path):
    assert BIN.exists(), "build with cargo build --release first"
    peer = f"{sys.executable} {ROOT / 'tests/peers/load_peer.py'} {ROOT / 'bags/cuboid.mcap'}"
    run, text = in_namespace(tmp_path, f"{peer} $N {RATE} {PAIRS} --stall & S=$!; "
                                       f"{peer} $N {RATE} {PAIRS} --lockstep; R=$?; kill $S; (exit $R)")
    # Every pair planned and its plan delivered (the peer waits for each): the stalled reader
    # holds up only its own topic.
    assert run["plans"] == run["sent"] == PAIRS, run
    assert max(run["rss_kib"]) < MAX_RSS_KIB, run["rss_kib"]
    # The node says why the labelled clouds stop.
    assert "~/labels/* not sent" in text and "acknowledges nothing" in text, text


def test_parameter_services_refuse_use_sim_time_and_bound_a_flood(tmp_path):
    assert BIN.exists(), "build with cargo build --release first"
    run, text = in_namespace(tmp_path, f"{sys.executable} {ROOT / 'tests/peers/param_peer.py'} $N 100000 8 "
                                       f"{ROOT / 'bags/cuboid.mcap'}")
    (ok, reason), = run["use_sim_time_set"]
    assert not ok and "use_sim_time is fixed while the node runs" in reason, run
    # Read back: still false (type 1, bool), and the node's own parameters answer.
    assert run["read_back"] == [[1, False, ""], [4, False, "continuous"]], run
    # 2 000 names (110 kB): delivered, answered empty, the reason logged.
    assert run["many_results"] == 0, run
    assert "set_parameters request of 2000 names refused" in text, text
    # 100 000 names (5.6 MB), eight times: over the 1 MiB a parameter request may weigh, each
    # is dropped by the DDS layer from its first fragment (no answer), and the node says so.
    # Its memory neither grows nor stays up: it used to climb 23 -> 935 MB and stay.
    assert run["flood_results"] == [None] * 8, run
    assert "dropped unread: over the 1.0 MB the node takes" in text, text
    assert "rq/preshape/set_parametersRequest" in text, text
    assert max(run["rss_after_kib"]) < 300 * 1024, run
    assert run["rss_settled_kib"] <= 1.2 * run["rss_before_kib"], run
    assert run["still_serving"] == ["continuous"], run
    # And it plans what comes next: the cuboid's three pairs, 24 grasps each.
    assert run["planned_after"] == [24, 24, 24], run


def test_planning_goals_with_oversized_clouds_neither_grow_nor_stop_the_node(tmp_path):
    """Issue 33: a planning request's bytes are bounded as well as its points. With max_points
    70 000 a request may weigh 70 000 x 64 B + 1 MiB = 5.5 MB: eight goals whose clouds weigh
    6.1 MB are dropped by the DDS layer unread (no answer) and the node says so; eight whose
    clouds weigh 3.4 MB (210 000 points) arrive, are accepted and refused for their points. The
    node's memory stays within 20% of what it holds at rest after planning, and it plans the
    next pairs as before."""
    assert BIN.exists(), "build with cargo build --release first"
    peer = f"{sys.executable} {ROOT / 'tests/peers/goal_flood_peer.py'} {ROOT / 'bags/cuboid.mcap'} $N 70000 8"
    run, text = in_namespace(tmp_path, peer, node_args="--ros-args -p max_points:=70000")
    assert run["planned_before"] == [24, 24, 24], run
    assert run["heavy"] == [None] * 8, run
    assert text.count("send_goalRequest dropped unread: over the 5.5 MB the node takes") == 8, text
    assert run["many"] == [True] * 8, run
    assert "210000 points exceed max_points = 70000" in text, text
    assert max(run["rss_after_kib"]) < 300 * 1024, run
    assert run["rss_settled_kib"] <= 1.2 * run["rss_before_kib"], run
    assert run["planned_after"] == [24, 24, 24], run


def test_a_tf_flood_neither_grows_the_node_nor_blinds_it_for_long(tmp_path):
    """Item 5: 20 000 new frame names on /tf, then 20 000 NaN transforms with new names. The
    buffer keeps at most 10 000 frames, the NaN ones are refused and logged for the first 100
    pairs of frames only; 11 s later (the flood's frames stale by tf2's cache time) the cuboid
    bag's static frames displace them and its pair is planned."""
    assert BIN.exists(), "build with cargo build --release first"
    peer = f"{sys.executable} {ROOT / 'tests/peers/tf_flood_peer.py'} {ROOT / 'bags/cuboid.mcap'}"
    run, text = in_namespace(tmp_path, f"{peer} $N 20000 11")
    assert max(run["rss_kib"] + [run["rss_after_kib"]]) < MAX_RSS_KIB, run
    assert run["plan_grasps"] == 24, (run, text[-3000:])
    refusals = [l for l in text.splitlines() if l.startswith("[preshape] /tf:")]
    assert 0 < len(refusals) <= 110, len(refusals)


def test_forged_fragments_neither_abort_nor_grow_the_node(tmp_path):
    """Item 1: ~1 KB DATA_FRAGs from participants nobody discovered, claiming 512 MiB, 1 GiB and
    4 GiB samples, to every port the node listens on (unicast and the multicast group), for the
    discovery readers and the first user readers. RustDDS 0.15.1 allocated each claim at once and
    the node aborted; the vendored fix (vendor/README.md) holds what arrived, not what is
    claimed. Afterwards the node plans every pair a peer sends."""
    assert BIN.exists(), "build with cargo build --release first"
    forge = f"{sys.executable} {ROOT / 'tests/peers/forge_peer.py'}"
    peer = f"{sys.executable} {ROOT / 'tests/peers/load_peer.py'} {ROOT / 'bags/cuboid.mcap'}"
    log = tmp_path / "forge.json"
    run, text = in_namespace(tmp_path, f"{forge} $N > {log} && {peer} $N 10 20 --lockstep")
    forged = json.loads(log.read_text())
    assert forged["alive"] and forged["sent"] > 1000, forged
    assert forged["rss_kib"] < MAX_RSS_KIB, forged
    assert run["plans"] == run["sent"] == 20, run
    assert max(run["rss_kib"]) < MAX_RSS_KIB, run["rss_kib"]


def test_localhost_only_listens_on_loopback_only(tmp_path):
    """Item 1's second half: with ROS_LOCALHOST_ONLY=1 every DDS port of the node is bound to
    127.0.0.1 or to the multicast group (joined on loopback only), never to 0.0.0.0, so nothing
    sent to another of the host's addresses (here 10.7.0.1) reaches it. The node still
    plans what a peer on loopback sends."""
    assert BIN.exists(), "build with cargo build --release first"
    forge = f"{sys.executable} {ROOT / 'tests/peers/forge_peer.py'}"
    peer = f"{sys.executable} {ROOT / 'tests/peers/load_peer.py'} {ROOT / 'bags/cuboid.mcap'}"
    log = tmp_path / "sockets.json"
    setup = "ip addr add 10.7.0.1/32 dev lo && "
    run, text = in_namespace(tmp_path, f"{forge} $N --sockets-only > {log} && {peer} $N 10 5 --lockstep",
                             node_env="ROS_LOCALHOST_ONLY=1", setup=setup)
    sockets = json.loads(log.read_text())["sockets"]
    # RTPS ports (domain 0: 7400 + ...); the senders' ephemeral ports take no datagrams the node reads.
    listening = [(ip, port) for ip, port in sockets if port < 32768]
    assert len(listening) >= 4, sockets
    assert all(ip in ("127.0.0.1", "239.255.0.1") for ip, _ in listening), sockets
    assert run["plans"] == run["sent"] == 5, run
