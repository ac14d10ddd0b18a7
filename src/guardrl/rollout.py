"""One batched rollout: every loop of guardrl that plays a policy through whole episodes.

:func:`rollout` plays ``n`` episodes in lockstep, each a start pose, a goal and an obstacle
(:class:`Scenes`), in a *world* (:class:`World`): the training unicycle (:class:`Unicycle`,
the env's own :func:`~guardrl.env.drive`) or a "real" plant (:class:`Plant`, from
:mod:`guardrl.plants`). Each episode has a *mode*: ``"without_cbf"`` applies the policy's
omega at ``v_des``; ``"with_cbf"`` applies a method's guard (:func:`guardrl.methods.guard`,
by default ``cbf_filter``'s: the deployment filter) at the pose the world reports. Evaluation,
the trajectory figure, the sim2real plant runs, the filter demo and the overview figure all
call it; nothing else in guardrl steps an episode (training steps the env through its backends).

An episode ends when it reaches the goal, after ``max_steps`` steps, or (``stop_on_exit``) when
it leaves the arena. What the env reports (collision, goal, arena, zone) is computed on the
world's true pose by :func:`guardrl.env.events`, so the unicycle's numbers are the gym env's.

Two things keep the numbers those the published runs were made with, bit for bit:

- **The policy is queried per group** (``groups``, by default the mode): on the live episodes
  of one group at a time, in episode order. A forward pass's rounding depends on the rows of
  its batch (torch and NumPy alike: measured, 50 of 200 sub-batches of a snapshot's actor
  differ from the full batch in the last bit), so evaluation queries each snapshot's and
  mode's live episodes as one batch, as it always has, while the world, the guard and the
  bookkeeping run on the whole batch (every snapshot of a run, both modes) at once. A group
  may have a policy of its own (``act`` a mapping from group to policy).
- **A guarded command is sent as the world's twist type** (:attr:`World.twist_dtype`): float32
  for the unicycle (the twist env's action Box, as in training), float64 for a plant; an
  unguarded one is ``(v_des, omega)`` as it is (the omega env's own ``v_des``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm.auto import tqdm

from guardrl.cbf import CBFParams, barrier_gradient
from guardrl.config import EnvConfig
from guardrl.env import clipped_obs, draw_scenario, drive, events, reward
from guardrl.methods import MethodSpec, guard, spec

__all__ = ["MODES", "Act", "Plant", "Rollout", "Scenes", "Unicycle", "World", "rollout"]

#: The evaluation modes: the CBF filter applied at deployment, or the policy's action as it is.
MODES = ("with_cbf", "without_cbf")

#: A policy: a batch of ``(m, 4)`` float32 observations to ``m`` omegas (any shape of ``m`` numbers).
Act = Callable[[NDArray], NDArray]


class World(Protocol):
    """What a rollout steps: ``n`` robots in lockstep."""

    twist_dtype: type
    """The type a guarded ``(v, omega)`` command is sent as."""

    @property
    def pose(self) -> NDArray:
        """``(n, 3)`` true poses."""

    def reset(self, starts: NDArray) -> NDArray:
        """Place the robots at ``starts``; returns the poses the policy and the CBF see."""

    def step(self, v: NDArray, omega: NDArray, alive: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Command the ``alive`` robots; returns ``(seen poses, applied v, applied omega)``."""


