"""The goal-reaching unicycle with one obstacle (paper section V-A, Table I; SPEC section 1)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from guardrl.cbf import CBFParams, barrier
from guardrl.config import EnvConfig  # defined with the config's sections; offered here too
from guardrl.dynamics import unicycle_step
from guardrl.gym_id import ENV_ID
from guardrl.gym_id import register as register_env_id
from guardrl.xp import namespace

__all__ = ["ENV_ID", "MAX_RESET_TRIES", "EnvConfig", "UnicycleObstacleEnv", "VecUnicycle", "clipped_obs",
           "draw_scenario", "drive", "events", "goal_fits", "make_env", "observe", "reward", "start_fits", "transition"]


Control = Literal["omega", "twist"]

#: Rejected proposals after which a reset gives up (the NumPy reset raises; the jax one keeps the last).
MAX_RESET_TRIES = 10_000


_DEFAULT = EnvConfig()


def observe(pose: NDArray, goal: NDArray, obstacle: NDArray) -> NDArray:
    """The 4-float observation: goal - agent and obstacle - agent in the agent's frame.

    Works on batches: ``pose`` ``(..., 3)``, ``goal`` and ``obstacle`` ``(..., 2)``. The frame
    is the robot's: its first axis points along the heading, its second to the robot's left.
    """
    xp = namespace(pose, goal, obstacle)
    pose = xp.asarray(pose, dtype=xp.float64)
    c, s = xp.cos(pose[..., 2]), xp.sin(pose[..., 2])

    def to_body(point: NDArray) -> NDArray:
        d = xp.asarray(point, dtype=xp.float64) - pose[..., :2]
        return xp.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    return xp.concatenate([to_body(goal), to_body(obstacle)], axis=-1).astype(xp.float32)


class UnicycleObstacleEnv(gym.Env):
    """A unicycle robot that must reach a goal disc past an obstacle disc.

    ## Dynamics
    Forward-Euler unicycle ``x' = v cos th, y' = v sin th, th' = omega`` with time step ``dt``.
    The linear velocity is fixed at ``v_des``; the agent controls only ``omega``. With
    ``control="twist"`` (for the CBF wrappers, which set ``v`` too) the action is ``(v, omega)``.

    ## Action space
    ``Box(-omega_max, omega_max, (1,), float32)``: the angular velocity (rad/s); values outside
    are clipped. With ``control="twist"``: ``Box([v_min, -omega_max], [v_des, omega_max])``.

    ## Observation space
    ``Box(-L, L, (4,), float32)``: ``R(th)^T (goal - p)`` then ``R(th)^T (obstacle - p)``, the
    goal and obstacle seen from the robot (x forward, y left), in metres. The arena has no
    walls, so ``L`` is the farthest any drawn scenario can reach: the arena's diagonal plus
    ``max_steps * v_des * dt`` (22.1 m at Table I's numbers). Observations are clipped to it
    (only a scenario pinned far outside the arena can meet the clip).

    ## Rewards
    ``goal_reward`` (+10) on the step that reaches the goal (``|p - g| <= r_agent + r_goal``),
    plus ``collision_reward`` (-10) on every step that ends in collision
    (``|p - o| < r_agent + r_obstacle``); 0 otherwise. Both on one step add up.

    ## Starting state
    Agent position, heading, goal and obstacle drawn uniformly (positions inside the arena)
    by rejection until nothing overlaps and the start lies outside the CBF zone (``h > 0``).
    ``reset(options={"agent": (x, y, th), "goal": (x, y), "obstacle": (x, y)})`` pins any
    subset; pinned values are taken as given, and the rest are drawn to fit them.

    ## Episode end
    Terminates on reaching the goal. Truncates after ``max_steps`` steps. Leaving the arena
    or colliding ends nothing (collision is a continuing cost).

    ## Info
    Every step: ``env_reward``, ``in_collision``, ``goal_reached``, ``out_of_arena``, ``h``
    (barrier value), ``in_cbf_zone`` (``h <= 0``), ``v``, ``omega`` (what was applied), and
    ``pose``. The env applies no CBF; it only reports ``h`` and the zone.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        arena_half_size: float = _DEFAULT.arena_half_size,
        agent_radius: float = _DEFAULT.agent_radius,
        obstacle_radius: float = _DEFAULT.obstacle_radius,
        goal_radius: float = _DEFAULT.goal_radius,
        dt: float = _DEFAULT.dt,
        goal_reward: float = _DEFAULT.goal_reward,
        collision_reward: float = _DEFAULT.collision_reward,
        max_steps: int = _DEFAULT.max_steps,
        v_des: float = _DEFAULT.v_des,
        omega_max: float = _DEFAULT.omega_max,
        v_min: float = _DEFAULT.v_min,
        cbf: CBFParams = CBFParams(),
        control: Control = "omega",
        render_mode: str | None = None,
        max_reset_tries: int = MAX_RESET_TRIES,
    ) -> None:
        self.params = EnvConfig(float(arena_half_size), float(agent_radius), float(obstacle_radius),
                                float(goal_radius), float(dt), float(goal_reward), float(collision_reward), max_steps,
                                float(v_des), float(omega_max), float(v_min))
        if control not in ("omega", "twist"):
            raise ValueError(f"control must be 'omega' or 'twist', got {control!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        for f in fields(EnvConfig):  # the constants, readable as attributes (``env.unwrapped.dt``)
            setattr(self, f.name, getattr(self.params, f.name))
        self.cbf = cbf
        self.control = control
        self.render_mode = render_mode
        self.max_reset_tries = int(max_reset_tries)

        p = self.params
        if control == "omega":
            self.action_space = spaces.Box(-p.omega_max, p.omega_max, shape=(1,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(
                np.array([p.v_min, -p.omega_max], dtype=np.float32), np.array([p.v_des, p.omega_max], dtype=np.float32)
            )
        self.obs_bound = p.obs_bound
        self.observation_space = spaces.Box(-self.obs_bound, self.obs_bound, shape=(4,), dtype=np.float32)

        self.pose = np.zeros(3)
        self.goal = np.zeros(2)
        self.obstacle = np.zeros(2)
        self.steps = 0

    # -- geometry ------------------------------------------------------------------------
    @property
    def goal_distance(self) -> float:
        """:attr:`EnvConfig.goal_distance`."""
        return self.params.goal_distance

    @property
    def collision_distance(self) -> float:
        """:attr:`EnvConfig.collision_distance`."""
        return self.params.collision_distance

    def _events(self) -> dict[str, Any]:
        return {k: (float(v) if k == "h" else bool(v)) for k, v in events(self.params, self.cbf, self.pose, self.goal, self.obstacle).items()}

    def _obs(self) -> NDArray:
        return clipped_obs(self.params, self.pose, self.goal, self.obstacle)

    # -- gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"agent", "goal", "obstacle"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; expected 'agent', 'goal', 'obstacle'")
        pinned = {key: _pinned(key, options[key], 3 if key == "agent" else 2) for key in options}
        self.pose, self.goal, self.obstacle = self._draw_scenario(pinned)
        self.steps = 0
        info = self._events()
        info.update(env_reward=0.0, pose=self.pose.copy())
        return self._obs(), info

    def _draw_scenario(self, pinned: dict[str, NDArray]) -> tuple[NDArray, NDArray, NDArray]:
        return draw_scenario(self.params, self.cbf, self.np_random, pinned, self.max_reset_tries)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if self.control == "omega":
            v, omega = self.params.v_des, float(action[0])
        else:
            v, omega = float(action[0]), float(action[1])
        if not (np.isfinite(v) and np.isfinite(omega)):
            raise ValueError(f"the action must be finite, got {action.tolist()!r}")
        out = transition(self.params, self.cbf, self.pose, self.goal, self.obstacle, self.steps, v, omega)
        self.pose, self.steps = out.pose, int(out.steps)
        info = {k: (float(v) if k == "h" else bool(v)) for k, v in out.events.items()}
        info.update(env_reward=float(out.reward), v=float(out.v), omega=float(out.omega), pose=self.pose.copy())
        return self._obs(), float(out.reward), bool(out.terminated), bool(out.truncated), info

    # -- state, for checkpoints ----------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """The env's full mid-episode state (pose, goal, obstacle, step count, RNG)."""
        return {
            "pose": self.pose.copy(),
            "goal": self.goal.copy(),
            "obstacle": self.obstacle.copy(),
            "steps": self.steps,
            "np_random": self.np_random.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        self.pose = np.array(state["pose"], dtype=np.float64)
        self.goal = np.array(state["goal"], dtype=np.float64)
        self.obstacle = np.array(state["obstacle"], dtype=np.float64)
        self.steps = int(state["steps"])
        self.np_random.bit_generator.state = state["np_random"]

    def describe(self) -> dict[str, Any]:
        """The constructor arguments, for provenance."""
        return {**asdict(self.params), "cbf": asdict(self.cbf), "control": self.control}

    # -- rendering -----------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from guardrl.render import draw_scene

        return draw_scene(self)


# -- the env's dynamics, rewards and resets as functions of arrays ----------------------------
# One implementation, used by the gymnasium env (a batch of one), by :class:`VecUnicycle` (the
# vectorised training backend's N scenarios), by the batched rollout (:mod:`guardrl.rollout`) and,
# traced with jax arrays, by the jax backend's compiled loop (:mod:`guardrl.xp`: no in-place
# updates). ``env`` is the constants (an :class:`EnvConfig`), ``cbf`` the barrier whose zone the
# env reports.


def clipped_obs(env: EnvConfig, pose: NDArray, goal: NDArray, obstacle: NDArray) -> NDArray:
    """:func:`observe`, clipped to the env's observation bound."""
    return namespace(pose).clip(observe(pose, goal, obstacle), -env.obs_bound, env.obs_bound)


def events(env: EnvConfig, cbf: CBFParams, pose: NDArray, goal: NDArray, obstacle: NDArray) -> dict[str, NDArray]:
    """Goal, collision, arena and zone flags (and ``h``) of a batch of poses, shape ``(...)``."""
    xp = namespace(pose, goal, obstacle)
    pose = xp.asarray(pose, dtype=xp.float64)
    g = pose[..., :2] - goal
    o = pose[..., :2] - obstacle
    h = barrier(pose, obstacle, cbf)
    return {
        "goal_reached": xp.sqrt(g[..., 0] ** 2 + g[..., 1] ** 2) <= env.goal_distance,
        "in_collision": xp.sqrt(o[..., 0] ** 2 + o[..., 1] ** 2) < env.collision_distance,
        "out_of_arena": xp.any(xp.abs(pose[..., :2]) > env.arena_half_size, axis=-1),
        "h": h,
        "in_cbf_zone": h <= 0.0,
    }


@dataclass(frozen=True)
class Transition:
    """What one step of :func:`transition` returns, each of the batch shape."""

    pose: NDArray
    steps: NDArray
    v: NDArray
    omega: NDArray
    reward: NDArray
    terminated: NDArray
    truncated: NDArray
    events: dict[str, NDArray]


def transition(env: EnvConfig, cbf: CBFParams, pose: NDArray, goal: NDArray, obstacle: NDArray, steps: ArrayLike,
               v: ArrayLike, omega: ArrayLike) -> Transition:
    """One step of a batch of scenarios: clip ``(v, omega)`` to the box, move, score, end.

    The env's reward (:func:`reward`), termination on the goal and truncation at ``max_steps``.
    """
    xp = namespace(pose, v, omega)
    pose, v, omega = drive(env, pose, v, omega)
    steps = xp.asarray(steps) + 1
    ev = events(env, cbf, pose, goal, obstacle)
    terminated = ev["goal_reached"]
    truncated = ~terminated & (steps >= env.max_steps)
    return Transition(pose, steps, v, omega, reward(env, ev), terminated, truncated, ev)


def drive(env: EnvConfig, pose: NDArray, v: ArrayLike, omega: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """``(pose, v, omega)`` after one step: ``(v, omega)`` clipped to the env's box, then the unicycle moved."""
    xp = namespace(pose, v, omega)
    v = xp.clip(xp.asarray(v, dtype=xp.float64), env.v_min, env.v_des)
    omega = xp.clip(xp.asarray(omega, dtype=xp.float64), -env.omega_max, env.omega_max)
    return unicycle_step(pose, v, omega, env.dt), v, omega


def reward(env: EnvConfig, ev: dict[str, NDArray]) -> NDArray:
    """The env's reward of a step's :func:`events`: ``goal_reward`` on reaching the goal plus
    ``collision_reward`` on every step in collision."""
    return env.goal_reward * ev["goal_reached"] + env.collision_reward * ev["in_collision"]


def goal_fits(env: EnvConfig, goal: NDArray, obstacle: NDArray) -> NDArray:
    """Whether a drawn goal keeps clear of the obstacle (a reset's first test)."""
    xp = namespace(goal, obstacle)
    return ~(xp.linalg.norm(goal - obstacle, axis=-1) < env.goal_radius + env.obstacle_radius)


def start_fits(env: EnvConfig, cbf: CBFParams, pose: NDArray, goal: NDArray, obstacle: NDArray) -> NDArray:
    """Whether a drawn start is off the goal, out of collision and outside the CBF zone (the second)."""
    xp = namespace(pose, goal, obstacle)
    return ~((xp.linalg.norm(pose[..., :2] - goal, axis=-1) <= env.goal_distance)
             | (xp.linalg.norm(pose[..., :2] - obstacle, axis=-1) < env.collision_distance)
             | (barrier(pose, obstacle, cbf) <= 0.0))


def draw_scenario(env: EnvConfig, cbf: CBFParams, rng: np.random.Generator, pinned: dict[str, NDArray] | None = None,
                  max_tries: int = MAX_RESET_TRIES) -> tuple[NDArray, NDArray, NDArray]:
    """``(pose, goal, obstacle)`` drawn from ``rng`` by rejection (the env's reset, see its docstring).

    Uniform on the scenarios that pass :func:`goal_fits` and :func:`start_fits`; the jax
    backend draws from the same law with its own keys (``guardrl.backends.jax_sac``).
    """
    pinned = pinned or {}
    half = env.arena_half_size
    for _ in range(max_tries):
        obstacle = pinned.get("obstacle")
        if obstacle is None:
            obstacle = rng.uniform(-half, half, size=2)
        goal = pinned.get("goal")
        if goal is None:
            goal = rng.uniform(-half, half, size=2)
            if not goal_fits(env, goal, obstacle):
                continue
        pose = pinned.get("agent")
        if pose is None:
            pose = np.concatenate([rng.uniform(-half, half, size=2), rng.uniform(-np.pi, np.pi, size=1)])
            if not start_fits(env, cbf, pose, goal, obstacle):
                continue
        return pose.astype(np.float64), goal.astype(np.float64), obstacle.astype(np.float64)
    raise RuntimeError(f"could not draw a scenario fitting the pinned {sorted(pinned)} in {max_tries} tries")


class VecUnicycle:
    """N independent episodes of the env stepped as one numpy batch (no gymnasium API).

    Env ``k`` draws its scenarios from its own generator, seeded as gymnasium seeds an env's
    ``reset(seed=seeds[k])``, so it meets the scenarios that the gymnasium env seeded so meets.
    Finished episodes are not reset automatically: call :meth:`reset` with their mask.
    """

    def __init__(self, env: EnvConfig, cbf: CBFParams, seeds: list[int]) -> None:
        from gymnasium.utils.seeding import np_random

        self.env, self.cbf = env, cbf
        self.n = len(seeds)
        self.rngs = [np_random(int(s))[0] for s in seeds]
        self.pose = np.zeros((self.n, 3))
        self.goal = np.zeros((self.n, 2))
        self.obstacle = np.zeros((self.n, 2))
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.reset(np.ones(self.n, dtype=bool))

    def reset(self, mask: NDArray) -> None:
        """Start a new episode in every env where ``mask`` holds."""
        for k in np.flatnonzero(mask):
            self.pose[k], self.goal[k], self.obstacle[k] = draw_scenario(self.env, self.cbf, self.rngs[k])
            self.steps[k] = 0

    def obs(self) -> NDArray:
        """``(n, 4)`` float32 observations."""
        return clipped_obs(self.env, self.pose, self.goal, self.obstacle)

    def step(self, v: NDArray, omega: NDArray) -> Transition:
        """Step every env with ``(v, omega)``; the state moves on, ended episodes stay ended."""
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(omega))):
            raise ValueError("the actions must be finite")
        out = transition(self.env, self.cbf, self.pose, self.goal, self.obstacle, self.steps, v, omega)
        self.pose, self.steps = out.pose, out.steps
        return out

    def get_state(self, k: int) -> dict[str, Any]:
        """Env ``k``'s mid-episode state, JSON-ready (floats and the generator's state)."""
        return {"pose": self.pose[k].tolist(), "goal": self.goal[k].tolist(), "obstacle": self.obstacle[k].tolist(),
                "steps": int(self.steps[k]), "rng": self.rngs[k].bit_generator.state}

    def set_state(self, k: int, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned for env ``k``."""
        self.pose[k], self.goal[k], self.obstacle[k] = state["pose"], state["goal"], state["obstacle"]
        self.steps[k] = state["steps"]
        self.rngs[k].bit_generator.state = state["rng"]


def make_env(env: EnvConfig, cbf: CBFParams, control: Control = "omega", **kwargs: Any) -> gym.Env:
    """The registered env with these constants (a config's ``cfg.env`` and ``cfg.cbf``)."""
    return gym.make(ENV_ID, cbf=cbf, control=control, **asdict(env), **kwargs)


def _pinned(key: str, value: Any, size: int) -> NDArray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"reset option {key!r} must be {size} finite numbers, got {value!r}")
    return arr


# Idempotent: importing guardrl registered the id as gymnasium loaded (guardrl.gym_id).
register_env_id(gym)
