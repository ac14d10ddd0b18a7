"""Poses between frames: motion capture's (or odometry's) frame and the arena's.

No ROS here: the ROS nodes and the recordings' reader both convert with these.
"""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["quaternion_yaw", "to_arena", "yaw_quaternion"]


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """The yaw (rad, about z) of a unit quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def to_arena(x: float, y: float, yaw: float, origin: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[float, float, float]:
    """A pose in the arena's frame, given the arena's origin ``(x0, y0, yaw0)`` in the pose's frame."""
    x0, y0, yaw0 = (float(v) for v in origin)
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = x - x0, y - y0
    theta = (yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi
    return c * dx + s * dy, -s * dx + c * dy, theta
