"""Publish a finished variant's runs under docs/: provenance, curves, value maps, and its budget-sweep rows.

Usage (from the checkout whose results/ hold the variant, e.g. the 1e6 run of issue 29)::

    .venv/bin/python scripts/publish_variant.py results/budget/t1m --out docs/figures/budget \\
        --sweep docs/figures/budget_sweep.csv

Everything is checked before anything is written, and a refusal names what it refused:

- the variant's config is its scale file's (``workflow/config/<scale>.yaml``), and every run
  folder's recorded identity is that config's;
- the run folders are exactly the config's methods x seeds, each finished, each file that
  training wrote matching its ``outputs.json`` (snapshots, log);
- the tables published (``eval_summary.csv``, ``values_<method>.csv``, ``claims.csv``) are what
  this checkout derives from the per-seed tables (``guardrl.analysis.derive``): an edited table is
  refused, naming its first different cell;
- with ``--sweep``, the variant is a declared budget point of a scale whose rows the table holds
  (rows are the scale's and the variant's: another scale's ``base`` is not this one's);
- a file already published (and a variant's rows already in the sweep) is replaced only with
  ``--replace``.

Writes, under ``--out``: ``provenance_<variant>.csv`` and ``.md`` (one row per run: method, seed,
total_steps, backend, seed axis, seeds per job, every commit that trained it in order of its
starts, whether any start was dirty, the kernels' pin, the CPU of each start (in order), the SHA-256
of its ``outputs.json``);
``rew_ep_length_<variant>.png``, ``value_func_<variant>.png``, ``traj_<variant>.png`` (the seed-0 policies'
trajectories w/o CBF, sim and "real", F8's table) and ``claims_seeds_<variant>.png`` (the seeds behind each
verdict); ``claims_samples_<variant>.npz``
(the rules' samples, which ``scripts/rejudge.py`` re-judges without a rerun); ``claims_<variant>.md`` (the
claims table; with ``--was``, headed "re-judged after the fact"); ``published_<variant>.json``
(this checkout's commit and whether it was dirty, untracked files included: the code that checked
and judged the tables; the command; the SHA-256 of every per-seed table read and every file
written). With ``--sweep``, the variant's rows of the budget-sweep table, marked with the claims
rules that judged them (``rules``); ``--was ROUND`` where the variant's rows were first published
under an earlier round (its runs re-made): the rows then say "re-judged after the fact".
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any, NamedTuple

import pandas as pd
import yaml

from guardrl.analysis.claims import RULES  # the claims rules this checkout judges with

ROOT = Path(__file__).resolve().parents[1]

#: What a variant's publication writes under ``--out``, by kind (the figures drawn from the checked
#: tables, their PDFs removed: docs/ publishes PNGs).
PUBLISHED = (("provenance", "provenance_{variant}.csv"), ("provenance_md", "provenance_{variant}.md"),
           ("rew_ep_length", "rew_ep_length_{variant}.png"), ("value_func", "value_func_{variant}.png"),
           ("traj", "traj_{variant}.png"), ("claims_seeds", "claims_seeds_{variant}.png"),
           ("claims_samples", "claims_samples_{variant}.npz"), ("claims", "claims_{variant}.md"),
           ("published", "published_{variant}.json"))


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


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
        cpus = list(dict.fromkeys(s.get("kernels", {}).get("cpu", "unknown") for s in starts))
        train = cfg["train"]
        rows.append({"method": cfg["method"], "seed": int(cfg["seed"]), "total_steps": int(train["total_steps"]),
                     "backend": train["backend"], "seed_axis": train.get("seed_axis", "map"),
                     "seeds_per_job": train.get("seeds_per_job", _job_size(starts)), "starts": len(starts),
                     "commits": " -> ".join(commits), "dirty": any(s.get("git_dirty") for s in starts),
                     "kernels_pinned": all(s.get("kernels", {}).get("pinned") for s in starts),
                     "cpu": " -> ".join(cpus),
                     "outputs_sha256": _sha256(manifest)})
    if not rows:
        raise SystemExit(f"no run folders under {variant_dir / 'runs'}")
    return pd.DataFrame(rows).sort_values(["method", "seed"], ignore_index=True)


def scale_config(variant_dir: Path, configs: Path = ROOT / "workflow" / "config"):
    """The scale's config (``results/<scale>/<variant>``: its file under ``configs``), refused where
    there is none or the variant is not one of its variants."""
    from guardrl.config import ConfigError
    from guardrl.config_loader import load_config

    scale_file = configs / f"{variant_dir.parent.name}.yaml"
    if not scale_file.exists():
        raise SystemExit(f"{variant_dir}: no scale file {scale_file} for it")
    scale = load_config(scale_file)
    if variant_dir.name not in scale.variant_names():
        raise SystemExit(f"{variant_dir}: {scale_file.name} has no variant {variant_dir.name!r} "
                         f"({', '.join(scale.variant_names())})")
    try:
        scale.variant(variant_dir.name)
    except ConfigError as err:
        raise SystemExit(f"{scale_file.name}: {err}") from None
    return scale


def variant_config(variant_dir: Path, configs: Path = ROOT / "workflow" / "config"):
    """The variant's config, from its scale's file (``results/<scale>/<variant>``): the heatmap
    steps, the value grid and the lengths the figures draw are the scale's, not the defaults. A run
    folder that this config would not train (the scale file changed since) is refused, naming it."""
    from guardrl.run_folder import DamagedRun
    from guardrl.config import ConfigError
    from guardrl.evaluate import read_run

    cfg = scale_config(variant_dir, configs).variant(variant_dir.name)
    for run in sorted(variant_dir.glob("runs/*/seed*")):
        try:
            read_run(run, cfg)  # the check evaluation makes: the recorded identity is this config's
        except (ConfigError, DamagedRun) as err:
            raise SystemExit(f"{variant_dir.parent.name}.yaml's {variant_dir.name}: {err}") from None
    return cfg


class _Paths:
    """The variant's files in the layout (``guardrl.layout``), each stage's from the variant that owns it."""

    def __init__(self, variant_dir: Path, scale) -> None:
        from guardrl.identity import owner
        from guardrl.layout import Layout

        where = variant_dir.resolve()
        self.root = where.parents[2]
        if where.parent.name != scale.scale or where.parents[1].name != "results":
            raise SystemExit(f"{variant_dir}: not a folder results/{scale.scale}/<variant> of the layout")
        self.layout, self.variant = Layout(scale.scale), variant_dir.name
        configs = {v: scale.variant(v) for v in scale.variant_names()}
        self.owner = {stage: owner(configs, stage, self.variant) for stage in ("train", "evaluate", "values")}

    @property
    def runs(self) -> Path:
        """The folder of the run folders: the training owner's ``runs/``."""
        return self.root / self.layout.variant(self.owner["train"]) / "runs"

    def __call__(self, what: str, *args) -> Path:
        stage = {"run_dir": "train", "eval_csv": "evaluate", "values_csv": "values"}.get(what)
        variant = self.owner[stage] if stage else self.variant
        return self.root / getattr(self.layout, what)(variant, *args)


