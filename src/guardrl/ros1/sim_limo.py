"""A simulated Limo: the project's skid-steer plant behind the robot's topics.

Subscribes ``cmd_vel`` (``geometry_msgs/Twist``) as the Limo's driver does, and publishes the
pose as motion capture would (``geometry_msgs/PoseStamped`` on ``~pose_topic``, frame
``~frame_id``), at ``~rate`` Hz (default 100), with the plant's wheel saturation, motor lag,
slip, latency and pose noise (:class:`guardrl.robots.skid_steer.SkidSteerPlant`, its defaults:
the same robot as ``sim2real``'s real runs). The plant is stepped once per published pose, so
its control period is ``1 / rate`` and its latency ``~latency`` seconds (default the plant's
one control period of 0.1 s) rounds to whole publish periods.

Private parameters: the table :data:`guardrl.node_params.SIM_LIMO` (shared with the ROS 2
simulated Limo): ``~start`` ([x, y, theta], required), ``~rate``, ``~latency``, ``~seed``
(noise), ``~noise_xy``, ``~noise_theta``, ``~pose_topic`` (default ``/vrpn_client_node/limo/pose``),
``~pose_type`` (``PoseStamped``, or ``Odometry`` as the Limo's ``/odom``), ``~frame_id``,
``~nan_after`` (s: from then on publish NaN poses, a motion-capture fault for the tests).
"""

from __future__ import annotations

import sys
import threading

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry

from guardrl.node_params import CMD_TOPIC, SIM_LIMO, SimLimoCore, odometry_of
from guardrl.ros1.common import pose_msg, private_params, run_node

__all__ = ["SimLimo", "main"]


class SimLimo:
    """The plant (:class:`guardrl.node_params.SimLimoCore`) stepped by a ROS timer; commands from ``cmd_vel``."""

    def __init__(self) -> None:
        p = private_params(SIM_LIMO)
        self.core = SimLimoCore(p, rospy.Time.now().to_sec())
        self.frame_id, self.odometry = p.frame_id, p.pose_type == "Odometry"
        self.lock = threading.Lock()
        self.pub = rospy.Publisher(p.pose_topic, Odometry if self.odometry else PoseStamped, queue_size=1)
        rospy.Subscriber(CMD_TOPIC, Twist, self.on_cmd, queue_size=1)
        rospy.Timer(rospy.Duration(1.0 / p.rate), self.on_tick)
        rospy.loginfo("simulated Limo at %s, %g Hz, latency %d periods", p.start, p.rate,
                      self.core.plant.params.latency_steps)

    def on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.core.command = (msg.linear.x, msg.angular.z)

    def on_tick(self, _event) -> None:
        now = rospy.Time.now()
        with self.lock:
            pose = self.core.tick(now.to_sec())
        msg = pose_msg(*pose, now, self.frame_id)
        self.pub.publish(odometry_of(msg, Odometry) if self.odometry else msg)


def main(argv: list[str] | None = None) -> int:
    return run_node("sim_limo", SimLimo, argv)


if __name__ == "__main__":
    sys.exit(main())
