"""Publish a scale's ablation under docs/: every variant as publish_variant publishes it, and the scale's
ablation tables and figures.

Usage (after ``snakemake -c2 --config scale=ablation``)::

    .venv/bin/python scripts/publish_ablation.py results/ablation --out docs/figures/ablation --was "round two" --replace

Checks everything first: every variant on a declared sweep (base included) as ``scripts/publish_variant.py`` checks one (its
runs, each finished and matching its manifest; its tables re-derived from its per-seed tables);
the ablation table re-derived from every swept variant's evaluation episodes
(``guardrl.analysis.ablation``) and the side-by-side verdicts from the variants' claims, each
compared with the workflow's; each swept key's figure present. Then writes, under ``--out``: each
variant's files (``provenance_<variant>``, ``claims_<variant>.md``, ``claims_samples_<variant>.npz``,
its curves and value maps, ``published_<variant>.json``: ``--was`` heads its claims "re-judged after
the fact"), ``ablation.csv``, ``ablation.md``, ``claims_by_variant.md`` and ``ablation_<key>.png``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
import publish_variant  # noqa: E402  (a sibling script)


def check_scale_tables(scale_dir: Path, scale) -> dict[str, Path]:
    """The ablation's scale-level files, checked: {published name: the workflow's file}."""
    from guardrl.analysis.ablation import ablation_table
    from guardrl.analysis.claims import by_variant
    from guardrl.analysis.derive import first_difference
    from guardrl.evaluate import read_episodes
    from guardrl.layout import Layout, T

    if not scale.sweeps:
        raise SystemExit(f"{scale.scale}.yaml declares no sweeps: there is no ablation to publish")
    root, layout = scale_dir.resolve().parents[1], Layout(scale.scale)
    points = scale.sweep_points()
    swept = [v for v in scale.variant_names() if any(v in p for p in points.values())]
    episodes, steps = {}, {}
    for v in swept:
        paths = publish_variant._Paths(scale_dir / v, scale)
        cfg = scale.variant(v)
        episodes[v] = read_episodes([paths("eval_csv", m, s) for m in cfg.methods for s in cfg.seeds])
        steps[v] = cfg.train.total_steps
    files = {"ablation.csv": root / layout.scale_table(T.ablation), "ablation.md": root / layout.scale_table(T.ablation_md),
             "claims_by_variant.md": root / layout.scale_table(T.claims_by_variant),
             **{f"ablation_{key}.png": root / layout.figure(f"ablation_{key}", "png") for key in points}}
    for path in files.values():
        if not path.exists():
            raise SystemExit(f"{path} is missing: make it first (snakemake ... {path.relative_to(root)})")
    problem = first_difference(files["ablation.csv"], ablation_table(episodes, points, steps))
    if problem:
        raise SystemExit(f"{files['ablation.csv']} is not what the variants' evaluations give in this checkout: {problem}")
    claims = {v: pd.read_csv(root / layout.table(v, T.claims)) for v in scale.variant_names()}
    if files["claims_by_variant.md"].read_text() != by_variant(claims):
        raise SystemExit(f"{files['claims_by_variant.md']} is not the variants' claims side by side: re-make it")
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scale_dir", type=Path, help="results/<scale>")
    ap.add_argument("--out", type=Path, required=True, help="folder under docs/ for the published files")
    ap.add_argument("--was", help="the round of the rules the ablation was first published under, where it was")
    ap.add_argument("--replace", action="store_true", help="replace files already published")
    ap.add_argument("--configs", type=Path, default=publish_variant.ROOT / "workflow" / "config",
                    help="the scale files' folder (default: this checkout's workflow/config)")
    args = ap.parse_args(argv)
    from guardrl.config_loader import load_config

    scale_file = args.configs / f"{args.scale_dir.name}.yaml"
    if not scale_file.exists():
        raise SystemExit(f"{args.scale_dir}: no scale file {scale_file} for it")
    scale = load_config(scale_file)
    files = check_scale_tables(args.scale_dir, scale)  # the scale's files, before any variant is written
    there = [args.out / n for n in files if (args.out / n).exists()]
    if there and not args.replace:
        raise SystemExit(f"{there[0]} is published already: pass --replace to replace it")
    common = ["--out", str(args.out), "--configs", str(args.configs), *(["--replace"] if args.replace else []),
              *(["--was", args.was] if args.was else [])]
    swept = [v for v in scale.variant_names() if any(v in p for p in scale.sweep_points().values())]
    prepared = [publish_variant.prepare([str(args.scale_dir / v), *common]) for v in swept]
    for p in prepared:  # every variant checked before any is written
        publish_variant.write(p)
    for name, path in files.items():
        shutil.copyfile(path, args.out / name)
    print(f"published the ablation of {scale.scale} ({len(swept)} variants) to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
