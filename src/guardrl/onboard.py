"""What runs on the robot: the policy from NumPy arrays, and a controller core with no ROS in it.

The robot's computer needs NumPy and gymnasium (for :func:`guardrl.env.observe`), not torch or
stable-baselines3: :func:`guardrl.export.export_numpy_policy` writes the SB3 actor's weights to
an ``.npz`` file with the env and CBF parameters it was trained with, and :class:`NumpyActor`
runs it. :class:`Controller` turns a pose (and its time stamp) into a twist at the env's
control period, exactly as the env and :mod:`guardrl.rollout` do: the observation is
``env.observe``, the action the actor's deterministic one, and with ``use_cbf`` the CBF filter
(``cbf_filter``'s :func:`guardrl.methods.guard`) runs on board, the paper's "w/ CBF" deployment. It stops, latched,
with a zero twist and a reason (:data:`STOP_REASONS`) on a stale or missing pose, a non-finite
value, leaving the arena, reaching the goal, a speed above the robot's limits, the time limit,
or shutdown. A ROS node (:mod:`guardrl.ros1.policy_node`, :mod:`guardrl.ros2.policy_node`) is a thin
adapter around it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guardrl.cbf import CBFParams
from guardrl.dynamics import wrap_angle
from guardrl.config import EnvConfig, upgrade_sections
from guardrl.env import observe
from guardrl.methods import guard, spec
from guardrl.robots.skid_steer import SkidSteerParams

__all__ = ["NUMPY_POLICY_FORMAT", "STOP_REASONS", "Command", "Controller", "Limits", "NumpyActor", "policy_meta"]

log = logging.getLogger(__name__)

#: The ``format`` field of an exported NumPy policy's metadata.
NUMPY_POLICY_FORMAT = "guardrl-numpy-actor-1"

#: Why the controller stopped the robot (its zero twist carries one of these).
STOP_REASONS = {
    "stale_pose": "the pose is older than two control periods, or none has arrived, or it is stamped in the future",
    "non_finite": "a NaN or infinite value in the pose or the command",
    "left_arena": "the robot left the arena",
    "goal_reached": "the robot reached the goal",
    "overspeed": "a measured or commanded speed above the robot's limits",
    "time_limit": "the episode's time (env.max_steps control periods) ran out",
    "shutdown": "the node was asked to stop (SIGINT or SIGTERM)",
}

_ACTIVATIONS = {"relu": lambda x: np.maximum(x, 0.0), "tanh": np.tanh}

#: The policy's input size: the env's observation (:func:`guardrl.env.observe`).
OBS_SIZE = int(observe(np.zeros((1, 3)), np.zeros((1, 2)), np.ones((1, 2))).shape[-1])


class NumpyActor:
    """SB3's SAC actor at its deterministic output, from arrays: ``predict(obs (n, 4)) -> (n, 1)``.

    Float32 throughout, as the torch actor computes; equal to ``SACPolicy.predict(obs,
    deterministic=True)`` to float32 rounding (``tests/test_onboard.py``).
    """

    def __init__(self, weights: list[NDArray], biases: list[NDArray], low: NDArray, high: NDArray,
                 activation: str = "relu", meta: dict[str, Any] | None = None) -> None:
        if activation not in _ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; expected one of {sorted(_ACTIVATIONS)}")
        if len(weights) != len(biases) or not weights:
            raise ValueError("a policy needs one bias per weight matrix, and at least one layer")
        self.weights = [np.asarray(w, dtype=np.float32) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float32) for b in biases]
        self.low, self.high = np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32)
        self.activation = activation
        self.meta = dict(meta or {})
        width = OBS_SIZE  # each layer must take the previous one's outputs, the first the observation
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise ValueError(f"layer {i}: weights {w.shape} and bias {b.shape} do not take a {width}-wide input "
                                 f"(the observation has {OBS_SIZE})")
            width = w.shape[0]
        if self.low.shape != (width,) or self.high.shape != (width,) or not np.all(self.low < self.high):
            raise ValueError(f"the last layer gives {width} outputs; the action bounds are {self.low.tolist()} to "
                             f"{self.high.tolist()} (one per output, low < high)")
        if not all(np.all(np.isfinite(a)) for a in (*self.weights, *self.biases, self.low, self.high)):
            raise ValueError("a weight, bias or bound is not finite")

    def predict(self, obs: ArrayLike) -> NDArray:
        """The deterministic action for a batch of observations, rescaled to the action bounds."""
        h = np.asarray(obs, dtype=np.float32)
        act = _ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            h = act(h @ w.T + b)
        squashed = np.tanh(h @ self.weights[-1].T + self.biases[-1])
        return self.low + np.float32(0.5) * (squashed + np.float32(1.0)) * (self.high - self.low)

    __call__ = predict

    def save(self, path: str | Path) -> Path:
        """Write the arrays and the metadata (JSON) to one ``.npz`` file, atomically."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"w{i}": w for i, w in enumerate(self.weights)} | {f"b{i}": b for i, b in enumerate(self.biases)}
        meta = {"format": NUMPY_POLICY_FORMAT, "activation": self.activation, "layers": len(self.weights)} | self.meta
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, low=self.low, high=self.high, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "NumpyActor":
        """Read a file written by :meth:`save` (no pickle: ``allow_pickle=False``)."""
        import zipfile

        try:
            with np.load(str(path), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                if not isinstance(meta, dict):
                    raise ValueError(f"its meta is a {type(meta).__name__}, not a mapping")
                if meta.get("format") != NUMPY_POLICY_FORMAT:
                    raise ValueError(f"format {meta.get('format')!r}, expected {NUMPY_POLICY_FORMAT!r}")
                n = int(meta["layers"])
                layers = sorted(int(k[1:]) for k in data.files if k[:1] == "w" and k[1:].isdigit())
                if layers != list(range(n)):
                    raise ValueError(f"meta says {n} layers, the file holds weights {['w%d' % i for i in layers]}")
                return cls([data[f"w{i}"] for i in range(n)], [data[f"b{i}"] for i in range(n)],
                           data["low"], data["high"], meta["activation"], meta)
        except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as err:
            raise ValueError(f"{path} is not a guardrl NumPy policy ({type(err).__name__}: {err})") from None

    @property
    def env(self) -> EnvConfig:
        """The env parameters the policy was trained with (from its metadata)."""
        return EnvConfig(**upgrade_sections(self.meta)["env"])

    @property
    def cbf(self) -> CBFParams:
        """The CBF parameters the policy was trained with (from its metadata)."""
        return CBFParams(**upgrade_sections(self.meta)["cbf"])


def policy_meta(env: EnvConfig, cbf: CBFParams, **extra: Any) -> dict[str, Any]:
    """The metadata an exported policy carries: the env and CBF it was trained with, and ``extra``."""
    return {"env": asdict(env), "cbf": asdict(cbf)} | extra


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file (a policy's identity in the recordings)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class Limits:
    """The robot's speed limits, above which the controller stops (measured or commanded).

    Made from a robot's parameters by :meth:`of_robot`; the default, :meth:`limo`, is the Limo's.
    """

    max_speed: float
    """Largest linear speed (m/s): the wheels' surface speed limit (the Limo's ``max_linear_speed``)."""
    max_turn_rate: float
    """Largest yaw rate (rad/s): both wheel pairs at full opposite speed over the nominal track."""
    max_wheel_speed: float
    """Largest commanded wheel surface speed (m/s) for the nominal track below."""
    track: float
    """Nominal track (m) that maps a twist to wheel speeds, as the Limo's driver does."""

    @classmethod
    def of_robot(cls, robot: SkidSteerParams) -> "Limits":
        """The limits of a robot's :class:`~guardrl.robots.skid_steer.SkidSteerParams`."""
        return cls(robot.max_wheel_speed, 2 * robot.max_wheel_speed / robot.track, robot.max_wheel_speed, robot.track)

    @classmethod
    def limo(cls) -> "Limits":
        """The Limo's (``SkidSteerParams()``: its published track and speed)."""
        return cls.of_robot(SkidSteerParams())


#: What a pose may move beyond the robot's limits between two poses without a stop (m, rad):
#: motion capture's jitter (a few mm, well under a degree) over a repeated or near-repeated stamp.
POSE_NOISE = (0.01, 0.05)


@dataclass(frozen=True)
class Command:
    """One control tick's output: the twist to send, and the stop reason once stopped."""

    v: float
    omega: float
    stop: str | None = None
    """A key of :data:`STOP_REASONS`, or None while running."""
    detail: str = ""
    """What triggered the stop, in words."""
    cbf_active: bool = False
    """Whether the CBF filter changed the action (inside its zone, ``use_cbf`` only)."""


class Controller:
    """Pose in, twist out, at the env's control period; stops latched with a reason.

    ``command(pose, stamp, now)`` is called once per control period with the latest pose (``x, y,
    theta`` in the arena frame) and its time stamp; ``watchdog(now)`` may be called more often
    to stop on a stale pose between ticks; ``shutdown()`` stops for good. Times are seconds on
    one clock (the node's ROS time).
    """

    def __init__(self, actor: NumpyActor, goal: ArrayLike, obstacle: ArrayLike, use_cbf: bool,
                 env: EnvConfig | None = None, cbf: CBFParams | None = None, limits: Limits | None = None,
                 time_limit: float | None = None, first_pose_timeout: float = 5.0) -> None:
        self.actor = actor
        self.env = env if env is not None else actor.env
        self.cbf = cbf if cbf is not None else actor.cbf
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        self.obstacle = np.asarray(obstacle, dtype=np.float64).reshape(2)
        if not (np.all(np.isfinite(self.goal)) and np.all(np.isfinite(self.obstacle))):
            raise ValueError(f"goal and obstacle must be finite, got goal={self.goal}, obstacle={self.obstacle}")
        self.use_cbf = bool(use_cbf)
        self.limits = limits if limits is not None else Limits.limo()
        self.period = self.env.dt
        self.time_limit = self.env.max_steps * self.env.dt if time_limit is None else float(time_limit)
        self.first_pose_timeout = float(first_pose_timeout)
        self.stopped: Command | None = None
        self.started: float | None = None
        self._last: tuple[NDArray, float, float] | None = None
        self._last_stamp: float | None = None
        self._created: float | None = None

    # -- stops ------------------------------------------------------------------------------
    def _stop(self, reason: str, detail: str) -> Command:
        if self.stopped is None:
            self.stopped = Command(0.0, 0.0, reason, detail)
            log.warning("stop: %s (%s)", reason, detail)
        return self.stopped

    def shutdown(self) -> Command:
        """Stop for good (SIGINT/SIGTERM); a stop already latched keeps its reason."""
        return self._stop("shutdown", "the node was asked to stop")

    def pose_received(self, stamp: float) -> None:
        """Note a pose's arrival time stamp (for the watchdog)."""
        self._last_stamp = float(stamp)

    def watchdog(self, now: float) -> Command | None:
        """Stop on a stale or missing pose; None while all is well."""
        if self.stopped is not None:
            return self.stopped
        if self._created is None:
            self._created = now
        if self._last_stamp is None:
            if now - self._created > self.first_pose_timeout:
                return self._stop("stale_pose", f"no pose received in {self.first_pose_timeout:g} s")
            return None
        age = now - self._last_stamp
        if age > 2 * self.period:
            return self._stop("stale_pose", f"the last pose is {age:.3f} s old (limit {2 * self.period:g} s)")
        if age < -self.period:
            return self._stop("stale_pose", f"the pose is stamped {-age:.3f} s in the future (clocks not synchronised?)")
        return None

    # -- the control tick -----------------------------------------------------------------
    def command(self, pose: ArrayLike | None, stamp: float | None, now: float) -> Command:
        """The twist for this control period."""
        if self.stopped is not None:
            return self.stopped
        if pose is None or stamp is None:
            return self.watchdog(now) or Command(0.0, 0.0)
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(pose)) and math.isfinite(stamp)):
            return self._stop("non_finite", f"pose {pose.tolist()} stamped {stamp}")
        previous = None if self._last is None else self._last[1]
        self.pose_received(stamp)
        stale = self.watchdog(now)
        if stale is not None:
            return stale
        if self.started is None:
            self.started = now
        if now - self.started > self.time_limit:
            return self._stop("time_limit", f"{now - self.started:.1f} s > {self.time_limit:g} s")
        speed = self._measured_speed(pose, stamp, now)
        if speed is not None:
            return speed
        if previous is not None and stamp < previous:  # a recording of it would be refused whole
            return self._stop("stale_pose", f"the pose stamp went back {previous - stamp:.3f} s (from "
                                            f"{previous:.3f} to {stamp:.3f} s): a broken clock or a replayed pose")
        if np.any(np.abs(pose[:2]) > self.env.arena_half_size):
            return self._stop("left_arena", f"at ({pose[0]:.3f}, {pose[1]:.3f}), arena half size {self.env.arena_half_size:g} m")
        if np.linalg.norm(pose[:2] - self.goal) <= self.env.goal_distance:
            return self._stop("goal_reached", f"at ({pose[0]:.3f}, {pose[1]:.3f})")
        omega_rl = float(np.clip(self.actor.predict(observe(pose[None], self.goal[None], self.obstacle[None]))[0, 0],
                                 -self.env.omega_max, self.env.omega_max))
        if self.use_cbf:  # the deployment filter: cbf_filter's guard
            g = guard(spec("cbf_filter"), pose[None], self.obstacle[None], np.array([omega_rl]), 1.0, self.cbf, self.env)
            v, omega, active = float(g.v[0]), float(g.omega[0]), bool(g.cbf_active[0])
        else:
            v, omega, active = self.env.v_des, omega_rl, False
        if not (math.isfinite(v) and math.isfinite(omega)):
            return self._stop("non_finite", f"command v={v}, omega={omega}")
        half = abs(omega) * self.limits.track / 2
        if abs(v) + half > self.limits.max_wheel_speed:
            return self._stop("overspeed", f"commanded wheel speed {abs(v) + half:.3f} m/s > {self.limits.max_wheel_speed:g}")
        return Command(v, omega, None, "", active)

    def _measured_speed(self, pose: NDArray, stamp: float, now: float) -> Command | None:
        """Stop on a pose that moved further than the robot can since the last accepted one: over the
        longer of the stamps' and the node clock's time between them (a repeated or short stamp
        does not make a motion-capture jump look slow or hide it), plus :data:`POSE_NOISE`."""
        last, self._last = self._last, (pose, stamp, now)
        if last is None:
            return None
        dt = max(stamp - last[1], now - last[2], 0.0)
        step, turn = float(np.linalg.norm(pose[:2] - last[0][:2])), float(abs(wrap_angle(pose[2] - last[0][2])))
        noise_xy, noise_yaw = POSE_NOISE
        if step > self.limits.max_speed * dt + noise_xy:
            return self._stop("overspeed", f"measured {step:.3f} m in {dt:.3f} s (limit {self.limits.max_speed:g} m/s)")
        if turn > self.limits.max_turn_rate * dt + noise_yaw:
            return self._stop("overspeed", f"measured {turn:.3f} rad in {dt:.3f} s "
                                           f"(limit {self.limits.max_turn_rate:g} rad/s)")
        return None
