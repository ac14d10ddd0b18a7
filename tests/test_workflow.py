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


def dry_run(*targets: str, config: list[str] = (), configfile: Path | None = None, quiet: bool = True,
            env: dict | None = None, workdir: Path | None = None) -> tuple[int, str]:
    """A dry run of the repository's workflow; ``workdir``: in an empty folder instead of the checkout,
    so that results already made there (a user's finished runs) do not change what is planned."""
    cmd = [*SNAKEMAKE, "-n", "--nolock", *targets, *(["--quiet", "rules"] if quiet else [])]
    if workdir:
        cmd += ["-s", str(ROOT / "Snakefile"), "-d", str(workdir)]
    if configfile:
        cmd += ["--configfile", str(configfile)]
    if config:
        cmd += ["--config", *config]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    return res.returncode, res.stdout + res.stderr


def job_counts(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", text, re.M)}


def test_value_func_at_paper_scale_trains_only_what_it_needs():
    rc, out = dry_run("figures/paper/value_func.pdf", config=["scale=paper"])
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
    rc, out = dry_run("figures/paper/rew_ep_length.pdf", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40 and "values" not in jobs


def test_claims_need_evaluations_value_maps_and_trajectories_but_no_figure():
    rc, out = dry_run("results/paper/base/tables/claims.md", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40 and jobs["values"] == 20  # F6: Decay and Filter maps
    assert jobs["trajectories"] == 4 and jobs["claims"] == 1  # F8: the w/o CBF trajectories of each method
    assert not any(rule.startswith("fig_") for rule in jobs)


def test_performance_profiles_need_the_evaluations_only():
    rc, out = dry_run("figures/paper/performance_profiles.pdf", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train"] == 40 and jobs["evaluate"] == 40 and jobs["reporting"] == 1
    assert "values" not in jobs and "trajectories" not in jobs and "claims" not in jobs


def test_unicycle_figure_trains_nothing():
    rc, out = dry_run("figures/paper/unicycle.pdf", "--forceall", config=["scale=paper"])
    assert rc == 0, out
    assert job_counts(out) == {"fig_unicycle": 1, "total": 1}


def test_laptop_is_the_default_scale():
    rc, out = dry_run("--forceall")
    assert rc == 0, out
    assert "results/laptop/base/" in subprocess.run([*SNAKEMAKE, "-n", "--nolock", "--forceall"], cwd=ROOT,
                                               capture_output=True, text=True, timeout=300).stdout
    jobs = job_counts(out)
    assert jobs["train_seeds0_9"] == 4 and "train" not in jobs  # jax, 10 seeds a job: one job per method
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


def variant_file(tmp_path: Path, variants: dict, **declared) -> Path:
    path = tmp_path / "variants.yaml"
    path.write_text(yaml.safe_dump({"variants": variants, **declared}))
    return path


def test_a_cbf_variant_trains_only_itself_and_an_evaluation_variant_trains_nothing(tmp_path):
    rc, out = dry_run("--forceall", config=["scale=smoke"])
    assert rc == 0, out
    base = job_counts(out)
    variants = {"gamma_3": {"cbf": {"gamma": 3.0}}, "ep5": {"evaluation": {"episodes": 5}}}
    rc, undeclared = dry_run("--forceall", "--quiet", "all", config=["scale=smoke"], quiet=False,
                             configfile=variant_file(tmp_path, variants))
    assert rc == 0 and "ablation_" not in undeclared  # a sweep is declared, never inferred from a variant
    rc, out = dry_run("--forceall", "--quiet", "all", config=["scale=smoke"], quiet=False,
                      configfile=variant_file(tmp_path, variants, sweeps={"cbf.gamma": ["gamma_3"]}))
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train_seeds0_1"] == 2 * base["train_seeds0_1"]  # base and gamma_3, not ep5
    assert jobs["evaluate"] == 3 * base["evaluate"]  # ep5 evaluates base's runs again
    assert jobs["values"] == base["values"] + 4  # gamma_3: its claims maps (Decay, Filter x 2 seeds); ep5 shares
    trains = re.findall(r"output: (results/smoke/[^/]+)/runs/", out)
    assert set(trains) == {"results/smoke/base", "results/smoke/gamma_3"}
    assert "results/smoke/ep5/eval/" in out and "results/smoke/ep5/runs/" not in out
    assert "figures/smoke/ablation_cbf.gamma.pdf" in out and "results/smoke/tables/claims_by_variant.md" in out


@pytest.mark.parametrize("variants, named", [
    ({"x": {"seeds": [0]}}, "seeds"),
    ({"x": {"methods": ["sac"]}}, "methods"),
    ({"x": {"cbf": {"gamma": 1.0}}}, "changes nothing"),
    ({"x": {"cbf": {"gama": 2.0}}}, "gama"),
    ({"tables": {"cbf": {"gamma": 2.0}}}, "reserved"),
])
def test_bad_variant_fails_at_parse_time_naming_it(variants, named, tmp_path):
    rc, out = dry_run(config=["scale=smoke"], configfile=variant_file(tmp_path, variants))
    assert rc != 0 and named in out, out
    assert "train" not in " ".join(job_counts(out))


def test_figures_of_another_scale_live_apart_and_the_default_ones_at_the_top():
    rc, out = dry_run("--forceall", "all", config=["scale=smoke"], quiet=False)
    assert rc == 0, out
    assert "figures/smoke/value_func.pdf" in out and not re.search(r"[ ,]figures/value_func\.pdf", out)
    rc, out = dry_run("figures/value_func.pdf", "--forceall", quiet=False)
    assert rc == 0 and "results/laptop/base/runs/cbf_decay/seed9/done.json" in out, out


def test_a_fifth_method_is_one_registry_entry(tmp_path):
    """A method added to the registry alone (here at interpreter start) is a valid scale method
    that the DAG trains, evaluates and draws like the paper's four."""
    (tmp_path / "sitecustomize.py").write_text(
        "from guardrl.methods import REGISTRY, MethodSpec\n"
        "REGISTRY['cbf_half'] = MethodSpec('cbf_half', 'CBF Half', 'tab:purple', weight=0.5)\n")
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path)}
    override = tmp_path / "methods.yaml"
    override.write_text(yaml.safe_dump({"methods": ["sac", "cbf_filter", "cbf_decay", "cbf_half"]}))
    rc, out = dry_run("--forceall", "all", config=["scale=smoke"], configfile=override, quiet=False, env=env)
    assert rc == 0, out
    assert "results/smoke/base/runs/cbf_half/seed1/done.json" in out
    assert "results/smoke/base/eval/cbf_half/seed0.csv" in out
    rc, out = dry_run(config=["scale=smoke"], configfile=override)  # without the registry entry
    assert rc != 0 and "cbf_half" in out


def test_a_scale_without_decay_builds_what_its_methods_allow(tmp_path):
    override = tmp_path / "methods.yaml"
    override.write_text(yaml.safe_dump({"methods": ["sac"]}))
    rc, out = dry_run("--forceall", "all", config=["scale=smoke"], configfile=override, quiet=False)
    assert rc == 0, out
    assert "figures/smoke/rew_ep_length.pdf" in out and "figures/smoke/value_func.pdf" not in out
    assert "results/smoke/base/tables/claims.md" in out


def test_the_snakefile_finds_its_config_from_any_directory(tmp_path):
    res = subprocess.run([*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-n", "--nolock", "--quiet", "rules",
                          "--config", "scale=smoke"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert job_counts(res.stdout + res.stderr)["train_seeds0_1"] == 4


def test_nested_and_list_config_overrides_work_and_a_bad_one_is_named():
    rc, out = dry_run("--forceall", config=["scale=smoke", "train={total_steps: 2000, eval_every: 400}", "seeds=[0]"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train_seed0"] == 4 and jobs["evaluate"] == 4
    rc, out = dry_run(config=["scale=smoke", "train={total_steps: 400.0}"])
    assert rc != 0 and "--config train=" in out and "total_steps" in out


def test_the_budget_sweep_trains_each_T_and_draws_the_sweep(tmp_path):
    """Each T of the budget scale is its own set of runs (Decay's beta ends at its T), evaluated as
    the laptop scale is; the sweep's figure needs every variant's claims and nothing else's. Planned
    from nothing (an empty folder): a checkout with some T already trained plans fewer jobs."""
    rc, out = dry_run("figures/budget/budget_sweep.pdf", config=["scale=budget"], quiet=False, workdir=tmp_path)
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["train_seeds0_9"] == 12 and jobs["claims"] == 6 and jobs["budget_sweep_table"] == 1  # 6 T x 2 methods
    assert jobs["evaluate"] == 120  # 6 T x 2 methods x 10 seeds
    for variant in ("t30k", "base", "t240k", "t1m", "t5m"):
        assert f"results/budget/{variant}/tables/claims.csv" in out
    assert "fig_rew_ep_length" not in jobs and "claims_along_run" not in jobs
    rc, out = dry_run(config=["scale=laptop"])
    assert rc == 0 and "budget_sweep_table" not in job_counts(out)  # one T: no sweep


def test_robot_figure_reads_recordings_and_the_exported_policies_only():
    rc, out = dry_run("figures/paper/traj_robot.pdf", config=["scale=paper"])
    assert rc == 0, out
    jobs = job_counts(out)
    assert jobs["export"] == 4 and jobs["robot_table"] == 1 and jobs["fig_traj_robot"] == 1
    assert "evaluate" not in jobs and "trajectories" not in jobs
    rc, out = dry_run(config=["scale=paper"])  # not part of `all`: it needs a user's recordings
    assert "robot_table" not in job_counts(out)


@pytest.mark.slow
def test_regrouping_seeds_or_checkpointing_more_often_reruns_nothing_finished(tmp_path):
    """Issue 33 (case 7): ``train={seeds_per_job: 1}`` planned every job again ("Params have changed":
    the seeds and folders a job trained), and a new checkpoint_every refused finished runs. A job's
    params now hold only what decides its numbers; a real (tiny) training run, then dry runs."""
    conf = tmp_path / "tiny.yaml"
    conf.write_text(yaml.safe_dump({"methods": ["sac"], "seeds": [0, 1], "train": {
        "total_steps": 500, "eval_every": 100, "checkpoint_every": 100, "seeds_per_job": 2}}))
    targets = [f"results/smoke/base/runs/sac/seed{s}/done.json" for s in (0, 1)]
    base = [*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "--configfile", str(conf)]
    res = subprocess.run([*base, "-c1", *targets, "--config", "scale=smoke"], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]

    def planned(*config: str) -> str:
        res = subprocess.run([*base, "-n", *targets, "--config", "scale=smoke", *config], capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
        return res.stdout + res.stderr

    assert "Nothing to be done" in planned("train={seeds_per_job: 1}")
    assert "Nothing to be done" in planned("train={checkpoint_every: 500}")
    assert "Nothing to be done" not in planned("train={total_steps: 1000}")  # a number does rerun


def test_the_workflow_is_lint_clean():
    res = subprocess.run([*SNAKEMAKE, "--lint"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "Congratulations, your workflow is in a good condition" in res.stdout + res.stderr, \
        res.stdout + res.stderr


def test_a_job_gets_its_log_benchmark_and_resources_from_the_one_place(tmp_path):
    """``job()`` in common.smk: the rule's name (or its ``each``) gives its log and benchmark; its own
    memory and minutes are kept, its priority too; a figure keeps the profile's defaults."""
    code, out = dry_run("results/smoke/base/eval/cbf_decay/seed0.csv", "figures/smoke/unicycle.pdf",
                        config=["scale=smoke"], quiet=False, workdir=tmp_path)
    assert code == 0, out
    rules = {m[1]: m[2] for m in re.finditer(r"^rule (\w+):\n((?:    .*\n?)*)", out, re.M)}
    ev, fig, train = rules["evaluate"], rules["fig_unicycle"], rules["train_seeds0_1"]
    assert "log: results/smoke/base/logs/evaluate/cbf_decay/seed0.log" in ev
    assert "benchmark: results/smoke/base/benchmarks/evaluate/cbf_decay/seed0.tsv" in ev
    assert "runtime=10, mem_mb=1500" in ev and "priority" not in ev
    assert "log: results/smoke/logs/figures/unicycle.log" in fig and "mem_mb" not in fig
    assert "priority: 1" in train and "mem_mb=1400" in train  # 1000 + 200 a seed
