"""A simulated Limo on ROS 2: the project's skid-steer plant behind the robot's topics.

As :mod:`guardrl.ros1.sim_limo` (its parameters: :data:`guardrl.node_params.SIM_LIMO`):
subscribes ``cmd_vel`` (``geometry_msgs/Twist``) as the Limo's driver does, steps the plant
(:class:`guardrl.robots.skid_steer.SkidSteerPlant`) once per published pose at ``rate`` Hz, and
publishes the pose on ``pose_topic`` as its source would: a ``PoseStamped`` with best-effort
QoS as ``vrpn_mocap`` does by default (``/vrpn_mocap/limo/pose``), or an ``Odometry`` with
reliable QoS as the Limo's ``limo_base`` publishes ``/odom``.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from guardrl.node_params import CMD_TOPIC, SIM_LIMO, SimLimoCore, odometry_of
from guardrl.ros2.common import CMD_QOS, declare_params, pose_msg, run_node

__all__ = ["SimLimo", "main"]

#: ``vrpn_mocap``'s default publisher QoS (``SensorDataQoS``: best effort, keep last 5).
MOCAP_PUB_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
#: ``limo_base``'s ``/odom`` publisher (``rclcpp``'s default: reliable, keep last 10).
ODOM_PUB_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class SimLimo(Node):
    """The plant (:class:`guardrl.node_params.SimLimoCore`) stepped by a timer; commands from ``cmd_vel``."""

    def __init__(self) -> None:
        super().__init__("sim_limo")
        p = declare_params(self, SIM_LIMO)
        self.core = SimLimoCore(p, self.now())
        self.frame_id, self.odometry = p.frame_id, p.pose_type == "Odometry"
        self.pub = self.create_publisher(Odometry if self.odometry else PoseStamped, p.pose_topic,
                                         ODOM_PUB_QOS if self.odometry else MOCAP_PUB_QOS)
        self.create_subscription(Twist, CMD_TOPIC, self.on_cmd, CMD_QOS)
        self.create_timer(1.0 / p.rate, self.on_tick)
        self.get_logger().info(f"simulated Limo at {p.start}, {p.rate:g} Hz, latency "
                               f"{self.core.plant.params.latency_steps} periods, {p.pose_type} on {p.pose_topic}")

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_cmd(self, msg: Twist) -> None:
        self.core.command = (msg.linear.x, msg.angular.z)

    def on_tick(self) -> None:
        now = self.now()
        msg = pose_msg(*self.core.tick(now), now, self.frame_id)
        self.pub.publish(odometry_of(msg, Odometry) if self.odometry else msg)


def main(argv: list[str] | None = None) -> int:
    return run_node(SimLimo, argv)


if __name__ == "__main__":
    sys.exit(main())
