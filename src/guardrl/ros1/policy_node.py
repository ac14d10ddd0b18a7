"""The policy node: drives a Limo (``/cmd_vel``) with a trained policy from its pose, CBF on board or not.

Private parameters (``_name:=value`` on the command line, or ``<param>`` in a launch file):

- ``~policy`` (str, required): the exported NumPy policy (``results/.../policies/<method>/seed<k>.npz``).
- ``~goal``, ``~obstacle`` ([x, y], m, arena frame; default the trajectory figure's (0.5, 0.5), (0, 0)).
- ``~cbf`` (bool, default true): filter the policy's action with the CBF on board.
- ``~pose_topic`` (str, default ``/vrpn_client_node/limo/pose``) and ``~pose_type``
  (``PoseStamped``, motion capture's; or ``Odometry``, e.g. the Limo's ``/odom``).
- ``~origin`` ([x0, y0, yaw0], default [0, 0, 0]): the arena's origin and heading in the pose's frame.
- ``~rate`` (Hz, default 1 / env.dt, the policy's training rate; another value is refused).
- ``~time_limit`` (s, default env.max_steps * env.dt); ``~first_pose_timeout`` (s, default 5).
- ``~max_speed`` (m/s), ``~max_turn_rate`` (rad/s): the robot's limits (default the Limo's).
- ``~dry_run`` (bool, default false): log the twists, publish none on ``cmd_vel``.
- ``~bag`` (str, default none): record the run to this ROS 1 bag (``guardrl.recordings`` reads it).
- ``~method``, ``~seed``: labels for the recording (default: the policy file's metadata).
- ``~start_at`` (s, ROS time; default now): arm the controller then, not before (nothing is
  sent until then and the pose checks wait): several robots started at once begin together.

Publishes ``cmd_vel`` (``geometry_msgs/Twist``, in the node's namespace) and ``guardrl/stop``
(``std_msgs/String``, latched: ``"<reason>: <detail>"``). On a stop it sends zero twists for
``~zero_ticks`` periods (default 5) and exits; on SIGINT/SIGTERM it sends a zero twist first.
"""

from __future__ import annotations

import json
import sys
import threading
from dataclasses import replace

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from guardrl.frames import quaternion_yaw, to_arena
from guardrl.onboard import Command, Controller, Limits, NumpyActor, file_sha256
from guardrl.recordings import TOPICS
from guardrl.ros1.common import pose_msg, run_node

__all__ = ["PolicyNode", "main"]


class PolicyNode:
    """The adapter: ROS messages to :class:`Controller` calls and back."""

    def __init__(self) -> None:
        policy = rospy.get_param("~policy")
        self.actor = NumpyActor.load(policy)
        env = self.actor.env
        rate = float(rospy.get_param("~rate", 1.0 / env.dt))
        if abs(rate * env.dt - 1.0) > 1e-6:
            raise ValueError(f"~rate {rate} Hz is not the policy's training rate {1.0 / env.dt:g} Hz (env.dt = {env.dt})")
        limo = Limits.limo()
        self.limits = replace(limo, max_speed=float(rospy.get_param("~max_speed", limo.max_speed)),
                              max_turn_rate=float(rospy.get_param("~max_turn_rate", limo.max_turn_rate)))
        self.goal = [float(v) for v in rospy.get_param("~goal", [0.5, 0.5])]
        self.obstacle = [float(v) for v in rospy.get_param("~obstacle", [0.0, 0.0])]
        self.use_cbf = bool(rospy.get_param("~cbf", True))
        self.origin = [float(v) for v in rospy.get_param("~origin", [0.0, 0.0, 0.0])]
        if len(self.origin) != 3:
            raise ValueError(f"~origin must be [x0, y0, yaw0], got {self.origin!r}")
        time_limit = rospy.get_param("~time_limit", None)
        self.ctl = Controller(self.actor, self.goal, self.obstacle, self.use_cbf, limits=self.limits,
                              time_limit=None if time_limit is None else float(time_limit),
                              first_pose_timeout=float(rospy.get_param("~first_pose_timeout", 5.0)))
        self.dry_run = bool(rospy.get_param("~dry_run", False))
        self.zero_ticks = int(rospy.get_param("~zero_ticks", 5))
        self.start_at = float(rospy.get_param("~start_at", 0.0))
        self.lock = threading.Lock()  # the controller's state
        self.bag_lock = threading.Lock()  # the recording (callbacks run on several threads)
        self.latest: tuple[np.ndarray, float] | None = None
        self.reported = False
        self.ticks_after_stop = 0

        self.bag = None
        bag_path = rospy.get_param("~bag", "")
        if bag_path:
            import rosbag

            self.bag = rosbag.Bag(bag_path, "w")
        pose_topic = rospy.get_param("~pose_topic", "/vrpn_client_node/limo/pose")
        pose_type = rospy.get_param("~pose_type", "PoseStamped")
        types = {"PoseStamped": PoseStamped, "Odometry": Odometry}
        if pose_type not in types:
            raise ValueError(f"~pose_type must be one of {sorted(types)}, got {pose_type!r}")
        meta = {"method": rospy.get_param("~method", self.actor.meta.get("method")),
                "seed": rospy.get_param("~seed", self.actor.meta.get("seed")),
                "mode": "with_cbf" if self.use_cbf else "without_cbf", "goal": self.goal,
                "obstacle": self.obstacle, "origin": self.origin, "pose_topic": pose_topic, "pose_type": pose_type,
                "policy_sha256": file_sha256(policy), "env": self.actor.meta["env"], "cbf": self.actor.meta["cbf"],
                "dry_run": self.dry_run}
        self._record(TOPICS["meta"], String(json.dumps(meta, sort_keys=True)))

        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.stop_pub = rospy.Publisher("guardrl/stop", String, queue_size=1, latch=True)
        rospy.Subscriber(pose_topic, types[pose_type], self.on_pose, queue_size=1)
        rospy.on_shutdown(self.on_shutdown)
        rospy.Timer(rospy.Duration(env.dt), self.on_tick)
        rospy.Timer(rospy.Duration(env.dt / 5), self.on_watchdog)
        rospy.loginfo("guardrl policy node: %s, %s, goal %s, obstacle %s, %g Hz%s", policy, meta["mode"],
                      self.goal, self.obstacle, rate, " (dry run)" if self.dry_run else "")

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
