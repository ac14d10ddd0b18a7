"""What both ROS 2 nodes share: parameters from a table, QoS, a pose message, a bag, the spin loop (rclpy).

QoS, each chosen for what is on the other end:

- :data:`POSE_QOS` (the pose subscription): best effort, keep last 1, volatile. ``vrpn_mocap``
  publishes with ``SensorDataQoS`` (best effort) by default (``sensor_data_qos: true``), and a
  reliable subscription does not match a best-effort publisher; a best-effort one matches both
  it and the Limo driver's reliable ``/odom``. Depth 1: only the latest pose matters.
- :data:`CMD_QOS` (``cmd_vel``): reliable, keep last 1, as ``limo_base``'s default-QoS
  subscription expects; a twist is never queued behind a newer one.
- :data:`STOP_QOS` (``guardrl/stop``): reliable, transient local, depth 1, ROS 2's latched
  topic: a subscriber that joins after the stop still reads it while the node runs.
"""

from __future__ import annotations

import logging
import math
import signal
import sys
from typing import Any, Callable

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from guardrl.frames import yaw_quaternion
from guardrl.node_params import POSE_TOPIC, Param, read_params

__all__ = ["BAG_STORAGE", "CMD_QOS", "POSE_QOS", "STOP_QOS", "Bag", "declare_params", "pose_msg", "run_node",
           "seconds", "stamp"]

POSE_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=1,
                      durability=DurabilityPolicy.VOLATILE)
CMD_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1)
STOP_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The recordings' storage: MCAP, rosbag2's default since Iron (Jazzy's own), with the message
#: definitions inside the file; metadata version 9 (Jazzy's). ``guardrl.recordings`` reads it with rosbags.
BAG_STORAGE = "mcap"


def stamp(t: float) -> Time:
    """A ``builtin_interfaces/Time`` of ``t`` seconds."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(t: Time) -> float:
    """Seconds of a ``builtin_interfaces/Time``."""
    return t.sec + 1e-9 * t.nanosec


def pose_msg(x: float, y: float, yaw: float, t: float, frame_id: str) -> PoseStamped:
    """A planar pose stamped ``t`` seconds as a ``PoseStamped`` (a NaN yaw gives a NaN quaternion)."""
    msg = PoseStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_quaternion(float(yaw)) if math.isfinite(yaw) else (float("nan"),) * 4
    return msg


def declare_params(node: Node, table: dict[str, Param]):
    """Declare a node's parameters (their doc as the descriptor), then read and check them.

    Declared with dynamic typing, so ``-p max_speed:=1`` (an integer) is taken as a speed;
    :func:`guardrl.node_params.read_params` checks each value's type and range by name. A
    parameter given on the command line or in a params file that the table lacks is refused.
    """
    given = set(getattr(node, "_parameter_overrides", {}))  # rclpy keeps the overrides it was given here
    for name, p in table.items():
        default = POSE_TOPIC["ros2"] if name == "pose_topic" else (None if p.required else p.default)
        node.declare_parameter(name, default, ParameterDescriptor(description=p.doc, dynamic_typing=True))
    own = {"use_sim_time", "start_type_description_service"}  # rclpy's own, declared on every node
    return read_params(table, lambda name: node.get_parameter(name).value, "ros2", sorted(given - set(table) - own))


class Bag:
    """A ROS 2 bag folder (:data:`BAG_STORAGE`) written through rosbags, rclpy's messages in CDR."""

    def __init__(self, path: str, msgtypes: dict[str, str]) -> None:
        from rclpy.serialization import serialize_message
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self._serialize = serialize_message
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        store = get_typestore(Stores.ROS2_JAZZY)
        self.conns = {topic: self.writer.add_connection(topic, msgtype, typestore=store)
                      for topic, msgtype in msgtypes.items()}

    def write(self, topic: str, msg: Any, t_ns: int) -> None:
        self.writer.write(self.conns[topic], t_ns, self._serialize(msg))

    def close(self) -> None:
        self.writer.close()


def run_node(make: Callable[[], Node], argv: list[str] | None = None) -> int:
    """Start rclpy, build the node (a bad parameter logs fatal and exits 2), spin until it is finished.

    rclpy's own signal handlers are off: SIGINT and SIGTERM only mark the request, and the loop
    then calls the node's ``on_shutdown`` (the policy node's zero twist) before it ends, so
    neither signal can cut a callback short. The node may set ``finished`` to end the loop.
    """
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    asked: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: asked.append(signum))
    node = None
    try:
        try:
            node = make()
        except (KeyError, ValueError) as err:
            logging.getLogger("guardrl.ros2").critical("%s", err)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not asked and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=0.02)
        if asked and hasattr(node, "on_shutdown"):
            node.on_shutdown()
        return 0
    finally:
        if node is not None:
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
