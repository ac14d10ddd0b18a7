"""Publish a finished variant's runs under docs/: provenance, curves, value maps, and its budget-sweep rows.

Usage (from the checkout whose results/ hold the variant, e.g. the 1e6 run of issue 29)::

    .venv/bin/python scripts/publish_variant.py results/budget/t1m --out docs/figures/budget \\
        --sweep docs/figures/budget_sweep.csv

Writes, under ``--out``:

- ``provenance_<variant>.csv`` and ``.md``: one row per run (method, seed, total_steps,
  backend, seed axis, seeds per job, every commit that trained it in order of its starts,
  whether any start was dirty, the kernels' pin, and the SHA-256 of its outputs manifest,
  ``outputs.json``, which itself lists each snapshot's and the log's SHA-256);
- ``rew_ep_length_<variant>.png`` from its ``eval_summary.csv``, ``value_func_<variant>``
  (PNG) from its value maps (Decay at the first heatmap step, Filter and Decay at the last);

and with ``--sweep``, replaces the variant's rows of the budget-sweep table (or adds them),
marking each row with the claims rules that judged it (``rules``: this checkout's round, or the
rows' own where they were kept). Reads only: a run folder without ``outputs.json`` (not
finished) is refused, naming it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import pandas as pd
import yaml

from guardrl.analysis.claims import RULES  # the claims rules this checkout judges with

ROOT = Path(__file__).resolve().parents[1]


def _job_size(starts: list[dict]) -> int | None:
    """How many seeds trained together, from the first start's command (``seeds=[...]``; the
    grouping is in the run's identity only with ``seed_axis: vmap``)."""
    for word in starts[0].get("command", []) if starts else []:
        if word.startswith("seeds="):
            return len(json.loads(word.removeprefix("seeds=")))
    return None


def provenance(variant_dir: Path) -> pd.DataFrame:
    """One row per run folder under ``<variant_dir>/runs``."""
    rows = []
    for run in sorted(variant_dir.glob("runs/*/seed*")):
        manifest = run / "outputs.json"
        if not manifest.exists():
            raise SystemExit(f"{run} has no outputs.json: the run is not finished")
        cfg = yaml.safe_load((run / "run.yaml").read_text())
        starts = json.loads((run / "provenance.json").read_text())
        commits = list(dict.fromkeys(s["git_commit"][:7] for s in starts))
        train = cfg["train"]
        rows.append({"method": cfg["method"], "seed": int(cfg["seed"]), "total_steps": int(train["total_steps"]),
                     "backend": train["backend"], "seed_axis": train.get("seed_axis", "map"),
                     "seeds_per_job": train.get("seeds_per_job", _job_size(starts)), "starts": len(starts),
                     "commits": " -> ".join(commits), "dirty": any(s.get("git_dirty") for s in starts),
                     "kernels_pinned": all(s.get("kernels", {}).get("pinned") for s in starts),
                     "outputs_sha256": hashlib.sha256(manifest.read_bytes()).hexdigest()})
    if not rows:
        raise SystemExit(f"no run folders under {variant_dir / 'runs'}")
    return pd.DataFrame(rows).sort_values(["method", "seed"], ignore_index=True)


def variant_config(variant_dir: Path, configs: Path = ROOT / "workflow" / "config"):
    """The variant's config, from its scale's file (``results/<scale>/<variant>``): the heatmap
    steps, the value grid and the lengths the figures draw are the scale's, not the defaults. A run
    folder that this config would not train (the scale file changed since) is refused, naming it."""
    from guardrl.config import ConfigError
    from guardrl.evaluate import read_run
    from guardrl.registries import load_config

    scale_file = configs / f"{variant_dir.parent.name}.yaml"
    if not scale_file.exists():
        raise SystemExit(f"{variant_dir}: no scale file {scale_file} for it")
    cfg = load_config(scale_file).variant(variant_dir.name)
    for run in sorted(variant_dir.glob("runs/*/seed*")):
        try:
            read_run(run, cfg)  # the check evaluation makes: the recorded identity is this config's
        except ConfigError as err:
            raise SystemExit(f"{scale_file.name}'s {variant_dir.name}: {err}") from None
    return cfg


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variant_dir", type=Path, help="results/<scale>/<variant>")
    ap.add_argument("--out", type=Path, required=True, help="folder under docs/ for the published files")
    ap.add_argument("--sweep", type=Path, help="the published budget-sweep table to put the variant's rows in")
    args = ap.parse_args(argv)
    variant_dir, name = args.variant_dir, args.variant_dir.name
    tables = variant_dir / "tables"
    args.out.mkdir(parents=True, exist_ok=True)

    prov = provenance(variant_dir)
    prov.to_csv(args.out / f"provenance_{name}.csv", index=False)
    shown = prov.assign(outputs_sha256=prov["outputs_sha256"].str[:16] + "...")
    (args.out / f"provenance_{name}.md").write_text(shown.to_markdown(index=False) + "\n")

    from guardrl.plots import rew_ep_length, value_func

    cfg = variant_config(variant_dir)
    scale = f"{variant_dir.parent.name}/{name}"
    rew_ep_length.plot(pd.read_csv(tables / "eval_summary.csv"), args.out / f"rew_ep_length_{name}.pdf", scale=scale)
    values = pd.concat([pd.read_csv(p) for p in sorted(tables.glob("values_*.csv"))], ignore_index=True)
    steps = cfg.value_steps()  # the heatmap steps (values.fractions of T), as the claims read them
    value_func.plot(values, value_func.panel_list(["cbf_decay", "cbf_filter"], steps, "paper"), args.out / f"value_func_{name}.pdf", goal=cfg.values.goal,
                    obstacle=cfg.values.obstacle, obstacle_radius=cfg.env.obstacle_radius,
                    goal_radius=cfg.env.goal_radius, half=cfg.env.arena_half_size,
                    total_steps=cfg.train.total_steps, scale=scale, columns=3)

    if args.sweep:
        from guardrl.analysis.claims import budget_sweep

        new = budget_sweep({name: pd.read_csv(tables / "claims.csv")}, {name: int(prov["total_steps"].iloc[0])})
        new["rules"] = RULES
        old = pd.read_csv(args.sweep)
        if "rules" not in old:
            old["rules"] = "round one"
        sweep = pd.concat([old[old["variant"] != name], new], ignore_index=True)
        sweep = sweep.sort_values(["total_steps", "id"], kind="stable", ignore_index=True)
        sweep.to_csv(args.sweep, index=False)
        from guardrl.plots import budget_sweep as budget_fig

        budget_fig.plot(sweep, args.sweep.with_suffix(".pdf"), scale="budget")
    for pdf in [args.out / f"rew_ep_length_{name}.pdf", args.out / f"value_func_{name}.pdf",
                *([args.sweep.with_suffix(".pdf")] if args.sweep else [])]:
        pdf.unlink(missing_ok=True)  # docs/ publishes the PNGs (the PDFs are the workflow's figures/)
    print(f"published {len(prov)} runs of {variant_dir} to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
