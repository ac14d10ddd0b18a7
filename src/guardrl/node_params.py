"""What the ROS 1 and the ROS 2 adapters share: the nodes' parameters, topics and their reading,
and what a recording holds (:data:`TOPICS`, :data:`MSGTYPES`, :data:`META_KEYS`; read back, with no
ROS, by :mod:`guardrl.recordings`).

No ROS here. Each node's parameters are one table (:data:`POLICY_NODE`, :data:`SIM_LIMO`):
name, type, default and one line of doc. The ROS 1 nodes read them as private parameters
(``_name:=value``), the ROS 2 nodes declare them (``-p name:=value``, ``--params-file``) with
the doc as their descriptor; both turn the raw values into the typed, checked
:class:`PolicyNodeParams` or :class:`SimLimoParams` through :func:`read_params`, so a bad value
is refused with the parameter's name before anything moves, whichever ROS the node runs on.
Only the motion-capture topic's default differs between the two (:data:`POSE_TOPIC`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields
from typing import Any, Callable, Literal

__all__ = ["CMD_TOPIC", "META_KEYS", "MSGTYPES", "POLICY_NODE", "POSE_TOPIC", "POSE_TYPES", "SIM_LIMO", "STOP_TOPIC", "TOPICS",
           "Onboard", "Param",
           "PolicyNodeParams", "SimLimoCore", "SimLimoParams", "odometry_of", "onboard", "read_params",
           "sim_plant"]

#: The motion-capture pose topic each ROS's client publishes by default: ``vrpn_client_ros``
#: (ROS 1) and ``vrpn_mocap`` (ROS 2), for a rigid body named ``limo``.
POSE_TOPIC = {"ros1": "/vrpn_client_node/limo/pose", "ros2": "/vrpn_mocap/limo/pose"}
#: The pose messages a node takes: motion capture's, or odometry's (the Limo's ``/odom``).
POSE_TYPES = ("PoseStamped", "Odometry")
#: The twist topic (relative: in the node's namespace), as the Limo's driver ``limo_base`` subscribes.
CMD_TOPIC = "cmd_vel"
#: The stop topic (relative; latched in ROS 1, transient-local in ROS 2): ``"<reason>: <detail>"``.
STOP_TOPIC = "guardrl/stop"

#: The topics a recording holds, and their message types.
TOPICS = {"meta": "/guardrl/meta", "pose": "/guardrl/pose", "mocap": "/guardrl/mocap", "cmd_vel": "/guardrl/cmd_vel",
          "stop": "/guardrl/stop"}
#: Their message types: "pose" is the pose each control tick used, "mocap" every pose received
#: (both in the arena frame), "cmd_vel" each twist sent, "stop" ``"<reason>: <detail>"`` once.
MSGTYPES = {"meta": "std_msgs/msg/String", "pose": "geometry_msgs/msg/PoseStamped",
            "mocap": "geometry_msgs/msg/PoseStamped", "cmd_vel": "geometry_msgs/msg/Twist",
            "stop": "std_msgs/msg/String"}
#: The keys a recording's metadata must hold (the policy node writes them).
META_KEYS = ("method", "mode", "goal", "obstacle")

ROS = Literal["ros1", "ros2"]
_REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """One node parameter."""

    name: str
    kind: str
    """``"str"``, ``"float"``, ``"int"``, ``"bool"`` or ``"floats<n>"`` (a list of ``n`` numbers)."""
    default: Any
    """Its value when not given (None: taken from the policy, or none); ``_REQUIRED``: must be given."""
    doc: str

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED


def _table(*rows: tuple[str, str, Any, str]) -> dict[str, Param]:
    return {name: Param(name, kind, default, doc) for name, kind, default, doc in rows}


#: The policy node's parameters.
POLICY_NODE = _table(
    ("policy", "str", _REQUIRED, "the exported NumPy policy (results/<scale>/base/policies/<method>/seed<k>.npz)"),
    ("goal", "floats2", [0.5, 0.5], "goal [x, y] (m, arena frame)"),
    ("obstacle", "floats2", [0.0, 0.0], "obstacle centre [x, y] (m, arena frame)"),
    ("cbf", "bool", True, "filter the policy's action with the CBF on board"),
    ("pose_topic", "str", None, "the pose topic (default: the motion-capture client's, POSE_TOPIC)"),
    ("pose_type", "str", "PoseStamped", "PoseStamped (motion capture) or Odometry (e.g. the Limo's /odom)"),
    ("origin", "floats3", [0.0, 0.0, 0.0], "the arena's origin and heading [x0, y0, yaw0] in the pose's frame"),
    ("rate", "float", None, "control rate (Hz); default and only accepted value: the policy's, 1 / env.dt"),
    ("time_limit", "float", None, "episode time (s); default env.max_steps * env.dt"),
    ("first_pose_timeout", "float", 5.0, "stop if no pose arrives within this many seconds"),
    ("max_speed", "float", None, "the robot's linear speed limit (m/s); default the Limo's"),
    ("max_turn_rate", "float", None, "the robot's yaw rate limit (rad/s); default the Limo's"),
    ("dry_run", "bool", False, "log the twists, publish none on cmd_vel"),
    ("bag", "str", "", "record the run here (a ROS 1 .bag file, or a ROS 2 bag folder); empty: no recording"),
    ("method", "str", None, "the recording's method label; default the policy file's"),
    ("seed", "int", None, "the recording's seed label; default the policy file's"),
    ("start_at", "float", 0.0, "arm the controller at this ROS time (s), not before; 0: now"),
    ("zero_ticks", "int", 5, "after a stop, send zero twists for this many periods, then exit"),
)

#: The simulated Limo's parameters.
SIM_LIMO = _table(
    ("start", "floats3", _REQUIRED, "the start pose [x, y, theta] in frame_id"),
    ("rate", "float", 100.0, "pose publish rate (Hz); the plant steps once per pose"),
    ("latency", "float", None, "command latency (s), rounded to whole periods; default the plant's"),
    ("seed", "int", 0, "the plant's noise seed"),
    ("noise_xy", "float", None, "pose noise (m); default the plant's"),
    ("noise_theta", "float", None, "heading noise (rad); default the plant's"),
    ("pose_topic", "str", None, "the pose topic (default: the motion-capture client's, POSE_TOPIC)"),
    ("pose_type", "str", "PoseStamped", "PoseStamped (motion capture) or Odometry (as the Limo's /odom)"),
    ("frame_id", "str", "world", "the poses' frame"),
    ("nan_after", "float", -1.0, "publish NaN poses from this many seconds on (a fault for the tests); < 0: never"),
)


@dataclass(frozen=True)
class PolicyNodeParams:
    """The policy node's parameters, checked (None: the policy's value, see :data:`POLICY_NODE`)."""

    policy: str
    goal: list[float]
    obstacle: list[float]
    cbf: bool
    pose_topic: str
    pose_type: str
    origin: list[float]
    rate: float | None
    time_limit: float | None
    first_pose_timeout: float
    max_speed: float | None
    max_turn_rate: float | None
    dry_run: bool
    bag: str
    method: str | None
    seed: int | None
    start_at: float
    zero_ticks: int


@dataclass(frozen=True)
class SimLimoParams:
    """The simulated Limo's parameters, checked (None: the plant's value, see :data:`SIM_LIMO`)."""

    start: list[float]
    rate: float
    latency: float | None
    seed: int
    noise_xy: float | None
    noise_theta: float | None
    pose_topic: str
    pose_type: str
    frame_id: str
    nan_after: float


def _convert(p: Param, value: Any) -> Any:
    bad = ValueError(f"parameter {p.name!r} must be {_KIND_WORDS.get(p.kind, p.kind)}, got {value!r}")
    if p.kind == "str":
        if not isinstance(value, str):
            raise bad
        return value
    if p.kind == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        raise bad
    if p.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
        return int(value)
    if p.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad
        return float(value)
    n = int(p.kind.removeprefix("floats"))
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise bad from None
    if len(out) != n or any(isinstance(v, bool) for v in value) or not all(map(math.isfinite, out)):
        raise bad
    return out


_KIND_WORDS = {"str": "a string", "bool": "true or false", "int": "an integer", "float": "a finite number",
               "floats2": "a list of 2 finite numbers", "floats3": "a list of 3 finite numbers"}


def read_params(table: dict[str, Param], get: Callable[[str], Any], ros: ROS,
                unknown: list[str] = ()) -> PolicyNodeParams | SimLimoParams:
    """The checked parameters of a node from ``get(name)`` (None where not given).

    ``unknown``: names the node was given that its table lacks (refused, naming them, as a
    misspelt parameter would otherwise be silently ignored).
    """
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)}; this node takes {sorted(table)}")
    values = {}
    for name, p in table.items():
        raw = get(name)
        if raw is None:
            if p.required:
                raise ValueError(f"parameter {name!r} is required ({p.doc})")
            raw = POSE_TOPIC[ros] if name == "pose_topic" else p.default
        values[name] = None if raw is None else _convert(p, raw)
    for name in ("policy", "pose_topic"):
        if name in values and not values[name]:
            raise ValueError(f"parameter {name!r} is empty ({table[name].doc})")
    if values.get("bag") and os.path.lexists(values["bag"]):
        raise ValueError(f"parameter 'bag': {values['bag']} exists already; a recording is never written over "
                         "another: give a new path")
    if values["pose_type"] not in POSE_TYPES:
        raise ValueError(f"parameter 'pose_type' must be one of {list(POSE_TYPES)}, got {values['pose_type']!r}")
    cls = PolicyNodeParams if table is POLICY_NODE else SimLimoParams
    assert {f.name for f in fields(cls)} == set(table), "a node's table and its dataclass name the same fields"
    checked = cls(**values)
    _check_ranges(checked)
    return checked


def _check_ranges(p: PolicyNodeParams | SimLimoParams) -> None:
    positive = ("rate", "time_limit", "first_pose_timeout", "max_speed", "max_turn_rate")
    non_negative = ("zero_ticks", "start_at", "latency", "noise_xy", "noise_theta")
    for name in positive + non_negative:
        value = getattr(p, name, None)
        if value is not None and (value <= 0 if name in positive else value < 0):
            raise ValueError(f"parameter {name!r} must be {'> 0' if name in positive else '>= 0'}, got {value!r}")


#: The longest episode a node runs, in trained episodes (``env.max_steps * env.dt``): past it the
#: policy acts where it never learnt.
MAX_EPISODES = 10


def _check_within_the_robot_and_arena(p: PolicyNodeParams, env: Any, limo: Any) -> None:
    """Refuse what the robot cannot do or the arena does not hold (issue 45, case 9): limits above
    the Limo's (a looser limit would let a motion-capture jump pass as motion), a time limit past
    :data:`MAX_EPISODES` trained episodes, a goal or obstacle outside the arena, a goal the robot
    cannot reach out of collision."""
    for name, top in (("max_speed", limo.max_speed), ("max_turn_rate", limo.max_turn_rate)):
        value = getattr(p, name)
        if value is not None and value > top:
            raise ValueError(f"parameter {name!r} ({value:g}) is above the Limo's own limit ({top:g}): "
                             "the robot cannot do it, and a motion-capture jump would pass as motion")
    episode = env.max_steps * env.dt
    if p.time_limit is not None and p.time_limit > MAX_EPISODES * episode:
        raise ValueError(f"parameter 'time_limit' ({p.time_limit:g} s) is past {MAX_EPISODES} trained episodes "
                         f"({MAX_EPISODES} x {episode:g} s, env.max_steps x env.dt)")
    for name in ("goal", "obstacle"):
        if max(abs(c) for c in getattr(p, name)) > env.arena_half_size:
            raise ValueError(f"parameter {name!r} {getattr(p, name)} is outside the arena "
                             f"(|x|, |y| <= {env.arena_half_size:g} m, the policy's env.arena_half_size)")
    gap = math.dist(p.goal, p.obstacle)
    if gap < env.collision_distance:
        raise ValueError(f"parameter 'goal' {p.goal} is {gap:.3g} m from the obstacle {p.obstacle}: within the "
                         f"collision distance ({env.collision_distance:g} m), the robot cannot reach it out of collision")


@dataclass(frozen=True)
class Onboard:
    """What a policy node drives the robot with, made from its parameters by :func:`onboard`."""

    actor: Any
    """The :class:`guardrl.onboard.NumpyActor`."""
    controller: Any
    """The :class:`guardrl.onboard.Controller`."""
    meta: dict[str, Any]
    """The recording's metadata (:data:`META_KEYS` and the run's labels)."""
    period: float
    """The control period (s): the policy's ``env.dt``."""


