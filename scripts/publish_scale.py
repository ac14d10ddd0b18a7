"""Publish a scale's run under docs/: its figures, tables, provenance, samples and evaluation episodes.

Usage (after ``snakemake -c2``, the laptop scale; the workstation's goes to docs/figures/workstation)::

    .venv/bin/python scripts/publish_scale.py results/laptop/base --out docs/figures --was "round two" --replace

Everything is checked before anything is written, as ``scripts/publish_variant.py`` checks a
budget point (the same functions): the config's run folders, each finished and matching its
manifest; the evaluation summary, value tables and claims re-derived from the per-seed tables;
here also the along-run verdicts and the reporting table re-derived from the evaluation episodes;
and every figure the scale makes there, with its PNG.

Writes under ``--out``: each figure's PNG (the rows of ``guardrl.figures.FIGURES`` drawn from this
variant's tables), the tables of :data:`TABLES` (``claims.csv`` with a ``rules`` column: the round that
judged it, "re-judged after the fact" with ``--was``, as the budget sweep's rows), ``claims.md`` (with ``--was ROUND``: headed
"re-judged after the fact", the run's tables having been first published under that round),
``provenance.csv`` and ``.md`` (one row per run, as publish_variant's), ``claims_samples.npz`` (the
rules' samples: ``scripts/rejudge.py`` re-judges them), ``episodes.csv.gz`` (every evaluation
episode: the along-run verdicts and the reporting are computed from them, so a later round
re-judges those without a rerun too) and ``published.json`` (this checkout's commit, the command,
the SHA-256 of every file read and written). A file already there is replaced only with ``--replace``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from publish_variant import (  # noqa: E402  (a sibling script)
    ROOT, _Paths, _sha256, check_runs, check_tables, compare_tables, provenance, remade_preface, rules_label, scale_config, variant_config)

#: The tables copied from the variant's ``tables/`` as the workflow wrote them (checked above where
#: they are derived; ``claims.md`` is written from the checked claims).
TABLES = ("claims.csv", "claims_along_run.csv", "final_summary.md", "sim2real_gap.md", "reporting.md")


def figures_of(scale) -> list[str]:
    """The figures the workflow draws from one variant's tables at this scale (always made, its
    methods trained): the workflow's own list (``common.smk``'s ``figure_names``) for these rows."""
    from guardrl.figures import FIGURES

    return [f.name for f in FIGURES if f.level == "variant" and f.when == "always" and set(f.methods) <= set(scale.methods)]


def check_derived(paths: _Paths, cfg) -> dict[str, pd.DataFrame]:
    """The along-run verdicts and the reporting table, re-derived from the evaluation episodes and
    compared with the workflow's; refused naming the first difference."""
    from guardrl.analysis import reporting
    from guardrl.analysis.claims import along_run_claims
    from guardrl.evaluate import read_episodes
    from guardrl.layout import T

    episodes = read_episodes([paths("eval_csv", m, s) for m in cfg.methods for s in cfg.seeds])
    derived = {T.claims_along_run: along_run_claims(episodes, None, None, cfg.snapshot_steps(), cfg.train.total_steps),
               T.reporting: reporting.summary(episodes, cfg.train.total_steps)}
    compare_tables(paths, derived, "its evaluation episodes")
    return {"episodes": episodes, **derived}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variant_dir", type=Path, help="results/<scale>/<variant>")
    ap.add_argument("--out", type=Path, required=True, help="folder under docs/ for the published files")
    ap.add_argument("--was", help="the round of the rules the run's tables were first published under, where they "
                    "were: claims.md says it was re-judged after the fact")
    ap.add_argument("--replace", action="store_true", help="replace files already published")
    ap.add_argument("--configs", type=Path, default=ROOT / "workflow" / "config",
                    help="the scale files' folder (default: this checkout's workflow/config)")
    args = ap.parse_args(argv)

    # -- every check, before anything is written --
    from guardrl.analysis.claims import markdown, save_samples
    from guardrl.layout import Layout, T
    from guardrl.run_folder import git_state

    scale = scale_config(args.variant_dir, args.configs)
    cfg = variant_config(args.variant_dir, args.configs)
    paths = _Paths(args.variant_dir, scale)
    check_runs(paths, cfg)
    prov = provenance(paths.runs.parent)
    derived, read, samples = check_tables(paths, cfg)
    episodes = check_derived(paths, cfg)["episodes"]
    layout = Layout(scale.scale)
    pngs = {name: paths.root / layout.figure(name, "png") for name in figures_of(scale)}
    tables = {name: paths("table", name) for name in TABLES}
    for path in [*pngs.values(), *tables.values()]:
        if not path.exists():
            raise SystemExit(f"{path} is missing: make it first (snakemake ... {path.relative_to(paths.root)})")
    names = [*(f"{n}.png" for n in pngs), *TABLES, "claims.md", "provenance.csv", "provenance.md",
             "claims_samples.npz", "episodes.csv.gz", "published.json"]
    there = [args.out / n for n in names if (args.out / n).exists()]
    if there and not args.replace:
        raise SystemExit(f"{there[0]} is published already ({len(there)} of the files): pass --replace to replace them")
    commit, dirty = git_state(ROOT)  # the code that checked and judged, before this run's own files dirty the tree

    # -- writing --
    args.out.mkdir(parents=True, exist_ok=True)
    for name, path in [*((f"{n}.png", p) for n, p in pngs.items()), *tables.items()]:
        if name != "claims.csv":  # written below, with its round
            shutil.copyfile(path, args.out / name)
    # the round that judged it, per row, as the budget sweep's rows carry it (the README's headline reads it)
    claims = pd.read_csv(tables["claims.csv"]).assign(rules=rules_label(args.was))
    claims.to_csv(args.out / "claims.csv", index=False)
    (args.out / "claims.md").write_text(markdown(derived[T.claims], preface=remade_preface(args.was)))
    prov.to_csv(args.out / "provenance.csv", index=False)
    shown = prov.assign(outputs_sha256=prov["outputs_sha256"].str[:16] + "...")
    (args.out / "provenance.md").write_text(shown.to_markdown(index=False) + "\n")
    save_samples(samples, args.out / "claims_samples.npz")
    episodes.to_csv(args.out / "episodes.csv.gz", index=False, compression={"method": "gzip", "mtime": 0})
    read |= {str(p.relative_to(paths.root)): _sha256(p) for p in [*pngs.values(), *tables.values()]}
    record = {"variant": f"{scale.scale}/{args.variant_dir.name}", "commit": commit, "dirty": dirty,
              "command": [Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])],
              "rules": rules_label(args.was),
              "runs": len(prov), "read": read,
              "written": {n: _sha256(args.out / n) for n in names if n != "published.json"}}
    (args.out / "published.json").write_text(json.dumps(record, indent=1) + "\n")
    print(f"published {len(prov)} runs of {args.variant_dir} to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
