"""What the Cyclone DDS peers share: the QoS profiles the node's endpoints match, and a bag's
/tf_static and clouds as DataWriters with the messages to write on them, and publishing them
to count the plans that come back."""

import time

from cyclonedds.core import Policy, Qos
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from mcap.reader import make_reader

import rosidl

XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10), XCDR1)
latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
              Policy.History.KeepLast(10), XCDR1)


def bag_writers(dp, bag):
    """A writer per topic of `bag` (latched for /tf_static), and its messages in order as
    (topic, decoded message)."""
    types = {"sensor_msgs/msg/PointCloud2": rosidl.get("sensor_msgs/PointCloud2"),
             "tf2_msgs/msg/TFMessage": rosidl.get("tf2_msgs/TFMessage")}
    writers, messages = {}, []
    with open(bag, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            cls = types[schema.name]
            if channel.topic not in writers:
                q = latched if channel.topic == "/tf_static" else reliable
                writers[channel.topic] = DataWriter(dp, Topic(dp, "rt" + channel.topic, cls, qos=q), qos=q)
            messages.append((channel.topic, cls.deserialize(message.data)))
    return writers, messages


def plan_bag(writers, messages, plans, skip=()):
    """Publishes a bag's messages (from `bag_writers`) 0.3 s apart, but those on topics in
    `skip`; returns the grasp counts of the GraspPlans `plans` takes within 30 s (the first 3)."""
    plans.take(N=100)
    for topic, msg in messages:
        if topic not in skip:
            writers[topic].write(msg)
            time.sleep(0.3)
    deadline, planned = time.time() + 30.0, []
    while time.time() < deadline and len(planned) < 3:
        planned += [len(p.grasps) for p in plans.take(N=10)]
        time.sleep(0.05)
    return planned
