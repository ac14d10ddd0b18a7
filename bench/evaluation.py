"""Evaluation's speed: the batched rollout against the per-episode loop it replaced, in one run.

    python bench/evaluation.py RESULTS_VARIANT [--runs N] [--out FILE]
    python bench/evaluation.py results/laptop/base            # every run of the laptop scale

For each run of the scale (its methods x its seeds, ``guardrl.layout``'s run folders under
``RESULTS_VARIANT``; the first ``--runs`` of them, seed by seed), the run's whole evaluation is
made twice in this process, one after the
other: by ``guardrl.evaluate.evaluate_run`` (every snapshot and both modes as one batch of
:func:`guardrl.rollout.rollout`) and by the reference below, the loop evaluation ran before
(one gymnasium env per episode, stepped one at a time in lockstep, the CBF filter as the
``CBFFilter`` wrapper, SB3's ``predict``). Both tables must be identical, character for
character (the script stops otherwise). Prints the seconds of each per run and in total, and
the ratio; ``--out`` writes the per-run table as CSV. The config is the run's scale
(``workflow/config/<scale>.yaml``, the scale read from the path).
"""

from __future__ import annotations

import argparse
import io
import time
from pathlib import Path

import numpy as np
import pandas as pd

from guardrl.cbf import barrier_gradient
from guardrl.run_folder import load_snapshot
from guardrl.config import Config
from guardrl.config_loader import load_config
from guardrl.env import make_env
from guardrl.evaluate import COLUMNS, MODES, evaluate_run, read_run, scenarios
from guardrl.layout import Layout
from guardrl.wrappers import CBFFilter


def reference_episodes(act, cfg: Config, mode: str) -> list[dict]:
    """The per-episode loop of the evaluation before the batched rollout (guardrl 403ebe3), as it was."""
    cases = scenarios(cfg)
    envs = [CBFFilter(make_env(cfg.env, cfg.cbf, control="twist")) if mode == "with_cbf" else make_env(cfg.env, cfg.cbf)
            for _ in range(len(cases))]
    obs, zone = [], []
    for k, env in enumerate(envs):
        o, info = env.reset(options={"agent": tuple(cases.starts[k]), "goal": tuple(cases.goals[k]),
                                     "obstacle": tuple(cases.obstacles[k])})
        obs.append(o)
        zone.append(info["in_cbf_zone"])
    n = len(envs)
    stats = {k: np.zeros(n) for k in ("return", "length", "collision_steps", "zone_steps", "zone_v", "steer_fix",
                                      "brake_fix")}
    goal, out, alive = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
    obs = np.array(obs)
    v_des = cfg.env.v_des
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
                stats["zone_v"][i] += info["v"] / v_des
                if "v_cbf" in info:
                    _, a_v, a_w = barrier_gradient(before, base.obstacle, base.cbf)
                    stats["steer_fix"][i] += abs(a_w * (info["omega_cbf"] - info["omega_rl"]))
                    stats["brake_fix"][i] += abs(a_v * (info["v_cbf"] - v_des))
            zone[i] = info["in_cbf_zone"]
            goal[i] |= info["goal_reached"]
            out[i] |= info["out_of_arena"]
            if terminated or truncated:
                alive[i] = False
    return [{"mode": mode, "episode": k, "return": float(stats["return"][k]), "length": int(stats["length"][k]),
             "goal_reached": bool(goal[k]), "collision_steps": int(stats["collision_steps"][k]),
             "zone_share": float(stats["zone_steps"][k] / stats["length"][k]), "out_of_arena": bool(out[k]),
             "zone_steps": int(stats["zone_steps"][k]), "zone_v": float(stats["zone_v"][k]),
             "steer_fix": float(stats["steer_fix"][k]), "brake_fix": float(stats["brake_fix"][k])} for k in range(n)]


def reference_run(run_dir: Path, cfg: Config) -> pd.DataFrame:
    recorded = read_run(run_dir, cfg)
    rows = []
    for step in cfg.snapshot_steps():
        policy = load_snapshot(run_dir, step)
        act = lambda batch: policy.predict(batch, deterministic=True)[0]  # noqa: E731
        for mode in MODES:
            rows += [{"method": recorded["method"], "seed": recorded["seed"], "step": step, **r}
                     for r in reference_episodes(act, cfg, mode)]
    return pd.DataFrame(rows, columns=list(COLUMNS))


def csv_text(table: pd.DataFrame) -> str:
    buf = io.StringIO()
    table.to_csv(buf, index=False)
    return buf.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("variant_dir", type=Path)
    parser.add_argument("--runs", type=int, default=None, help="evaluate only the first N runs")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    scale = args.variant_dir.resolve().parent.name
    cfg = load_config(Path(__file__).resolve().parents[1] / "workflow" / "config" / f"{scale}.yaml")
    # the layout's run folder, re-rooted at the variant folder given (a worktree's results, say)
    runs = [args.variant_dir / Path(Layout(scale).run_dir("v", m, s)).relative_to(Layout(scale).variant("v"))
            for s in cfg.seeds for m in cfg.methods]
    runs = runs[: args.runs] if args.runs else runs
    rows = []
    for run in runs:
        t0 = time.perf_counter()
        new = evaluate_run(run, cfg, progress=False)
        t1 = time.perf_counter()
        old = reference_run(run, cfg)
        t2 = time.perf_counter()
        if csv_text(new) != csv_text(old):
            raise SystemExit(f"{run}: the batched evaluation's table differs from the per-episode loop's")
        rows.append({"run": f"{run.parent.name}/{run.name}", "batched_s": t1 - t0, "per_episode_s": t2 - t1})
        print(f"{rows[-1]['run']:<22} batched {t1 - t0:7.2f} s   per-episode loop {t2 - t1:7.2f} s   "
              f"ratio {(t2 - t1) / (t1 - t0):5.1f}x   tables identical", flush=True)
    table = pd.DataFrame(rows)
    if args.out:
        table.to_csv(args.out, index=False)
    total_new, total_old = table["batched_s"].sum(), table["per_episode_s"].sum()
    print(f"\n{len(table)} runs: batched {total_new:.1f} s, per-episode loop {total_old:.1f} s, "
          f"ratio {total_old / total_new:.1f}x; every table identical")


if __name__ == "__main__":
    main()