def check_runs(paths: _Paths, cfg) -> list[Path]:
    """The config's run folders: exactly its methods x seeds, each finished and matching its manifest."""
    from guardrl.run_folder import OUTPUTS_MANIFEST, DamagedRun, verify_outputs

    wanted = [paths("run_dir", m, s) for m in cfg.methods for s in cfg.seeds]
    extra = sorted(set(paths.runs.glob("*/seed*")) - set(wanted))
    if extra:
        raise SystemExit(f"{extra[0]} is not a run of the config's methods and seeds ({list(cfg.methods)}, "
                         f"{list(cfg.seeds)}): move it aside (guardrl supersede) before publishing")
    for run in wanted:
        if not run.is_dir():
            raise SystemExit(f"{run} is missing: the tables are made from every run of the config's methods and seeds")
        if not (run / OUTPUTS_MANIFEST).exists():
            raise SystemExit(f"{run} has no {OUTPUTS_MANIFEST}: the run is not finished")
        try:
            verify_outputs(run)
        except DamagedRun as err:
            raise SystemExit(str(err)) from None
    return wanted


def compare_tables(paths: _Paths, derived: dict[str, pd.DataFrame], source: str) -> None:
    """Refuse where a table of the variant's ``tables/`` is missing or is not what this checkout
    derives from ``source``, naming its first difference."""
    from guardrl.analysis.derive import first_difference

    for name, table in derived.items():
        written = paths("table", name)
        if not written.exists():
            raise SystemExit(f"{written} is missing: make it first (snakemake ... {written.relative_to(paths.root)})")
        problem = first_difference(written, table)
        if problem:
            raise SystemExit(f"{written} is not what {source} give in this checkout: {problem}; "
                             f"re-make it (snakemake --forcerun ... {written.relative_to(paths.root)}) or find who edited it")


