"""The Snakemake DAG, by dry run: what each target builds, and config errors at parse time."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def dry_run(*targets: str, config: list[str] = (), configfile: Path | None = None) -> tuple[int, str]:
    cmd = [*SNAKEMAKE, "-n", "--nolock", *targets, "--quiet", "rules"]
    if configfile:
        cmd += ["--configfile", str(configfile)]
    if config:
        cmd += ["--config", *config]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    return res.returncode, res.stdout + res.stderr


def job_counts(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", text, re.M)}


def test_value_func_at_paper_scale_trains_only_what_it_needs():
    rc, out = dry_run("figures/value_func.pdf", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 20 and jobs["values"] == 20
    assert "evaluate" not in jobs and "trajectories" not in jobs


def test_everything_at_paper_scale_trains_forty_runs():
    rc, out = dry_run(config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40


def test_reward_figure_needs_training_and_evaluation():
    rc, out = dry_run("figures/rew_ep_length.pdf", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40 and "values" not in jobs


def test_claims_need_evaluations_value_maps_and_trajectories_but_no_figure():
    rc, out = dry_run("results/paper/tables/claims.md", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40 and jobs["values"] == 20  # F6: Decay and Filter maps
    assert jobs["trajectories"] == 4 and jobs["claims"] == 1  # F8: the w/o CBF trajectories of each method
    assert not any(rule.startswith("fig_") for rule in jobs)


def test_unicycle_figure_trains_nothing():
    rc, out = dry_run("figures/unicycle.pdf", "--forceall", config=["scale=paper"])
    assert rc == 0, out
    assert job_counts(out) == {"fig_unicycle": 1, "total": 1}


def test_laptop_is_the_default_scale():
    rc, out = dry_run("--forceall")
    assert rc == 0, out
    assert "results/laptop/" in subprocess.run([*SNAKEMAKE, "-n", "--nolock", "--forceall"], cwd=ROOT,
                                               capture_output=True, text=True, timeout=300).stdout
    jobs = job_counts(out)
    assert jobs["train_seeds0_9"] == 4 and "train" not in jobs  # vectorized: one job per method
    assert jobs["evaluate"] == 40


@pytest.mark.parametrize("train, rules", [
    ({"backend": "sb3"}, {"train": 40}),
    ({"backend": "vectorized", "seeds_per_job": 5}, {"train_seeds0_4": 4, "train_seeds5_9": 4}),
    ({"backend": "vectorized", "seeds_per_job": 4}, {"train_seeds0_3": 4, "train_seeds4_7": 4, "train_seeds8_9": 4}),
])
def test_backend_decides_the_training_jobs(train, rules, tmp_path):
    override = tmp_path / "backend.yaml"
    override.write_text(yaml.safe_dump({"train": {**yaml.safe_load((ROOT / "workflow/config/laptop.yaml").read_text())
                                                  ["train"], **train}}))
    rc, out = dry_run("--forceall", configfile=override)
    assert rc == 0, out
    jobs = job_counts(out)
    assert {k: v for k, v in jobs.items() if k.startswith("train")} == rules
    assert jobs["evaluate"] == 40


def test_unknown_scale_fails_at_parse_time():
    rc, out = dry_run(config=["scale=huge"])
    assert rc != 0 and "huge" in out and "laptop" in out


@pytest.mark.parametrize(
    "override, named",
    [
        ({"train": {"total_steps": -5}}, "total_steps"),
        ({"trian": {"total_steps": 5}}, "trian"),
        ({"methods": ["sac", "ppo"]}, "ppo"),
        ({"train": {"total_steps": 1000, "eval_every": 300, "checkpoint_every": 300}}, "eval_every"),
    ],
)
def test_bad_config_fails_at_parse_time_naming_it(override, named, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(override))
    rc, out = dry_run(configfile=bad, config=["scale=smoke"])
    assert rc != 0
    assert named in out
    assert "train" not in job_counts(out)
