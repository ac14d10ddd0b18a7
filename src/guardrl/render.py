"""A dependency-free raster of the scene, for ``render_mode="rgb_array"``."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["draw_scene"]

_COLOURS = {
    "background": (250, 250, 250),
    "outside": (225, 225, 225),
    "zone": (214, 232, 255),
    "collision": (255, 205, 205),
    "obstacle": (200, 40, 40),
    "goal": (40, 160, 60),
    "agent": (60, 90, 200),
    "heading": (20, 20, 20),
    "shifted": (250, 160, 0),
}


def draw_scene(env: Any, size: int = 400, margin: float = 0.25) -> NDArray:
    """Draw arena, CBF zone, collision circle, obstacle, goal and robot; ``(size, size, 3)`` uint8."""
    extent = env.arena_half_size + margin
    centres = (np.arange(size) + 0.5) / size * 2 * extent - extent
    xs, ys = np.meshgrid(centres, centres[::-1])
    img = np.empty((size, size, 3), dtype=np.uint8)
    img[:] = _COLOURS["outside"]
    inside = (np.abs(xs) <= env.arena_half_size) & (np.abs(ys) <= env.arena_half_size)
    img[inside] = _COLOURS["background"]

    def disc(centre: NDArray, radius: float) -> NDArray:
        return (xs - centre[0]) ** 2 + (ys - centre[1]) ** 2 <= radius**2

    pose, obstacle, goal = env.pose, env.obstacle, env.goal
    img[disc(obstacle, env.cbf.zone_radius)] = _COLOURS["zone"]
    img[disc(obstacle, env.collision_distance)] = _COLOURS["collision"]
    img[disc(obstacle, env.obstacle_radius)] = _COLOURS["obstacle"]
    img[disc(goal, env.goal_radius)] = _COLOURS["goal"]
    img[disc(pose[:2], env.agent_radius)] = _COLOURS["agent"]
    heading = np.array([np.cos(pose[2]), np.sin(pose[2])])
    for r in np.linspace(0.0, env.agent_radius, 40):
        img[disc(pose[:2] + r * heading, 0.01)] = _COLOURS["heading"]
    img[disc(pose[:2] + env.cbf.eps * heading, 0.02)] = _COLOURS["shifted"]
    return img
