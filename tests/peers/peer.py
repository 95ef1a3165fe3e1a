"""What the Cyclone DDS peers share: the QoS profiles the node's endpoints match, and a bag's
/tf_static and clouds as DataWriters with the messages to write on them."""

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
