"""What a change touches, made true: in a copy of the workflow, a fifth method, a figure and a
plant with a tunable parameter each take at most two files, and the DAG (``snakemake -n``)
lists the jobs they should: no more, no fewer."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow  # each builds a DAG in a fresh copy (about 10 s each)


def copy_workflow(tmp_path: Path) -> Path:
    """The workflow and its package, copied: the copy's own ``src`` is the one its jobs import."""
    dst = tmp_path / "repo"
    dst.mkdir()
    for part in ("Snakefile", "workflow", "src"):
        src = ROOT / part
        (shutil.copytree(src, dst / part, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
         if src.is_dir() else shutil.copy2(src, dst / part))
    return dst


def dry_run(repo: Path, *args: str) -> dict[str, int]:
    env = {**os.environ, "PYTHONPATH": str(repo / "src")}
    res = subprocess.run([sys.executable, "-m", "snakemake", *args, "-n", "--nolock", "--forceall", "--quiet", "rules"],
                         cwd=repo, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", res.stdout + res.stderr, re.M)}


def append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + text)


def test_a_fifth_method_is_its_registry_row(tmp_path):
    repo = copy_workflow(tmp_path)
    methods = repo / "src/guardrl/methods.py"
    append(methods, '\nREGISTRY["cbf_half"] = MethodSpec("cbf_half", "CBF Half", "tab:purple", weight=0.5)\n')  # the one file
    four = dry_run(repo, "--config", "scale=smoke")
    five = dry_run(repo, "--config", "scale=smoke", "methods=[sac,cbf_filter,cbf_reward,cbf_decay,cbf_half]")
    chunk = next(r for r in five if r.startswith("train_"))
    assert five[chunk] == four[chunk] + 1 == 5  # one training job per method
    assert five["evaluate"] == four["evaluate"] + 2 and five["values"] == four["values"] + 2  # its 2 seeds
    assert five["trajectories"] == four["trajectories"] + 2  # its policy, both deployment modes
    assert {r for r in five if r.startswith("fig_")} == {r for r in four if r.startswith("fig_")}


def test_a_figure_is_its_plot_module_and_its_row(tmp_path):
    repo = copy_workflow(tmp_path)
    (repo / "src/guardrl/plots/return_hist.py").write_text(
        '"""A new figure: the final returns, one histogram per method."""\n\n'
        "def draw(tables, out, cfg=None, scale=None):\n"
        "    import pandas as pd\n\n"
        "    from guardrl.plots.style import plt, save\n\n"
        "    fig, ax = plt.subplots()\n"
        "    pd.read_csv(tables[0]).hist(column='return', ax=ax)\n"
        "    save(fig, out, scale)\n")
    figures = repo / "src/guardrl/figures.py"
    text = figures.read_text().replace(
        "FIGURES: tuple[Figure, ...] = (\n",
        'FIGURES: tuple[Figure, ...] = (\n    Figure("return_hist", "return_hist", ("eval_runs.csv",), "Final returns."),\n')
    figures.write_text(text)  # the second file
    jobs = dry_run(repo, "--config", "scale=smoke")
    assert jobs["fig_return_hist"] == 1
    only = dry_run(repo, "figures/smoke/return_hist.pdf", "--config", "scale=smoke")
    assert only["fig_return_hist"] == 1 and only["aggregate_eval"] == 1 and "values" not in only


def test_a_plant_with_a_parameter_is_its_module_and_its_row_and_its_parameter_reruns_only_the_trajectories(tmp_path):
    repo = copy_workflow(tmp_path)
    (repo / "src/guardrl/robots/slow_turn.py").write_text(
        '"""A plant that turns slower than asked: omega times a gain."""\n\n'
        "from dataclasses import dataclass\n\n"
        "import numpy as np\n\n\n"
        "@dataclass(frozen=True)\n"
        "class SlowTurnParams:\n"
        "    gain: float = 0.8\n"
        '    """Applied omega over commanded omega."""\n'
        "    dt: float = 0.1\n\n\n"
        "class SlowTurn:\n"
        "    def __init__(self, params, seed=None):\n"
        "        self.params = params\n\n"
        "    def reset(self, starts):\n"
        "        self.pose = np.array(starts, dtype=float)\n"
        "        return self.pose\n\n"
        "    def step(self, v, omega):\n"
        "        p, dt = self.pose, self.params.dt\n"
        "        self.pose = np.stack([p[:, 0] + v * np.cos(p[:, 2]) * dt, p[:, 1] + v * np.sin(p[:, 2]) * dt,\n"
        "                              p[:, 2] + self.params.gain * omega * dt], axis=1)\n"
        "        return self.pose\n")
    append(repo / "src/guardrl/plants.py",
           "\n\ndef _slow_turn(cfg, seed):\n"
           "    from guardrl.robots.slow_turn import SlowTurn\n"
           "    from guardrl.rollout import Plant\n\n"
           "    return Plant(SlowTurn(PLANTS['slow_turn'].params_of(cfg), seed))\n\n\n"
           "from guardrl.robots.slow_turn import SlowTurnParams  # noqa: E402\n\n"
           "register_plant(PlantSpec('slow_turn', _slow_turn, params=SlowTurnParams))\n")  # the second file
    variant = tmp_path / "variant.yaml"  # the user's config, not the project's files
    variant.write_text("plant: slow_turn\nplant_params: {gain: 0.8}\n"
                       "variants:\n  slower: {plant_params: {gain: 0.5}}\n  same: {plant_params: {gain: 0.5}}\n")
    jobs = dry_run(repo, "--config", "scale=smoke", "--configfile", str(variant))
    # the variants share base's training, evaluations and value maps; "slower" runs its own
    # trajectories, and "same" (equal to it on the trajectory stage's sections) shares them
    assert next(v for r, v in jobs.items() if r.startswith("train_")) == 4 and jobs["evaluate"] == 8
    assert jobs["values"] == 8 and jobs["trajectories"] == 2 * 8 and jobs["claims"] == 3
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant: slow_turn\nplant_params: {gian: 0.8}\n")
    env = {**os.environ, "PYTHONPATH": str(repo / "src")}
    res = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--config", "scale=smoke", "--configfile", str(bad)],
                         cwd=repo, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode != 0 and "plant_params: ['gian'] are not parameters of plant 'slow_turn'" in res.stdout + res.stderr