def check_tables(paths: _Paths, cfg) -> tuple[dict[str, pd.DataFrame], dict[str, str], dict]:
    """The tables publishing reads, re-derived here from the per-seed tables and compared with the
    workflow's (``tables/``): ({table name: derived table}, {per-seed table: SHA-256}, the claims
    rules' samples). An edited (or stale) table is refused, naming its first difference."""
    from guardrl.analysis.derive import claims_table, eval_tables, value_table
    from guardrl.layout import T
    from guardrl.stages import CLAIMS_VALUE_METHODS

    cells = [(m, s) for m in cfg.methods for s in cfg.seeds]
    episodes = [paths("eval_csv", m, s) for m, s in cells]
    # the value maps the claims read (and the published maps draw): a variant other than a scale's base
    # makes no others
    values = {m: [paths("values_csv", m, s) for s in cfg.seeds] for m in cfg.methods if m in CLAIMS_VALUE_METHODS}
    read = episodes + [p for ps in values.values() for p in ps]
    for path in read:
        if not path.exists():
            raise SystemExit(f"{path} is missing: publishing derives the tables from every per-seed table")
    derived = {T.eval_summary: eval_tables(episodes)[1]}
    derived |= {T.values.format(method=m): value_table(ps) for m, ps in values.items()}
    traj = paths("table", T.traj_without_cbf)
    claim_values = [p for ps in values.values() for p in ps]
    derived[T.claims], samples = claims_table(episodes, claim_values, traj, cfg.train.total_steps)
    compare_tables(paths, derived, "its per-seed tables")
    digests = {str(p.relative_to(paths.root)): _sha256(p) for p in [*read, traj]}
    return derived, digests, samples


def rules_label(was: str | None = None) -> str:
    """The ``rules`` column of a sweep row: the round that judged it, and, for a run first published
    under an earlier round (``was``), that it was re-judged after the fact."""
    return RULES if not was else f"{RULES}, re-judged after the fact (first published under {was})"


def remade_preface(was: str | None) -> str:
    """The line above a claims table of re-made runs first published under an earlier round (``was``):
    that it was re-judged after the fact; none where ``was`` is None."""
    return "" if not was else (
        f"Judged by the rules of {RULES} (`docs/paper-to-code.md`), **re-judged after the fact**: these runs' "
        f"protocol was first published under {was}, before these rules were fixed; its runs re-made and judged again.")


def sweep_rows(sweep: Path, scale, variant: str, claims: pd.DataFrame, total_steps: int,
               replace: bool, was: str | None = None) -> pd.DataFrame:
    """The budget-sweep table with the variant's rows put in (keyed by scale and variant), marked
    with :func:`rules_label`."""
    from guardrl.analysis.claims import budget_sweep

    if variant not in scale.budgets:
        raise SystemExit(f"--sweep: {variant!r} is not a budget point of scale {scale.scale!r} "
                         f"(its budgets: {list(scale.budgets)})")
    old = pd.read_csv(sweep)
    if "rules" not in old:
        old["rules"] = "round one"
    if "scale" not in old:
        raise SystemExit(f"{sweep} has no scale column: its rows cannot be told from another scale's")
    scales = set(old["scale"])
    if scales and scales != {scale.scale}:
        raise SystemExit(f"{sweep} holds the budget sweep of scale {', '.join(sorted(scales))}; "
                         f"{scale.scale}/{variant} is another scale's: publish it to its own table")
    mine = old["variant"] == variant
    if mine.any() and not replace:
        raise SystemExit(f"{sweep} already has {int(mine.sum())} rows of {scale.scale}/{variant}: pass --replace "
                         "to put this run's in their place")
    new = budget_sweep({variant: claims}, {variant: total_steps})
    new["rules"] = rules_label(was)
    new.insert(0, "scale", scale.scale)
    out = pd.concat([old[~mine], new], ignore_index=True)
    return out.sort_values(["total_steps", "id"], kind="stable", ignore_index=True)


def write_sweep(table: pd.DataFrame, sweep: Path, scale_name: str) -> list[Path]:
    """Write the budget-sweep table and its figure (the PNG: docs/ publishes no PDFs); the files written."""
    from guardrl.plots import budget_sweep as budget_fig

    table.to_csv(sweep, index=False)
    budget_fig.plot(table, sweep.with_suffix(".pdf"), scale=scale_name)
    sweep.with_suffix(".pdf").unlink(missing_ok=True)
    return [sweep, sweep.with_suffix(".png")]


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variant_dir", type=Path, help="results/<scale>/<variant>")
    ap.add_argument("--out", type=Path, required=True, help="folder under docs/ for the published files")
    ap.add_argument("--sweep", type=Path, help="the published budget-sweep table to put the variant's rows in")
    ap.add_argument("--replace", action="store_true", help="replace files (and sweep rows) already published")
    ap.add_argument("--was", help="the round of the rules the variant's rows were first published under, where "
                    "they were (its runs re-made): the rows say they were re-judged after the fact")
    ap.add_argument("--configs", type=Path, default=ROOT / "workflow" / "config",
                    help="the scale files' folder (default: this checkout's workflow/config)")
    return ap