def onboard(p: PolicyNodeParams) -> Onboard:
    """The policy, controller and recording metadata of a policy node's parameters (either ROS)."""
    from dataclasses import replace

    from guardrl.onboard import Controller, Limits, NumpyActor, file_sha256

    actor = NumpyActor.load(p.policy)
    env = actor.env
    if p.rate is not None and abs(p.rate * env.dt - 1.0) > 1e-6:
        raise ValueError(f"parameter 'rate' {p.rate} Hz is not the policy's training rate {1.0 / env.dt:g} Hz "
                         f"(env.dt = {env.dt})")
    limo = Limits.limo()
    _check_within_the_robot_and_arena(p, env, limo)
    limits = replace(limo, max_speed=limo.max_speed if p.max_speed is None else p.max_speed,
                     max_turn_rate=limo.max_turn_rate if p.max_turn_rate is None else p.max_turn_rate)
    controller = Controller(actor, p.goal, p.obstacle, p.cbf, limits=limits, time_limit=p.time_limit,
                            first_pose_timeout=p.first_pose_timeout)
    meta = {"method": actor.meta.get("method") if p.method is None else p.method,
            "seed": actor.meta.get("seed") if p.seed is None else p.seed,
            "mode": "with_cbf" if p.cbf else "without_cbf", "goal": p.goal, "obstacle": p.obstacle,
            "origin": p.origin, "pose_topic": p.pose_topic, "pose_type": p.pose_type,
            "policy_sha256": file_sha256(p.policy), "env": actor.meta["env"], "cbf": actor.meta["cbf"],
            "dry_run": p.dry_run}
    return Onboard(actor, controller, meta, env.dt)


