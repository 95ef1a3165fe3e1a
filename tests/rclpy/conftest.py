"""The real ROS 2 client against the node: rclpy on rmw_fastrtps_cpp (ROS 2 Kilted from PyPI, in
.venv-ros), with moveit_msgs, grasping_msgs, tf2_msgs and preshape_msgs built by colcon from
msg/ (scripts/ros-venv). scripts/test runs this folder inside a private network namespace, so
nothing here leaves the machine.

Fixtures: `ros`, one rclpy node for the session; `preshape`, which starts `preshape node` with
given `--ros-args` and stops it at the end of the test, returning its log."""

import os
import pathlib
import signal
import subprocess
import time

import pytest
import rclpy
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "preshape"
TYPES = {"sensor_msgs/msg/PointCloud2": PointCloud2, "tf2_msgs/msg/TFMessage": TFMessage}
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope="session")
def ros():
    if os.environ.get("PRESHAPE_NETNS") != "1":
        pytest.exit("run inside a private network namespace (scripts/test does)", returncode=2)
    rclpy.init()
    node = rclpy.create_node("rclpy_peer")
    yield node
    node.destroy_node()
    rclpy.shutdown()


class Preshape:
    """A running `preshape node`, its log in a file."""

    def __init__(self, tmp_path, args):
        assert BIN.exists(), "build with cargo build --release first"
        self.log = tmp_path / "node.log"
        env = dict(os.environ, RUST_LOG="error")
        self.proc = subprocess.Popen([str(BIN), "node", "--ros-args", *args], stdout=subprocess.DEVNULL,
                                     stderr=open(self.log, "w"), env=env)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.text()

    def text(self):
        return self.log.read_text()


@pytest.fixture
def preshape(tmp_path):
    started = []

    def start(*args):
        p = Preshape(tmp_path, list(args))
        started.append(p)
        return p

    yield start
    for p in started:
        # Shown by pytest when the test failed.
        print("node log:\n" + p.stop())


def spin_until(node, done, timeout=30.0, what="condition"):
    """Spins `node` until `done()` or `timeout` s; fails the test with `what` on timeout."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if done():
            return
        rclpy.spin_once(node, timeout_sec=0.05)
    pytest.fail(f"timed out waiting for {what}")


_SETTLED = set()


def spin_for(node, seconds):
    """Spins `node` for `seconds`."""
    end = time.time() + seconds
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.02)


def call(node, client, request, timeout=30.0):
    """A service call from rclpy's own client, waited for. `service_is_ready` says only that the
    client has found the server's endpoints: a request sent before the server has found the
    client's is lost, as between any two DDS nodes, so the first call of each client waits a
    second more."""
    spin_until(node, client.service_is_ready, timeout, f"service {client.srv_name}")
    if id(client) not in _SETTLED:
        _SETTLED.add(id(client))
        spin_for(node, 1.0)
    future = client.call_async(request)
    spin_until(node, future.done, timeout, f"an answer from {client.srv_name}")
    return future.result()


def bag_messages(name):
    """A shipped bag's messages as rclpy's own types: (topic, message), in order."""
    out = []
    with open(ROOT / "bags" / name, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            out.append((channel.topic, deserialize_message(message.data, TYPES[schema.name])))
    return out


class BagPublisher:
    """rclpy publishers for a bag's topics: /tf_static latched, the clouds reliable."""

    def __init__(self, node, name):
        self.node = node
        self.messages = bag_messages(name)
        self.pubs = {}
        for topic, msg in self.messages:
            if topic not in self.pubs:
                qos = LATCHED if topic == "/tf_static" else RELIABLE
                self.pubs[topic] = node.create_publisher(type(msg), topic, qos)

    def wait_for_node(self, timeout=30.0):
        """Until the node subscribes to every topic of the bag."""
        spin_until(self.node, lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()),
                   timeout, "the node's subscriptions")

    def publish(self, gap=0.3, skip=()):
        """Every message, `gap` s apart, but those on topics in `skip`."""
        for topic, msg in self.messages:
            if topic not in skip:
                self.pubs[topic].publish(msg)
                self.spin(gap)

    def publish_until(self, done, what, timeout=30.0, gap=0.3, each=lambda: None):
        """/tf_static once, then the clouds over and over until `done()`. A latched sample
        published while the node is still learning of this writer reaches it at Fast DDS's next
        heartbeat, up to 3 s later; clouds before that are refused for want of the transforms,
        as a robot's would be. `each()` runs before every cloud."""
        self.publish(gap, skip=[t for t in self.pubs if t != "/tf_static"])
        deadline = time.time() + timeout
        while time.time() < deadline:
            for topic, msg in self.messages:
                if topic != "/tf_static":
                    each()
                    self.pubs[topic].publish(msg)
                    self.spin(gap)
                    if done():
                        return
        pytest.fail(f"timed out waiting for {what}")

    def spin(self, seconds):
        spin_for(self.node, seconds)

    def destroy(self):
        for p in self.pubs.values():
            self.node.destroy_publisher(p)
