"""Where every output lives: the results layout, built and parsed here and nowhere else.

    results/<scale>/                        a scale: tables/, logs/, benchmarks/ about all its variants
    results/<scale>/<variant>/              one variant (``base``: the scale's own config)
        runs/<method>/seed<seed>/           a training run (guardrl.run_folder)
        eval/<method>/seed<seed>.csv        its evaluation
        values/<method>/seed<seed>.csv      its critic value maps
        policies/<method>/seed<seed>.npz    its exported final policy (.pt: TorchScript)
        trajectories/<mode>/<method>.csv    the trajectory figure's runs
        tables/<name>                       the variant's tables (:data:`VARIANT_TABLES`)
        logs/, benchmarks/                  its jobs' logs and Snakemake benchmarks
    results/<scale>/superseded/...          run folders moved aside (never deleted)
    figures/ (the default scale), figures/<scale>/ (another)
    recordings/<scale>/                     robot recordings (inputs, not outputs)

``workflow/rules/common.smk`` builds every rule's paths through :class:`Layout`; the CLI, the
supersede command and CI's checks read paths back through :func:`parse_run_dir` and
:func:`scale_of`. Paths are built only from their parts: no timestamps, no counters.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DEFAULT_SCALE", "DONE", "SCALE_FOLDERS", "SUPERSEDED", "T", "VARIANT_TABLES", "Layout", "parse_run_dir", "scale_file", "scale_of", "superseded"]

#: The scale the workflow runs when none is named; its figures go to figures/, others' to figures/<scale>/.
DEFAULT_SCALE = "laptop"


@dataclass(frozen=True)
class _Tables:
    """Every table's file name: a variant's (under ``<variant>/tables/``) or a scale's (under
    ``results/<scale>/tables/``: ablation, budget_sweep, claims_by_variant); ``{method}`` and
    ``{mode}`` are filled per method and deployment mode (``with_cbf``, ``without_cbf``)."""

    eval_runs: str = "eval_runs.csv"
    eval_summary: str = "eval_summary.csv"
    final_summary: str = "final_summary.csv"
    final_summary_md: str = "final_summary.md"
    claims: str = "claims.csv"
    claims_md: str = "claims.md"
    claims_seeds: str = "claims_seeds.csv"
    claims_samples: str = "claims_samples.npz"
    claims_along_run: str = "claims_along_run.csv"
    reporting: str = "reporting.csv"
    reporting_md: str = "reporting.md"
    profiles: str = "profiles.csv"
    front_page: str = "front_page.csv"
    traj_robot: str = "traj_robot.csv"
    robot_gap: str = "robot_gap.csv"
    robot_gap_md: str = "robot_gap.md"
    sim2real_gap: str = "sim2real_gap.csv"
    sim2real_gap_md: str = "sim2real_gap.md"
    traj_with_cbf: str = "traj_with_cbf.csv"
    traj_without_cbf: str = "traj_without_cbf.csv"
    traj: str = "traj_{mode}.csv"
    values: str = "values_{method}.csv"
    ablation: str = "ablation.csv"
    ablation_md: str = "ablation.md"
    budget_sweep: str = "budget_sweep.csv"
    claims_by_variant: str = "claims_by_variant.md"


#: The tables' file names (:class:`_Tables`): rules, figures and checks name a table through it.
T = _Tables()

#: The tables every variant of a scale gets, under ``<variant dir>/tables/``.
VARIANT_TABLES = (T.eval_runs, T.eval_summary, T.final_summary, T.final_summary_md, T.sim2real_gap, T.sim2real_gap_md,
                  T.claims, T.claims_md, T.claims_along_run, T.reporting, T.reporting_md, T.profiles)

#: The file a finished training run writes last (the train rule's output; :func:`guardrl.train` writes it).
DONE = "done.json"

#: The folder, under a scale's results, that run folders are moved aside into.
SUPERSEDED = "superseded"

#: The scale-level folders beside its variants' folders in ``results/<scale>/`` (no variant may take their names).
SCALE_FOLDERS = ("tables", "logs", "benchmarks", SUPERSEDED)

_RUN = re.compile(r"^(?:.*/)?results/(?P<scale>[^/]+)/(?P<variant>[^/]+)/runs/(?P<method>[^/]+)/seed(?P<seed>\d+)/?$")


@dataclass(frozen=True)
class Layout:
    """The paths of one scale. ``variant=None`` in :meth:`log` and :meth:`bench`: a scale-level job."""

    scale: str

    @property
    def results(self) -> str:
        return f"results/{self.scale}"

    @property
    def figures(self) -> str:
        return "figures" if self.scale == DEFAULT_SCALE else f"figures/{self.scale}"

    @property
    def recordings(self) -> str:
        return f"recordings/{self.scale}"

    def variant(self, variant: str) -> str:
        return f"{self.results}/{variant}"

    def run_dir(self, variant: str, method: str, seed: int | str) -> str:
        return f"{self.variant(variant)}/runs/{method}/seed{seed}"

    def done_file(self, variant: str, method: str, seed: int | str) -> str:
        return f"{self.run_dir(variant, method, seed)}/{DONE}"

    def eval_csv(self, variant: str, method: str, seed: int | str) -> str:
        return f"{self.variant(variant)}/eval/{method}/seed{seed}.csv"

    def values_csv(self, variant: str, method: str, seed: int | str) -> str:
        return f"{self.variant(variant)}/values/{method}/seed{seed}.csv"

    def policy_file(self, variant: str, method: str, seed: int | str, ext: str = "npz") -> str:
        return f"{self.variant(variant)}/policies/{method}/seed{seed}.{ext}"

    def trajectory_csv(self, variant: str, mode: str, method: str) -> str:
        return f"{self.variant(variant)}/trajectories/{mode}/{method}.csv"

    def table(self, variant: str, name: str) -> str:
        return f"{self.variant(variant)}/tables/{name}"

    def scale_table(self, name: str) -> str:
        return f"{self.results}/tables/{name}"

    def log(self, variant: str | None, name: str) -> str:
        return f"{self.variant(variant) if variant else self.results}/logs/{name}.log"

    def bench(self, variant: str | None, name: str) -> str:
        return f"{self.variant(variant) if variant else self.results}/benchmarks/{name}.tsv"

    def bench_files(self, root: str | Path | None = None) -> list[tuple[str, Path]]:
        """Every benchmark file of the scale (under ``root``, the scale's results by default), with
        the rule's name it was written for (its first folder under ``benchmarks/``)."""
        root = Path(root if root is not None else self.results)
        found = sorted(root.glob("benchmarks/**/*.tsv")) + sorted(root.glob("*/benchmarks/**/*.tsv"))
        out = []
        for tsv in found:
            parts = tsv.relative_to(root).parts
            out.append((parts[parts.index("benchmarks") + 1].removesuffix(".tsv"), tsv))
        return out

    def figure(self, name: str, ext: str = "pdf") -> str:
        return f"{self.figures}/{name}.{ext}"


def scale_file(scale: str, root: str | Path = ".") -> Path:
    """A scale's config file in a checkout: ``<root>/workflow/config/<scale>.yaml``."""
    return Path(root) / "workflow" / "config" / f"{scale}.yaml"


def parse_run_dir(path: str | Path) -> dict[str, str | int] | None:
    """``{scale, variant, method, seed}`` of a run folder laid out as :meth:`Layout.run_dir` builds it, else None."""
    m = _RUN.match(Path(path).as_posix())
    if not m or m["variant"] == SUPERSEDED:
        return None
    return {"scale": m["scale"], "variant": m["variant"], "method": m["method"], "seed": int(m["seed"])}


def _results_index(path: str | Path) -> int | None:
    """Where ``results/<scale>`` starts in a path's parts (the last ``results`` with a part after
    it): relative, absolute or through ``..`` alike."""
    parts = Path(path).parts
    found = [i for i, p in enumerate(parts[:-1]) if p == "results"]
    return found[-1] if found else None


def scale_of(path: str | Path) -> str | None:
    """The scale of a path under ``results/<scale>/`` (``results/...``, ``/abs/results/...`` or
    ``../results/...``), else None."""
    i = _results_index(path)
    return Path(path).parts[i + 1] if i is not None else None


def superseded(run: str | Path) -> Path:
    """Where a run folder is moved aside to: ``results/<scale>/X`` -> ``results/<scale>/superseded/X``,
    with the path given relative, absolute or through ``..`` (elsewhere: ``<parent>/superseded/<name>``)."""
    run = Path(run)
    parts = run.parts
    i = _results_index(run)
    if i is not None and len(parts) > i + 2:
        return Path(*parts[:i + 2], SUPERSEDED, *parts[i + 2:])
    return run.parent / SUPERSEDED / run.name
