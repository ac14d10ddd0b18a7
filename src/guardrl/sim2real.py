"""The "real" runs: a policy on a plant (:mod:`guardrl.plants`), as it would run on the robot.

The policy sees exactly the trainer's observation (``env.observe``), computed from the
motion-capture (noisy) pose; "with_cbf" filters its action with the CBF evaluated at that
same noisy pose (:func:`guardrl.rollout.rollout` on the plant's world). Collisions, the goal
and leaving the arena are judged on the true pose.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from guardrl.config import Config
from guardrl.plants import make_plant
from guardrl.rollout import Act, Rollout, Scenes, rollout

__all__ = ["collision_rate", "gap_table", "plant_rollout", "write_gap_table"]


def plant_rollout(act: Act, cfg: Config, scenes: Scenes, mode: str, seed: int = 0, max_steps: int | None = None,
                  stop_on_exit: bool = True) -> Rollout:
    """Run ``len(scenes)`` robots in lockstep on the config's plant (its noise seeded with ``seed``)."""
    return rollout(make_plant(cfg, seed), act, scenes, [mode] * len(scenes), cfg.env, cfg.cbf, max_steps=max_steps,
                   stop_on_exit=stop_on_exit, query_ended=True)


def gap_table(traj: pd.DataFrame) -> pd.DataFrame:
    """Per method and mode: sim/real outcome agreement over the starts, and the mean distance (m)
    between paired trajectories over the steps both ran."""
    rows = []
    for (method, mode), part in traj.groupby(["method", "mode"]):
        sim, real = part[part["plant"] == "sim"], part[part["plant"] == "real"]
        agree, dists = [], []
        for start in sorted(set(sim["start"]) & set(real["start"])):
            a = sim[sim["start"] == start].sort_values("t")
            b = real[real["start"] == start].sort_values("t")
            agree.append(a["outcome"].iloc[0] == b["outcome"].iloc[0])
            both = a.merge(b, on="t", suffixes=("_a", "_b"))  # paired by tick: a tick one run lacks is left out
            d = np.hypot(both["x_a"].to_numpy() - both["x_b"].to_numpy(), both["y_a"].to_numpy() - both["y_b"].to_numpy())
            dists.append(d.mean())
        rows.append({"method": method, "mode": mode, "starts": len(agree), "outcome_agreement": float(np.mean(agree)),
                     "mean_distance_m": float(np.mean(dists))})
    return pd.DataFrame(rows)


def write_gap_table(traj: pd.DataFrame, csv: str, md: str) -> pd.DataFrame:
    """:func:`gap_table` of ``traj``, written as CSV and as a Markdown table."""
    gap = gap_table(traj)
    gap.to_csv(csv, index=False)
    with open(md, "w") as f:
        f.write(gap.to_markdown(index=False, floatfmt=".3f") + "\n")
        if "left_out" in traj and traj["left_out"].fillna(0).any():  # recorded runs with non-finite poses
            runs = traj[traj["left_out"].fillna(0) > 0].drop_duplicates("recording")
            f.write(f"\n{int(runs['left_out'].sum())} recorded poses were not finite, in {len(runs)} recording(s) "
                    f"({', '.join(runs['recording'])}): their ticks are left out of the pairing, the rest paired by "
                    "tick.\n")
    return gap


def collision_rate(act: Act, cfg: Config, robot=None, n: int = 100, seed: int = 0, max_steps: int = 400) -> float:
    """Share of ``n`` random scenarios (the env's resets, seeds 0..n-1) in which the robot (the config's
    plant, with ``robot`` for ``cfg.robot`` if given), under the CBF filter, ever touches the obstacle.
    The robot keeps going outside the arena."""
    cfg = cfg if robot is None else replace(cfg, robot=robot)
    run = plant_rollout(act, cfg, Scenes.drawn(cfg.env, cfg.cbf, range(n)), "with_cbf", seed=seed,
                        max_steps=max_steps, stop_on_exit=False)
    return float(run.ever(run.in_collision).mean())