class Unicycle:
    """The training env's unicycle (its :func:`~guardrl.env.drive`: the box clip, forward Euler).

    A robot whose episode has ended stays where it is; the pose the policy sees is the true one.
    """

    twist_dtype = np.float32

    def __init__(self, env: EnvConfig) -> None:
        self.env = env
        self.pose = np.zeros((0, 3))

    def reset(self, starts: NDArray) -> NDArray:
        self.pose = np.array(starts, dtype=np.float64).reshape(-1, 3)
        return self.pose

    def step(self, v: NDArray, omega: NDArray, alive: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        pose, v, omega = drive(self.env, self.pose, v, omega)
        self.pose = np.where(alive[:, None], pose, self.pose)
        return self.pose, v, omega


class Plant:
    """A "real" plant (:mod:`guardrl.plants`) as a world: commands in float64, ended robots
    commanded to stand still, the policy shown the plant's observed (noisy) pose."""

    twist_dtype = np.float64

    def __init__(self, plant) -> None:
        self.plant = plant

    @property
    def pose(self) -> NDArray:
        return self.plant.pose

    def reset(self, starts: NDArray) -> NDArray:
        return self.plant.reset(starts)

    def step(self, v: NDArray, omega: NDArray, alive: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        v, omega = np.where(alive, v, 0.0), np.where(alive, omega, 0.0)
        return self.plant.step(v, omega), v, omega


@dataclass(frozen=True)
class Scenes:
    """``n`` episodes' start poses ``(n, 3)``, goals and obstacles ``(n, 2)``."""

    starts: NDArray
    goals: NDArray
    obstacles: NDArray

    @classmethod
    def of(cls, starts: ArrayLike, goal: ArrayLike, obstacle: ArrayLike) -> "Scenes":
        """Scenes from starts and one goal and obstacle (or one per start)."""
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
        n = len(starts)
        return cls(starts, np.broadcast_to(np.asarray(goal, np.float64), (n, 2)).copy(),
                   np.broadcast_to(np.asarray(obstacle, np.float64), (n, 2)).copy())

    @classmethod
    def drawn(cls, env: EnvConfig, cbf: CBFParams, seeds: Sequence[int]) -> "Scenes":
        """Scene ``k`` is what the env's ``reset(seed=seeds[k])`` draws (:func:`guardrl.env.draw_scenario`)."""
        from gymnasium.utils.seeding import np_random

        drawn = [draw_scenario(env, cbf, np_random(int(s))[0]) for s in seeds]
        return cls(*(np.array(a).reshape(len(drawn), -1) for a in zip(*drawn)))

    def __len__(self) -> int:
        return len(self.starts)

    def repeat(self, k: int) -> "Scenes":
        """These scenes ``k`` times over (``k`` blocks of ``n``, in order)."""
        return Scenes(*(np.tile(a, (k, 1)) for a in (self.starts, self.goals, self.obstacles)))


@dataclass(frozen=True)
class Rollout:
    """What a batch of ``n`` episodes did, step ``t = 0 .. T-1`` (``T`` the longest episode).

    ``pose`` is the true pose before each step and after the last, ``(T + 1, n, 3)`` (an ended
    episode's rows after its end are not its own: read up to ``length``). Each other field is
    ``(T, n)``: ``taken`` whether the episode took step ``t``; the guard's ``omega_rl``,
    ``v_cbf``, ``omega_cbf``, ``zone`` (the step is taken from h <= 0), ``cbf_active`` and
    ``shaping``; the applied ``v`` and ``omega``; and the events after the step on the true pose,
    ``reward`` (the env's), ``in_collision``, ``goal_reached``, ``out_of_arena``, ``in_cbf_zone``.
    ``a_v`` and ``a_w`` are the barrier's gradient at the pose the CBF saw.
    """

    pose: NDArray
    taken: NDArray
    omega_rl: NDArray
    v: NDArray
    omega: NDArray
    v_cbf: NDArray
    omega_cbf: NDArray
    zone: NDArray
    cbf_active: NDArray
    shaping: NDArray
    a_v: NDArray
    a_w: NDArray
    reward: NDArray
    in_collision: NDArray
    goal_reached: NDArray
    out_of_arena: NDArray
    in_cbf_zone: NDArray

    @property
    def length(self) -> NDArray:
        """Steps each episode took, ``(n,)``."""
        return self.taken.sum(axis=0)

    def total(self, values: NDArray, where: NDArray | None = None) -> NDArray:
        """Per episode, ``values`` summed over the steps it took (and ``where`` holds), in step order."""
        mask = self.taken if where is None else self.taken & where
        return np.cumsum(np.where(mask, values, 0.0), axis=0)[-1] if len(mask) else np.zeros(mask.shape[1])

    def ever(self, flag: NDArray) -> NDArray:
        """Per episode, whether ``flag`` held after any step it took."""
        return np.any(self.taken & flag, axis=0)

    def poses(self, k: int) -> NDArray:
        """Episode ``k``'s true poses, ``(length + 1, 3)``: the start, then after each step."""
        return self.pose[: int(self.length[k]) + 1, k]


def rollout(world: World, act: Act | Mapping[Any, Act], scenes: Scenes, modes: Sequence[str], env: EnvConfig,
            cbf: CBFParams, *, method: str | MethodSpec = "cbf_filter", beta: Callable[[int], float] | float = 1.0,
            max_steps: int | None = None, stop_on_exit: bool = False, groups: Sequence[Any] | None = None,
            query_ended: bool = False, progress: str | None = None) -> Rollout:
    """Play every scene once, in lockstep, in ``world``; episode ``k`` in mode ``modes[k]``.

    ``method``'s guard (with its weight ``beta``, a number or a function of the step ``t``) acts
    on the ``"with_cbf"`` episodes; ``max_steps`` defaults to the env's. The policy is queried
    per group (``groups``, default the modes) on that group's live episodes; ``act`` is one
    policy for all, or one per group; with ``query_ended`` the whole group is queried, ended
    episodes included (a plant's robots each keep running their controller, as the published
    sim2real runs did: querying only the live ones moves their poses by up to 7e-8 m).
    ``progress``: a progress bar over the steps, so labelled.
    """
    modes = list(modes)
    n = len(scenes)
    if len(modes) != n:
        raise ValueError(f"got {len(modes)} modes for {n} scenes")
    unknown = sorted(set(modes) - set(MODES))
    if unknown:
        raise ValueError(f"unknown mode(s) {unknown}; expected one of {list(MODES)}")
    method = spec(method) if isinstance(method, str) else method
    guarded = np.array([m == "with_cbf" for m in modes], dtype=bool)
    labels = list(modes if groups is None else groups)
    if len(labels) != n:
        raise ValueError(f"got {len(labels)} groups for {n} scenes")
    members: dict[Any, list[int]] = {}
    for k, g in enumerate(labels):
        members.setdefault(g, []).append(k)
    policies = act if isinstance(act, Mapping) else {g: act for g in members}
    missing = [g for g in members if g not in policies]
    if missing:
        raise ValueError(f"no policy for the group(s) {missing}")
    order = [(policies[g], np.array(idx)) for g, idx in members.items()]
    beta_at = beta if callable(beta) else (lambda t, b=float(beta): b)
    goals, obstacles = scenes.goals, scenes.obstacles

    seen = world.reset(scenes.starts)
    alive = np.ones(n, dtype=bool)
    steps = []
    poses = [world.pose.copy()]
    for t in tqdm(range(env.max_steps if max_steps is None else max_steps), desc=progress, disable=progress is None,
                  leave=False):
        if not alive.any():
            break
        obs = clipped_obs(env, seen, goals, obstacles)
        omega_pol = np.zeros(n)
        for policy, idx in order:
            live = idx if query_ended else idx[alive[idx]]
            if len(live):
                omega_pol[live] = np.asarray(policy(obs[live]), dtype=np.float64).reshape(len(live))
        g = guard(method, seen, obstacles, omega_pol, beta_at(t), cbf, env)
        _, a_v, a_w = barrier_gradient(seen, obstacles, cbf)
        dtype = world.twist_dtype
        v_cmd = np.where(guarded, g.v.astype(dtype).astype(np.float64), env.v_des)
        w_cmd = np.where(guarded, g.omega.astype(dtype).astype(np.float64), g.omega_rl)
        seen, v, omega = world.step(v_cmd, w_cmd, alive)
        ev = events(env, cbf, world.pose, goals, obstacles)
        steps.append(dict(taken=alive.copy(), omega_rl=g.omega_rl, v=v, omega=omega,
                          v_cbf=np.where(guarded, g.v_cbf, env.v_des), omega_cbf=np.where(guarded, g.omega_cbf, g.omega_rl),
                          zone=g.zone, cbf_active=guarded & g.cbf_active, shaping=np.where(guarded, g.shaping, 0.0),
                          a_v=a_v, a_w=a_w, reward=reward(env, ev), **{k: ev[k] for k in (
                              "in_collision", "goal_reached", "out_of_arena", "in_cbf_zone")}))
        poses.append(world.pose.copy())
        alive = alive & ~ev["goal_reached"] & ~(stop_on_exit & ev["out_of_arena"])
    fields = {k: np.array([s[k] for s in steps]).reshape(len(steps), n) for k in Rollout.__dataclass_fields__
              if k != "pose"}
    return Rollout(pose=np.array(poses), **fields)
