"""The policy node on ROS 2 (rclpy): drives a Limo (``cmd_vel``) with a trained policy from its pose.

The same node as :mod:`guardrl.ros1.policy_node`, on ROS 2: the same parameters
(:data:`guardrl.node_params.POLICY_NODE`, given as ``--ros-args -p name:=value`` or
``--params-file limo.yaml``; ``ros2 param describe`` shows each one's doc), the same
:class:`guardrl.onboard.Controller` and stop reasons, the same recording topics. Its pose comes
from ``pose_topic`` (default ``/vrpn_mocap/limo/pose``, ``PoseStamped``; or ``Odometry``) with
best-effort QoS (:mod:`guardrl.ros2.common` says why); it publishes ``cmd_vel``
(``geometry_msgs/Twist``, in its namespace) at the policy's control period from a timer, and
``guardrl/stop`` (``std_msgs/String``, transient local: ``"<reason>: <detail>"``). On a stop it
sends zero twists for ``zero_ticks`` periods and exits 0; on SIGINT or SIGTERM it sends a zero
twist first. With ``bag`` it records the run to a ROS 2 bag folder (MCAP).

Usage: ``python -m guardrl.ros2.policy_node --ros-args -p policy:=/abs/seed0.npz [-p cbf:=false ...]``.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import String

from guardrl.frames import quaternion_yaw, to_arena
from guardrl.node_params import CMD_TOPIC, MSGTYPES, POLICY_NODE, STOP_TOPIC, TOPICS, onboard
from guardrl.onboard import Command
from guardrl.ros2.common import CMD_QOS, POSE_QOS, STOP_QOS, Bag, declare_params, pose_msg, run_node, seconds

__all__ = ["PolicyNode", "main"]


class PolicyNode(Node):
    """The adapter: ROS 2 messages to :class:`~guardrl.onboard.Controller` calls and back."""

    def __init__(self) -> None:
        super().__init__("guardrl_policy")
        self.params = p = declare_params(self, POLICY_NODE)
        board = onboard(p)
        self.actor, self.ctl, self.origin = board.actor, board.controller, p.origin
        self.dry_run, self.zero_ticks, self.start_at = p.dry_run, p.zero_ticks, p.start_at
        self.latest: tuple[np.ndarray, float] | None = None
        self.reported = False
        self.ticks_after_stop = 0
        self.finished = False  # run_node's loop ends once set
        self.bag = Bag(p.bag, {TOPICS[k]: MSGTYPES[k] for k in TOPICS}) if p.bag else None
        self._record("meta", String(data=json.dumps(board.meta, sort_keys=True)))

        self.cmd_pub = self.create_publisher(Twist, CMD_TOPIC, CMD_QOS)
        self.stop_pub = self.create_publisher(String, STOP_TOPIC, STOP_QOS)
        self.create_subscription(Odometry if p.pose_type == "Odometry" else PoseStamped, p.pose_topic,
                                 self.on_pose, POSE_QOS)
        self.create_timer(board.period, self.on_tick)
        self.create_timer(board.period / 5, self.on_watchdog)
        self.get_logger().info(f"guardrl policy node: {p.policy}, {board.meta['mode']}, goal {p.goal}, obstacle "
                               f"{p.obstacle}, {1.0 / board.period:g} Hz, pose {p.pose_topic} ({p.pose_type})"
                               + (" (dry run)" if p.dry_run else ""))

    def now(self) -> float:
        """The node's clock (ROS time), seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    # -- callbacks (one thread: the executor's) ------------------------------------------------
    def on_pose(self, msg) -> None:
        p = msg.pose.pose if isinstance(msg, Odometry) else msg.pose  # Odometry nests a covariance
        t = seconds(msg.header.stamp)
        q = p.orientation
        pose = np.array(to_arena(p.position.x, p.position.y, quaternion_yaw(q.x, q.y, q.z, q.w), self.origin))
        self.latest = (pose, t)
        if np.all(np.isfinite(pose)):
            self.ctl.pose_received(t)
        self._record("mocap", pose_msg(*pose, t, "arena"))

    def on_tick(self) -> None:
        if self.finished or self.now() < self.start_at:
            return
        pose, t = self.latest if self.latest is not None else (None, None)
        cmd = self.ctl.command(pose, t, self.now())
        if pose is not None:
            self._record("pose", pose_msg(*pose, t, "arena"))
        self.send(cmd)

    def on_watchdog(self) -> None:
        if self.finished or self.now() < self.start_at:
            return
        cmd = self.ctl.watchdog(self.now())
        if cmd is not None and not self.reported:
            self.send(cmd)

    def on_shutdown(self) -> None:
        """SIGINT or SIGTERM: a zero twist (the stop ``shutdown`` unless one was latched), then end."""
        self.send(self.ctl.shutdown(), closing=True)
        self.finished = True

    def close(self) -> None:
        """Let the last twist and stop reach their subscribers; close the recording."""
        for pub in (self.cmd_pub, self.stop_pub):
            pub.wait_for_all_acked(Duration(seconds=0.5))
        if self.bag is not None:
            self.bag.close()
            self.bag = None

    # -- output -----------------------------------------------------------------------------
    def send(self, cmd: Command, closing: bool = False) -> None:
        twist = Twist()
        twist.linear.x, twist.angular.z = float(cmd.v), float(cmd.omega)
        if not self.dry_run:
            self.cmd_pub.publish(twist)
        self._record("cmd_vel", twist)
        self.get_logger().debug(f"twist v={cmd.v:.3f} omega={cmd.omega:.3f}{' (cbf)' if cmd.cbf_active else ''}")
        if cmd.stop is None:
            return
        if not self.reported:
            self.reported = True
            text = String(data=f"{cmd.stop}: {cmd.detail}")
            self.stop_pub.publish(text)
            self._record("stop", text)
            self.get_logger().warning(f"guardrl stop: {text.data}")
        self.ticks_after_stop += 1
        if not closing and self.ticks_after_stop >= self.zero_ticks:
            self.finished = True

    def _record(self, kind: str, msg) -> None:
        if self.bag is not None:
            self.bag.write(TOPICS[kind], msg, self.get_clock().now().nanoseconds)


def main(argv: list[str] | None = None) -> int:
    return run_node(PolicyNode, argv)


if __name__ == "__main__":
    sys.exit(main())
