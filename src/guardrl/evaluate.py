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
from typing import Any

import numpy as np
import pandas as pd

from guardrl.cbf import CBFParams
from guardrl.run_folder import load_policy, load_snapshot, reading, snapshot_steps_on_disk, verify_outputs
from guardrl.config import Config, ConfigError
from guardrl.identity import TRAINED_BY, mismatch, recorded, run_identity
from guardrl.layout import parse_run_dir
from guardrl.rollout import MODES, Act, Rollout, Scenes, Unicycle, rollout

__all__ = ["MODES", "COLUMNS", "episode_rows", "evaluate_policies", "evaluate_run", "load_policy", "read_episodes", "read_run",
           "scenarios"]

logger = logging.getLogger(__name__)

#: The evaluation table's columns, one row per episode.
COLUMNS = (
    "method", "seed", "step", "mode", "episode", "return", "length", "goal_reached",
    "collision_steps", "zone_share", "out_of_arena", "zone_steps", "zone_v", "steer_fix", "brake_fix",
)


def read_episodes(paths: list[str | Path]) -> pd.DataFrame:
    """The evaluation tables at ``paths`` (one per run, as :func:`evaluate_run` writes them) as one.

    Every analysis reads evaluations through here, so a damaged table is refused, naming its file,
    row and column, rather than averaged around: a missing column, or a missing or non-finite
    value (pandas would skip a NaN return in every mean without a word), and missing or repeated
    rows: each table must hold every (step, mode, episode) of the grid its runs share (the union
    over the tables of their steps, modes and episodes), once. A dropped step or episode would
    move the means, and a seed without its final window would drop out of a verdict.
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
    grid = [sorted(set().union(*(t[c] for t in tables))) for c in ("step", "mode", "episode")]
    for path, table in zip(paths, tables):
        keys = table[["step", "mode", "episode"]]
        repeated = keys[keys.duplicated()]
        if len(repeated):
            first = repeated.iloc[0]
            raise ValueError(f"{path}: {len(repeated)} repeated row(s), the first step {first['step']}, mode "
                             f"{first['mode']}, episode {first['episode']}; re-make the table (remove it and rerun)")
        have = set(map(tuple, keys.itertuples(index=False)))
        lacking = [(st, mo, ep) for st in grid[0] for mo in grid[1] for ep in grid[2] if (st, mo, ep) not in have]
        if lacking:
            steps = sorted({k[0] for k in lacking})
            raise ValueError(f"{path}: {len(lacking)} row(s) missing from the evaluation grid its tables share "
                             f"(steps {grid[0][0]}-{grid[0][-1]}, modes {grid[1]}, {len(grid[2])} episodes), the first "
                             f"step {lacking[0][0]}, mode {lacking[0][1]}, episode {lacking[0][2]}"
                             f"{f' (steps {steps[:5]} lack rows)' if len(steps) > 1 else ''}; re-make the table "
                             "(remove it and rerun)")
    return pd.concat(tables, ignore_index=True)


def scenarios(cfg: Config) -> Scenes:
    """The pinned evaluation scenarios: scenario ``k`` is what the env draws at
    ``reset(seed=scenario_seed + k)`` with the *default* CBF constants (``CBFParams()``), whatever
    the run's: a start is drawn outside the CBF's zone, which the constants move, so a sweep over
    them (the ablation's eps) is scored on the same starts in every variant (issue 41). A variant
    with a larger zone may start inside its own zone, where its CBF acts from the first step."""
    from guardrl.cbf import CBFParams

    e = cfg.evaluation
    return Scenes.drawn(cfg.env, CBFParams(), range(e.scenario_seed, e.scenario_seed + e.episodes))


def episode_rows(run: Rollout, modes: list[str], scenes: int, v_des: float) -> list[dict[str, Any]]:
    """One dict per episode of ``run`` (the table's columns from ``mode`` on); episode ``k`` plays scenario ``k % scenes``."""
    zone = run.zone
    length = run.length
    stats = {
        "return": run.total(run.reward),
        "collision_steps": run.taken.sum(axis=0, where=run.in_collision),
        "zone_steps": run.taken.sum(axis=0, where=zone),
        "zone_v": run.total(run.v / v_des, zone),
        "steer_fix": run.total(np.abs(run.a_w * (run.omega_cbf - run.omega_rl)), zone),
        "brake_fix": run.total(np.abs(run.a_v * (run.v_cbf - v_des)), zone),
    }
    goal, out = run.ever(run.goal_reached), run.ever(run.out_of_arena)
    rows = []
    for k, mode in enumerate(modes):
        rows.append({
            "mode": mode,
            "episode": k % scenes,
            "return": float(stats["return"][k]),
            "length": int(length[k]),
            "goal_reached": bool(goal[k]),
            "collision_steps": int(stats["collision_steps"][k]),
            "zone_share": float(stats["zone_steps"][k] / length[k]),
            "out_of_arena": bool(out[k]),
            "zone_steps": int(stats["zone_steps"][k]),
            "zone_v": float(stats["zone_v"][k]),
            "steer_fix": float(stats["steer_fix"][k]),
            "brake_fix": float(stats["brake_fix"][k]),
        })
    return rows


def evaluate_policies(acts: list[Act], cfg: Config, modes: tuple[str, ...] = MODES, cases: Scenes | None = None,
                      progress: str | None = None) -> list[list[dict[str, Any]]]:
    """Play every scenario once in each mode with each policy, all as one batch
    (:func:`guardrl.rollout.rollout`; each policy and mode queried on its own live episodes).

    Returns, per policy, one dict per mode and episode, in that order: return (env reward
    only), length, goal_reached, collision_steps, zone_share (share of steps taken from a state
    with h <= 0), out_of_arena, and the zone's QP sums of the module docstring (zone_steps,
    zone_v, steer_fix, brake_fix).
    """
    unknown = sorted(set(modes) - set(MODES))
    if unknown:
        raise ValueError(f"unknown mode(s) {unknown}; expected one of {list(MODES)}")
    cases = scenarios(cfg) if cases is None else cases
    per_policy = [m for m in modes for _ in range(len(cases))]
    per_episode = per_policy * len(acts)
    groups = [(i, m) for i in range(len(acts)) for m in per_policy]
    run = rollout(Unicycle(cfg.env), {(i, m): a for i, a in enumerate(acts) for m in modes},
                  cases.repeat(len(modes) * len(acts)), per_episode, cfg.env, cfg.cbf, groups=groups, progress=progress)
    rows = episode_rows(run, per_episode, len(cases), cfg.env.v_des)
    size = len(per_policy)
    return [rows[i * size:(i + 1) * size] for i in range(len(acts))]


def deterministic_act(policy) -> Act:
    """An SB3 ``SACPolicy``'s deterministic action as a plain function: what
    ``policy.predict(obs, deterministic=True)[0]`` returns, bit for bit (the squashed Gaussian's
    mode, ``tanh`` of the actor's mean, rescaled to the action box), without predict's per-call
    bookkeeping (switching every module to eval mode, building the action distribution): that
    took 70% of an evaluation's time. The policy must be in eval mode (:func:`load_policy` leaves it so)."""
    import torch

    actor = policy.actor

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            features = actor.extract_features(torch.as_tensor(np.asarray(obs, dtype=np.float32)),
                                              actor.features_extractor)
            actions = torch.tanh(actor.mu(actor.latent_pi(features)))
        return policy.unscale_action(actions.numpy().reshape(-1, *policy.action_space.shape))

    return act


def read_run(run_dir: str | Path, cfg: Config) -> dict[str, Any]:
    """A run's recorded identity (:func:`guardrl.identity.recorded`); refuses a run that is not
    this config's (:func:`guardrl.identity.run_identity`: its env, CBF, SAC or training section
    differs), naming each difference, and a folder of the layout
    (``results/<scale>/<variant>/runs/<method>/seed<N>``) whose record names another method or
    seed (a run folder copied over another one's place: its rows would carry the wrong seed)."""
    path = Path(run_dir) / "run.yaml"
    found = recorded(run_dir)
    if found is None:
        raise ConfigError(f"{path} is missing; is {run_dir} a run folder?")
    if found == "unreadable" or not {"method", "seed", *TRAINED_BY} <= set(found):
        raise ConfigError(f"{path} is empty or not a run's config (a YAML mapping with method, seed, "
                          f"{', '.join(TRAINED_BY)}); is {run_dir} a run folder?")
    verify_outputs(run_dir, ["run.yaml"])
    place = parse_run_dir(Path(run_dir).resolve())
    if place is not None and (place["method"], place["seed"]) != (found["method"], found["seed"]):
        raise ConfigError(f"{run_dir} holds the run of {found['method']} seed {found['seed']} (its run.yaml), not "
                          f"{place['method']} seed {place['seed']} as its folder says: a run folder copied or moved "
                          f"into another's place; remove it and let training make {place['method']} seed "
                          f"{place['seed']} (`snakemake` reruns it), or put it back where it came from")
    differences = mismatch(found, run_identity(cfg, found["method"], found["seed"]))
    if differences:
        raise ConfigError(f"{run_dir} was trained with another config than this one:\n  " + "\n  ".join(differences))
    return found


def evaluate_run(run_dir: str | Path, cfg: Config, progress: bool = True) -> pd.DataFrame:
    """Evaluate every snapshot of a finished run, all as one batch; the tidy table of :data:`COLUMNS`."""
    with reading(run_dir):  # the folder is not moved (superseded) while its files are read
        recorded = read_run(run_dir, cfg)
        steps = snapshot_steps_on_disk(run_dir)
        missing = sorted(set(cfg.snapshot_steps()) - set(steps))
        if missing:
            raise FileNotFoundError(f"{run_dir} lacks the snapshots of steps {missing}: is its training finished?")
        steps = cfg.snapshot_steps()
        acts = [deterministic_act(load_snapshot(run_dir, step)) for step in steps]
    per_snapshot = evaluate_policies(acts, cfg, MODES, scenarios(cfg), progress=f"evaluate {run_dir}" if progress else None)
    rows = [{"method": recorded["method"], "seed": recorded["seed"], "step": step, **row}
            for step, part in zip(steps, per_snapshot) for row in part]
    return pd.DataFrame(rows, columns=list(COLUMNS))
