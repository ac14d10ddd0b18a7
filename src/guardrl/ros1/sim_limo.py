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

from guardrl.node_params import CMD_TOPIC, SIM_LIMO, sim_plant
from guardrl.ros1.common import pose_msg, private_params, run_node

__all__ = ["SimLimo", "main"]


class SimLimo:
    """The plant stepped by a ROS timer; commands from ``cmd_vel``."""

    def __init__(self) -> None:
        p = private_params(SIM_LIMO)
        self.plant = sim_plant(p)
        self.frame_id, self.nan_after = p.frame_id, p.nan_after
        self.lock = threading.Lock()
        self.command = (0.0, 0.0)
        self.odometry = p.pose_type == "Odometry"
        self.pub = rospy.Publisher(p.pose_topic, Odometry if self.odometry else PoseStamped, queue_size=1)
        rospy.Subscriber(CMD_TOPIC, Twist, self.on_cmd, queue_size=1)
        self.t0 = rospy.Time.now().to_sec()
        rospy.Timer(rospy.Duration(1.0 / p.rate), self.on_tick)
        rospy.loginfo("simulated Limo at %s, %g Hz, latency %d periods", p.start, p.rate, self.plant.params.latency_steps)

    def on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.command = (msg.linear.x, msg.angular.z)

    def on_tick(self, _event) -> None:
        with self.lock:
            v, omega = self.command
        self.seen = self.plant.step([v], [omega])[0]
        now = rospy.Time.now()
        x, y, theta = (float(c) for c in self.seen)
        if 0 <= self.nan_after <= now.to_sec() - self.t0:
            x = float("nan")
        msg = pose_msg(x, y, theta, now, self.frame_id)
        if self.odometry:
            odom = Odometry(header=msg.header, child_frame_id="base_link")
            odom.pose.pose = msg.pose
            msg = odom
        self.pub.publish(msg)


def main(argv: list[str] | None = None) -> int:
    return run_node("sim_limo", SimLimo, argv)


if __name__ == "__main__":
    sys.exit(main())
