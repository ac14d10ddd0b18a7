"""What both ROS 1 nodes share: their parameters, a pose message, and starting a node (rospy)."""

from __future__ import annotations

import math
import sys
from typing import Callable

import rospy
from geometry_msgs.msg import PoseStamped

from guardrl.frames import yaw_quaternion
from guardrl.node_params import Param, read_params

__all__ = ["pose_msg", "private_params", "run_node"]


def private_params(table: dict[str, Param]):
    """A node's private parameters (``~name``), read and checked against its table; an unknown one is refused."""
    prefix = rospy.get_name() + "/"
    given = [k[len(prefix):] for k in rospy.get_param_names() if k.startswith(prefix)]
    return read_params(table, lambda name: rospy.get_param("~" + name, None), "ros1",
                       [k for k in given if k not in table])


def pose_msg(x: float, y: float, yaw: float, stamp, frame_id: str) -> PoseStamped:
    """A planar pose as a ``PoseStamped`` (a NaN yaw gives a NaN quaternion)."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_quaternion(float(yaw)) if math.isfinite(yaw) else (float("nan"),) * 4
    return msg


def run_node(name: str, make: Callable[[], object], argv: list[str] | None = None) -> int:
    """``rospy.init_node``, build the node (a bad parameter logs fatal and exits 2), spin until shutdown."""
    rospy.init_node(name, argv=argv if argv is not None else sys.argv)
    try:
        make()
    except (KeyError, ValueError) as err:
        rospy.logfatal("%s: %s", name, err)
        return 2
    rospy.spin()
    return 0
