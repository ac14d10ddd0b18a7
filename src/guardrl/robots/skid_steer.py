"""A four-wheel skid-steer robot (the AgileX Limo in its differential mode) as the "real" plant.

It takes the policy's ``(v, omega)`` command at the control rate (10 Hz) and integrates, at
``1 / internal_dt`` (1 kHz), what lies between that command and the pose a motion-capture
system reports:

1. **Latency**: the command acts ``latency_steps`` control periods late.
2. **Wheel commands**: ``v_l, v_r = v -/+ omega * track / 2`` (the Limo's own mapping, nominal
   track), each clipped to ``+-max_wheel_speed``.
3. **Motor lag**: each side's surface speed follows its command through a first-order lag
   of time constant ``motor_tau`` (exact exponential discretisation per internal step).
4. **Skid-steer slip**, instantaneous-centre-of-rotation model (Mandow et al., 2007): the ICRs
   of the left and right wheel pairs lie at ``y = +-icr_expansion * track / 2`` (beyond the
   half-track when ``icr_expansion > 1``), the body's ICR at ``x = icr_x``, so
   ``v_x = (v_l + v_r) / 2``, ``omega = (v_r - v_l) / (icr_expansion * track)``,
   ``v_y = icr_x * omega``: yaw is ``1 / icr_expansion`` of the commanded, and a turn drifts
   sideways.
5. **Pose noise**: the observed pose is the true one plus Gaussian noise (``pose_noise_xy``,
   ``pose_noise_theta``), drawn from the plant's own seeded generator; the true pose is never
   perturbed.

With ``icr_expansion = 1``, ``icr_x = 0``, ``motor_tau = 0``, ``latency_steps = 0`` and zero noise
it is the unicycle; with ``internal_dt = control_dt`` too, it is the training env's
forward-Euler unicycle step for step.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guardrl.dynamics import wrap_angle

__all__ = ["SkidSteerParams", "SkidSteerPlant", "PARAMETER_SOURCES"]


@dataclass(frozen=True)
class SkidSteerParams:
    """The plant's parameters; :data:`PARAMETER_SOURCES` says where each value comes from."""

    track: float = 0.176
    """Left-right wheel distance (m)."""
    wheelbase: float = 0.2
    """Front-rear wheel distance (m); enters only through the ICR model's icr_expansion."""
    max_wheel_speed: float = 1.5
    """Largest wheel surface speed (m/s)."""
    motor_tau: float = 0.05
    """First-order time constant (s) of a wheel's speed response."""
    icr_expansion: float = 1.5
    """ICR distance of the wheel pairs, in half-tracks (1: no slip)."""
    icr_x: float = 0.0
    """Longitudinal position (m) of the body's ICR (0: centred mass)."""
    latency_steps: int = 1
    """Command latency, in control periods."""
    pose_noise_xy: float = 0.0005
    """Std. dev. (m) of the motion-capture position noise."""
    pose_noise_theta: float = 0.005
    """Std. dev. (rad) of the motion-capture heading noise."""
    control_dt: float = 0.1
    """Control period (s): the policy's rate, 10 Hz."""
    internal_dt: float = 0.001
    """Integration step (s): 1 kHz."""

    def __post_init__(self) -> None:
        for name in ("track", "wheelbase", "max_wheel_speed", "control_dt", "internal_dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SkidSteerParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("motor_tau", "pose_noise_xy", "pose_noise_theta"):
            if getattr(self, name) < 0:
                raise ValueError(f"SkidSteerParams.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.icr_expansion < 1:
            raise ValueError(f"SkidSteerParams.icr_expansion must be >= 1, got {self.icr_expansion!r}")
        if int(self.latency_steps) != self.latency_steps or self.latency_steps < 0:
            raise ValueError(f"SkidSteerParams.latency_steps must be an integer >= 0, got {self.latency_steps!r}")
        ratio = self.control_dt / self.internal_dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("SkidSteerParams.control_dt must be a whole multiple of internal_dt")

    @property
    def substeps(self) -> int:
        """Internal steps per control period."""
        return int(round(self.control_dt / self.internal_dt))

    def ideal(self) -> "SkidSteerParams":
        """The same robot with slip, lag, latency and noise switched off."""
        return replace(self, icr_expansion=1.0, icr_x=0.0, motor_tau=0.0, latency_steps=0,
                       pose_noise_xy=0.0, pose_noise_theta=0.0)

    def without(self, effect: str) -> "SkidSteerParams":
        """The same robot with one effect ("slip", "lag", "latency" or "noise") switched off."""
        off = {"slip": {"icr_expansion": 1.0, "icr_x": 0.0}, "lag": {"motor_tau": 0.0},
               "latency": {"latency_steps": 0}, "noise": {"pose_noise_xy": 0.0, "pose_noise_theta": 0.0}}
        if effect not in off:
            raise ValueError(f"unknown effect {effect!r}; expected one of {sorted(off)}")
        return replace(self, **off[effect])


#: value, unit and source of every parameter (docs/robot.md's parameter table lists them).
PARAMETER_SOURCES = {
    "track": ("0.176", "m", "AgileX limo_ros, limo_base/include/limo_base/limo_params.h (`track`)"),
    "wheelbase": ("0.2", "m", "AgileX limo_ros, limo_params.h (`wheelbase`)"),
    "max_wheel_speed": ("1.5", "m/s", "AgileX limo_ros, limo_params.h (`max_linear_speed`)"),
    "motor_tau": ("0.05", "s", "assumption: a small geared DC motor under speed control"),
    "icr_expansion": ("1.5", "-", "assumption, of the order Mandow et al. (2007) measured for a four-wheel skid-steer robot"),
    "icr_x": ("0", "m", "assumption: centred mass (Mandow et al. 2007's x_ICR)"),
    "latency_steps": ("1", "control periods", "SPEC section 5 / issue: one control period"),
    "pose_noise_xy": ("0.0005", "m", "assumption: sub-millimetre OptiTrack position noise"),
    "pose_noise_theta": ("0.005", "rad", "assumption: about 0.3 degrees of OptiTrack heading noise"),
    "control_dt": ("0.1", "s", "the training env's dt (Table I): the policy's 10 Hz"),
    "internal_dt": ("0.001", "s", "1 kHz integration (issue)"),
}


class SkidSteerPlant:
    """The plant, batched over ``n`` robots. Step it with ``step(v, omega)`` at the control rate."""

    def __init__(self, params: SkidSteerParams = SkidSteerParams(), seed: int | None = None) -> None:
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.pose = np.zeros((0, 3))
        self.wheels = np.zeros((0, 2))
        self._queue: list[NDArray] = []

    def reset(self, pose: ArrayLike) -> NDArray:
        """Place the robots at rest at ``pose`` (``(n, 3)``); returns the observed pose."""
        self.pose = np.array(pose, dtype=np.float64).reshape(-1, 3)
        self.wheels = np.zeros((len(self.pose), 2))
        self._queue = [np.zeros((len(self.pose), 2)) for _ in range(self.params.latency_steps)]
        return self.observe()

    def observe(self) -> NDArray:
        """What motion capture reports: the true pose plus noise (the true pose is untouched)."""
        p = self.params
        noise = np.zeros_like(self.pose)
        if p.pose_noise_xy > 0:
            noise[:, :2] = self.rng.normal(0.0, p.pose_noise_xy, (len(self.pose), 2))
        if p.pose_noise_theta > 0:
            noise[:, 2] = self.rng.normal(0.0, p.pose_noise_theta, len(self.pose))
        observed = self.pose + noise
        observed[:, 2] = wrap_angle(observed[:, 2])
        return observed

    def wheel_commands(self, v: ArrayLike, omega: ArrayLike) -> NDArray:
        """``(n, 2)`` left/right wheel surface speeds for a body command, saturated."""
        p = self.params
        v = np.broadcast_to(np.asarray(v, dtype=np.float64), (len(self.pose),))
        omega = np.broadcast_to(np.asarray(omega, dtype=np.float64), (len(self.pose),))
        half = omega * p.track / 2
        return np.clip(np.stack([v - half, v + half], axis=-1), -p.max_wheel_speed, p.max_wheel_speed)

    def step(self, v: ArrayLike, omega: ArrayLike) -> NDArray:
        """Send one command; advance one control period; return the observed pose."""
        p = self.params
        command = np.stack([np.broadcast_to(np.asarray(v, dtype=np.float64), (len(self.pose),)),
                            np.broadcast_to(np.asarray(omega, dtype=np.float64), (len(self.pose),))], axis=-1)
        self._queue.append(command)
        acting = self._queue.pop(0)
        target = self.wheel_commands(acting[:, 0], acting[:, 1])
        keep = np.exp(-p.internal_dt / p.motor_tau) if p.motor_tau > 0 else 0.0
        lateral_span = p.icr_expansion * p.track
        for _ in range(p.substeps):
            self.wheels = target + (self.wheels - target) * keep
            v_l, v_r = self.wheels[:, 0], self.wheels[:, 1]
            v_x = (v_l + v_r) / 2
            yaw = (v_r - v_l) / lateral_span
            v_y = p.icr_x * yaw
            c, s = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
            self.pose = np.stack([
                self.pose[:, 0] + (v_x * c - v_y * s) * p.internal_dt,
                self.pose[:, 1] + (v_x * s + v_y * c) * p.internal_dt,
                wrap_angle(self.pose[:, 2] + yaw * p.internal_dt),
            ], axis=-1)
        return self.observe()