def sim_plant(p: SimLimoParams):
    """The simulated Limo's plant (:class:`~guardrl.robots.skid_steer.SkidSteerPlant`), reset to ``p.start``.

    Stepped once per published pose: its control period is ``1 / rate`` and its latency
    ``latency`` seconds (default the plant's one control period of 0.1 s) in whole publish periods.
    """
    from dataclasses import replace

    from guardrl.robots.skid_steer import SkidSteerParams, SkidSteerPlant

    nominal = SkidSteerParams()
    latency = nominal.latency_steps * nominal.control_dt if p.latency is None else p.latency
    params = replace(nominal, control_dt=1.0 / p.rate, latency_steps=int(round(latency * p.rate)),
                     pose_noise_xy=nominal.pose_noise_xy if p.noise_xy is None else p.noise_xy,
                     pose_noise_theta=nominal.pose_noise_theta if p.noise_theta is None else p.noise_theta)
    plant = SkidSteerPlant(params, seed=p.seed)
    plant.reset([p.start])
    return plant


class SimLimoCore:
    """The simulated Limo with no ROS in it: the plant, the latest command, the pose of each tick.

    A ROS adapter (:mod:`guardrl.ros1.sim_limo`, :mod:`guardrl.ros2.sim_limo`) sets
    :attr:`command` from ``cmd_vel`` and publishes :meth:`tick`'s pose at ``rate`` Hz.
    """

    def __init__(self, p: SimLimoParams, now: float) -> None:
        self.plant = sim_plant(p)
        self.command = (0.0, 0.0)
        """The latest ``(v, omega)`` received."""
        self.t0, self.nan_after = now, p.nan_after

    def tick(self, now: float) -> tuple[float, float, float]:
        """Step the plant one period under the latest command; the pose it reports (``x`` NaN from
        ``nan_after`` seconds on, a motion-capture fault)."""
        v, omega = self.command
        x, y, theta = (float(c) for c in self.plant.step([v], [omega])[0])
        if 0 <= self.nan_after <= now - self.t0:
            x = float("nan")
        return x, y, theta


def odometry_of(pose: Any, odometry_cls: type) -> Any:
    """A ``PoseStamped`` as the ``nav_msgs/Odometry`` (of either ROS's message class) the Limo's
    driver publishes: the same header and pose, child frame ``base_link``."""
    odom = odometry_cls(header=pose.header, child_frame_id="base_link")
    odom.pose.pose = pose.pose
    return odom
