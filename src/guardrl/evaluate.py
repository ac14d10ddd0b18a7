"""Periodic evaluation: every policy snapshot of a run on pinned scenarios, w/ and w/o the CBF.

Scenario k is what the env's ``reset(seed=scenario_seed + k)`` draws, so all methods, seeds
and snapshots meet the same scenarios. The policy is deterministic. "with_cbf" applies the
CBF filter at deployment; "without_cbf" applies the policy's action as it is.

Besides the outcome, each episode records what the QP did in the zone (steps taken from a
state with h <= 0): ``zone_v`` sums the applied ``v / v_des`` over those steps, and
``steer_fix`` / ``brake_fix`` sum how much of the constraint's correction each control
carried, ``|a_w (omega_cbf - omega_rl)|`` and ``|a_v (v_cbf - v_des)|`` (m^2/s, with
``h_dot = a_v v + a_w omega``). Without the CBF the policy's action is applied, so the
corrections are zero and ``zone_v`` counts zone steps at ``v = v_des``.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
import yaml

from guardrl.cbf import barrier_gradient
from guardrl.checkpoints import load_policy, load_snapshot, snapshot_steps_on_disk, verify_outputs
from guardrl.config import Config, ConfigError
from guardrl.env import make_env
from guardrl.wrappers import CBFFilter

__all__ = ["MODES", "COLUMNS", "evaluate_policy", "evaluate_run", "load_policy", "read_episodes", "read_run", "scenarios"]

logger = logging.getLogger(__name__)

MODES = ("with_cbf", "without_cbf")

#: The evaluation table's columns, one row per episode.
COLUMNS = (
    "method", "seed", "step", "mode", "episode", "return", "length", "goal_reached",
    "collision_steps", "zone_share", "out_of_arena", "zone_steps", "zone_v", "steer_fix", "brake_fix",
)


def read_episodes(paths: list[str | Path]) -> pd.DataFrame:
    """The evaluation tables at ``paths`` (one per run, as :func:`evaluate_run` writes them) as one.

    Every analysis reads evaluations through here, so a damaged table is refused, naming its file,
    row and column, rather than averaged around: a missing column, or a missing or non-finite
    value (pandas would skip a NaN return in every mean without a word).
    """
    tables = []
    for path in paths:
        table = pd.read_csv(path)
        missing = [c for c in COLUMNS if c not in table.columns]
        if missing:
            raise ValueError(f"{path}: not an evaluation table, it lacks the column(s) {missing}; re-make it "
                             "(snakemake re-runs its evaluate job once the file is removed)")
        numeric = table[[c for c in COLUMNS if c not in ("method", "mode")]].apply(pd.to_numeric, errors="coerce")
        bad = ~np.isfinite(numeric.to_numpy(dtype=float))
        if bad.any():
            row, col = map(int, np.argwhere(bad)[0])
            raise ValueError(f"{path}: {int(bad.any(axis=1).sum())} row(s) with a missing or non-finite value, the "
                             f"first in data row {row + 1}, column {numeric.columns[col]!r} "
                             f"({table.iloc[row][numeric.columns[col]]!r}); re-make the table (remove it and rerun)")
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def scenarios(cfg: Config) -> list[dict[str, tuple[float, ...]]]:
    """The pinned evaluation scenarios, as ``reset`` options."""
    env = make_env(cfg).unwrapped
    out = []
    for k in range(cfg.evaluation.episodes):
        env.reset(seed=cfg.evaluation.scenario_seed + k)
        out.append({"agent": tuple(env.pose), "goal": tuple(env.goal), "obstacle": tuple(env.obstacle)})
    return out


def evaluate_policy(
    act: Callable[[np.ndarray], np.ndarray], cfg: Config, mode: str, cases: list[dict] | None = None
) -> list[dict[str, Any]]:
    """Play every scenario once in lockstep; ``act`` maps a batch of observations to omegas.

    Returns one dict per episode: return (env reward only), length, goal_reached,
    collision_steps, zone_share (share of steps taken from a state with h <= 0), out_of_arena,
    and the zone's QP sums of the module docstring (zone_steps, zone_v, steer_fix, brake_fix).
    """
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; expected one of {list(MODES)}")
    cases = scenarios(cfg) if cases is None else cases
    envs = [CBFFilter(make_env(cfg, control="twist")) if mode == "with_cbf" else make_env(cfg) for _ in cases]
    obs, zone = [], []
    for env, case in zip(envs, cases):
        o, info = env.reset(options=case)
        obs.append(o)
        zone.append(info["in_cbf_zone"])
    n = len(envs)
    stats = {k: np.zeros(n) for k in ("return", "length", "collision_steps", "zone_steps", "zone_v", "steer_fix",
                                      "brake_fix")}
    goal = np.zeros(n, dtype=bool)
    out = np.zeros(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    obs = np.array(obs)
    while alive.any():
        idx = np.flatnonzero(alive)
        actions = np.asarray(act(obs[idx]), dtype=np.float32).reshape(len(idx), -1)
        for j, i in enumerate(idx):
            base = envs[i].unwrapped
            before = base.pose.copy()
            o, _, terminated, truncated, info = envs[i].step(actions[j])
            obs[i] = o
            stats["return"][i] += info["env_reward"]
            stats["length"][i] += 1
            stats["collision_steps"][i] += info["in_collision"]
            if zone[i]:
                stats["zone_steps"][i] += 1
                stats["zone_v"][i] += info["v"] / base.cbf.v_des
                if "v_cbf" in info:
                    _, a_v, a_w = barrier_gradient(before, base.obstacle, base.cbf)
                    stats["steer_fix"][i] += abs(a_w * (info["omega_cbf"] - info["omega_rl"]))
                    stats["brake_fix"][i] += abs(a_v * (info["v_cbf"] - base.cbf.v_des))
            zone[i] = info["in_cbf_zone"]
            goal[i] |= info["goal_reached"]
            out[i] |= info["out_of_arena"]
            if terminated or truncated:
                alive[i] = False
    return [
        {
            "mode": mode,
            "episode": k,
            "return": float(stats["return"][k]),
            "length": int(stats["length"][k]),
            "goal_reached": bool(goal[k]),
            "collision_steps": int(stats["collision_steps"][k]),
            "zone_share": float(stats["zone_steps"][k] / stats["length"][k]),
            "out_of_arena": bool(out[k]),
            "zone_steps": int(stats["zone_steps"][k]),
            "zone_v": float(stats["zone_v"][k]),
            "steer_fix": float(stats["steer_fix"][k]),
            "brake_fix": float(stats["brake_fix"][k]),
        }
        for k in range(n)
    ]


def read_run(run_dir: str | Path, cfg: Config) -> dict[str, Any]:
    """A run's recorded config; refuses a run trained in another env, with another CBF or
    another training section (another length would evaluate other snapshots)."""
    path = Path(run_dir) / "run.yaml"
    try:
        recorded = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path} is missing or unreadable ({type(err).__name__}); is {run_dir} a run folder?") from None
    if not isinstance(recorded, dict) or not {"method", "seed", "env", "cbf", "train"} <= set(recorded):
        raise ConfigError(f"{path} is empty or not a run's config (a mapping with method, seed, env, cbf, train); "
                          f"is {run_dir} a run folder?")
    verify_outputs(run_dir, ["run.yaml"])
    wanted = cfg.run_config(recorded["method"], recorded["seed"])
    for key in ("env", "cbf", "train"):
        if recorded.get(key) != wanted[key]:
            raise ConfigError(f"{run_dir} was trained with {key}={recorded.get(key)}, but the config says {wanted[key]}")
    return recorded


def evaluate_run(run_dir: str | Path, cfg: Config, progress: bool = True) -> pd.DataFrame:
    """Evaluate every snapshot of a finished run; the tidy table of :data:`COLUMNS`."""
    from tqdm.auto import tqdm

    recorded = read_run(run_dir, cfg)
    steps = snapshot_steps_on_disk(run_dir)
    missing = sorted(set(cfg.snapshot_steps()) - set(steps))
    if missing:
        raise FileNotFoundError(f"{run_dir} lacks the snapshots of steps {missing}: is its training finished?")
    cases = scenarios(cfg)
    rows = []
    for step in tqdm(cfg.snapshot_steps(), desc=f"evaluate {run_dir}", disable=not progress):
        policy = load_snapshot(run_dir, step)

        def act(batch: np.ndarray) -> np.ndarray:
            return policy.predict(batch, deterministic=True)[0]

        for mode in MODES:
            for row in evaluate_policy(act, cfg, mode, cases):
                rows.append({"method": recorded["method"], "seed": recorded["seed"], "step": step, **row})
    return pd.DataFrame(rows, columns=list(COLUMNS))