class Prepared(NamedTuple):
    """A variant checked for publishing: everything :func:`write` writes, nothing written yet."""

    args: argparse.Namespace
    command: list[str]
    scale: Any
    cfg: Any
    prov: pd.DataFrame
    derived: dict[str, pd.DataFrame]
    read: dict[str, str]
    samples: dict
    sweep: pd.DataFrame | None
    traj: Path
    files: dict[str, Path]
    commit: str | None
    dirty: bool | None


def prepare(argv: list[str] | None = None) -> Prepared:
    """Every check, before anything is written (a refusal exits naming what it refused)."""
    args = parser().parse_args(argv)
    variant_dir, name = args.variant_dir, args.variant_dir.name
    from guardrl.layout import T
    from guardrl.run_folder import git_state

    scale = scale_config(variant_dir, args.configs)
    cfg = variant_config(variant_dir, args.configs)
    paths = _Paths(variant_dir, scale)
    check_runs(paths, cfg)
    prov = provenance(paths.runs.parent)
    derived, read, samples = check_tables(paths, cfg)
    sweep = (sweep_rows(args.sweep, scale, name, derived[T.claims], cfg.train.total_steps, args.replace,
                        was=args.was)
             if args.sweep else None)
    files = {kind: args.out / pattern.format(variant=name) for kind, pattern in PUBLISHED}
    there = [f for f in files.values() if f.exists()]
    if there and not args.replace:
        raise SystemExit(f"{there[0]} is published already ({len(there)} of the files): pass --replace to replace them")
    commit, dirty = git_state(ROOT)  # the code that checked and judged, before this run's own files dirty the tree
    command = [Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]
    traj = paths("table", T.traj_without_cbf)  # F8's table, its digest in `read`
    return Prepared(args, command, scale, cfg, prov, derived, read, samples, sweep, traj, files, commit, dirty)


def write(p: Prepared) -> None:
    """Write what :func:`prepare` checked."""
    from guardrl.analysis.claims import markdown, per_seed_table, save_samples
    from guardrl.layout import T
    from guardrl.plots import claims_seeds, rew_ep_length, traj, value_func

    args, cfg, files, name = p.args, p.cfg, p.files, p.args.variant_dir.name
    env, label = cfg.env, f"{p.scale.scale}/{name}"
    pdf = {kind: path.with_suffix(".pdf") for kind, path in files.items() if path.suffix == ".png"}
    args.out.mkdir(parents=True, exist_ok=True)
    p.prov.to_csv(files["provenance"], index=False)
    shown = p.prov.assign(outputs_sha256=p.prov["outputs_sha256"].str[:16] + "...")
    files["provenance_md"].write_text(shown.to_markdown(index=False) + "\n")
    rew_ep_length.plot(p.derived[T.eval_summary], pdf["rew_ep_length"], scale=label)
    values = pd.concat([t for n, t in p.derived.items() if n.startswith("values_")], ignore_index=True)
    steps = cfg.value_steps()  # the heatmap steps (values.fractions of T), as the claims read them
    value_func.plot(values, value_func.panel_list(["cbf_decay", "cbf_filter"], steps, "paper"),
                    pdf["value_func"], goal=cfg.values.goal, obstacle=cfg.values.obstacle,
                    obstacle_radius=env.obstacle_radius, goal_radius=env.goal_radius,
                    half=env.arena_half_size, total_steps=cfg.train.total_steps, scale=label, columns=3)
    traj.draw([str(p.traj)], pdf["traj"], cfg, scale=label)
    claims_seeds.plot(per_seed_table(p.samples), p.derived[T.claims], pdf["claims_seeds"], scale=label)
    save_samples(p.samples, files["claims_samples"])  # what the verdicts were computed from: a later round re-judges it
    files["claims"].write_text(markdown(p.derived[T.claims], preface=remade_preface(args.was)))
    written = [f for kind, f in files.items() if kind != "published"]
    if p.sweep is not None:
        written += write_sweep(p.sweep, args.sweep, p.scale.scale)
    for path in pdf.values():
        path.unlink(missing_ok=True)  # docs/ publishes the PNGs (the PDFs are the workflow's figures/)
    record = {"variant": label, "commit": p.commit, "dirty": p.dirty, "command": p.command,
              "rules": rules_label(args.was), "runs": len(p.prov), "read": p.read,
              "written": {str(f): _sha256(f) for f in written if f.exists()}}
    files["published"].write_text(json.dumps(record, indent=1) + "\n")
    print(f"published {len(p.prov)} runs of {args.variant_dir} to {args.out}")


def main(argv: list[str] | None = None) -> int:
    write(prepare(argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
