"""The policy node: drives a Limo (``/cmd_vel``) with a trained policy from its pose, CBF on board or not.

Private parameters (``_name:=value`` on the command line, or ``<param>`` in a launch file): the
table :data:`guardrl.node_params.POLICY_NODE`, shared with the ROS 2 node; ``~policy`` is
required, ``~pose_topic`` defaults to ``/vrpn_client_node/limo/pose`` (``vrpn_client_ros``),
``~rate`` accepts only the policy's training rate, and ``~start_at`` (s, ROS time) arms the
controller then, not before, so several robots started at once begin together. A bad value or
an unknown private parameter logs fatal and exits 2 before anything moves.

Publishes ``cmd_vel`` (``geometry_msgs/Twist``, in the node's namespace) and ``guardrl/stop``
(``std_msgs/String``, latched: ``"<reason>: <detail>"``). On a stop it sends zero twists for
``~zero_ticks`` periods (default 5) and exits; on SIGINT/SIGTERM it sends a zero twist first.
"""

from __future__ import annotations

import json
import sys
import threading

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from guardrl.frames import quaternion_yaw, to_arena
from guardrl.node_params import CMD_TOPIC, POLICY_NODE, STOP_TOPIC, TOPICS, onboard
from guardrl.onboard import Command
from guardrl.ros1.common import pose_msg, private_params, run_node

__all__ = ["PolicyNode", "main"]


class PolicyNode:
    """The adapter: ROS messages to :class:`Controller` calls and back."""

    def __init__(self) -> None:
        p = private_params(POLICY_NODE)
        board = onboard(p)
        self.actor, self.ctl, self.origin = board.actor, board.controller, p.origin
        self.dry_run, self.zero_ticks, self.start_at = p.dry_run, p.zero_ticks, p.start_at
        self.lock = threading.Lock()  # the controller's state
        self.bag_lock = threading.Lock()  # the recording (callbacks run on several threads)
        self.latest: tuple[np.ndarray, float] | None = None
        self.reported = False
        self.ticks_after_stop = 0

        self.bag = None
        if p.bag:
            import rosbag

            self.bag = rosbag.Bag(p.bag, "w")
        self._record(TOPICS["meta"], String(json.dumps(board.meta, sort_keys=True)))

        self.cmd_pub = rospy.Publisher(CMD_TOPIC, Twist, queue_size=1)
        self.stop_pub = rospy.Publisher(STOP_TOPIC, String, queue_size=1, latch=True)
        rospy.Subscriber(p.pose_topic, Odometry if p.pose_type == "Odometry" else PoseStamped, self.on_pose,
                         queue_size=1)
        rospy.on_shutdown(self.on_shutdown)
        rospy.Timer(rospy.Duration(board.period), self.on_tick)
        rospy.Timer(rospy.Duration(board.period / 5), self.on_watchdog)
        rospy.loginfo("guardrl policy node: %s, %s, goal %s, obstacle %s, %g Hz%s", p.policy, board.meta["mode"],
                      p.goal, p.obstacle, 1.0 / board.period, " (dry run)" if p.dry_run else "")

    # -- ROS callbacks ----------------------------------------------------------------------
    def on_pose(self, msg) -> None:
        p = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose  # Odometry nests a covariance
        stamp = msg.header.stamp.to_sec()
        q = p.orientation
        pose = np.array(to_arena(p.position.x, p.position.y, quaternion_yaw(q.x, q.y, q.z, q.w), self.origin))
        with self.lock:
            self.latest = (pose, stamp)
            if np.all(np.isfinite(pose)):
                self.ctl.pose_received(stamp)
        self._record(TOPICS["mocap"], pose_msg(*pose, msg.header.stamp, "arena"))

    def on_tick(self, _event) -> None:
        if rospy.Time.now().to_sec() < self.start_at:
            return
        with self.lock:
            pose, stamp = self.latest if self.latest is not None else (None, None)
            cmd = self.ctl.command(pose, stamp, rospy.Time.now().to_sec())
        if pose is not None:
            self._record(TOPICS["pose"], pose_msg(*pose, rospy.Time.from_sec(stamp), "arena"))
        self.send(cmd)

    def on_watchdog(self, _event) -> None:
        if rospy.Time.now().to_sec() < self.start_at:
            return
        with self.lock:
            cmd = self.ctl.watchdog(rospy.Time.now().to_sec())
        if cmd is not None and not self.reported:
            self.send(cmd)

    def on_shutdown(self) -> None:
        with self.lock:
            cmd = self.ctl.shutdown()
        self.send(cmd, closing=True)
        with self.bag_lock:
            if self.bag is not None:
                self.bag.close()
                self.bag = None

    # -- output -----------------------------------------------------------------------------
    def send(self, cmd: Command, closing: bool = False) -> None:
        twist = Twist()
        twist.linear.x, twist.angular.z = cmd.v, cmd.omega
        if not self.dry_run:
            self.cmd_pub.publish(twist)
        self._record(TOPICS["cmd_vel"], twist)
        rospy.logdebug("twist v=%.3f omega=%.3f%s", cmd.v, cmd.omega, " (cbf)" if cmd.cbf_active else "")
        if cmd.stop is None:
            return
        if not self.reported:
            self.reported = True
            text = f"{cmd.stop}: {cmd.detail}"
            self.stop_pub.publish(String(text))
            self._record(TOPICS["stop"], String(text))
            rospy.logwarn("guardrl stop: %s", text)
        self.ticks_after_stop += 1
        if not closing and self.ticks_after_stop >= self.zero_ticks:
            rospy.signal_shutdown(cmd.stop)

    def _record(self, topic: str, msg) -> None:
        with self.bag_lock:
            if self.bag is not None:
                self.bag.write(topic, msg, rospy.Time.now())


def main(argv: list[str] | None = None) -> int:
    return run_node("guardrl_policy", PolicyNode, argv)


if __name__ == "__main__":
    sys.exit(main())
