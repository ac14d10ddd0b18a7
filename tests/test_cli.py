from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from guardrl.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


#: The commands of ``guardrl`` (docs/internals.md's module table names them).
COMMANDS = {"train", "evaluate", "values", "demo", "sim-limo", "supersede", "docs"}


def test_help_lists_every_command(capsys):
    """Every command is a subcommand with a help line of its own, and the help lists each."""
    import argparse

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert set(sub.choices) == COMMANDS
    helps = {a.dest: a.help for a in sub._choices_actions}
    text = parser.format_help()
    for command in COMMANDS:
        assert helps.get(command), f"{command} has no help line"
        assert re.search(rf"^\s+{re.escape(command)}\s+\S", text, re.M), f"{command} is not listed with its help"


def test_console_script_runs():
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "evaluate" in res.stdout


def test_demo_draws_the_filter_keeping_the_steering_policy_out(tmp_path):
    out, table = tmp_path / "demo.pdf", tmp_path / "demo.csv"
    assert main(["demo", "--out", str(out), "--table", str(table), "--episodes", "4", "--steps", "150"]) == 0
    assert out.read_bytes().startswith(b"%PDF") and out.with_suffix(".png").exists()
    rows = pd.read_csv(table)
    hits = rows.groupby("mode")["in_collision"].any()
    assert hits["without_cbf"] and not hits["with_cbf"]


def test_slurm_profile_dry_run_at_paper_scale():
    res = subprocess.run([sys.executable, "-m", "snakemake", "--profile", "workflow/profiles/slurm", "-n", "--nolock",
                          "--forceall", "--quiet", "rules", "--config", "scale=paper"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    counts = {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", res.stdout, re.M)}
    # the paper scale: 4 methods x 10 seeds on SB3 (one seed a job), each evaluated and mapped
    assert counts.get("train") == 40 and counts.get("evaluate") == 40 and counts.get("values") == 40, counts


#: docs/cluster.md, "The paper's T on a cluster": CBF Decay and CBF Filter at the paper's T (the budget scale trains on jax), through SLURM.
PAPER_T_COMMAND = ["--profile", "workflow/profiles/slurm", "--config", "scale=budget",
                   "--set-resources", "train_seeds0_9:runtime=1500",
                   "--", "results/budget/t5m/tables/claims.md"]


def test_the_paper_t_command_plans_two_training_jobs_of_ten_seeds_at_5e6():
    res = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--nolock", *PAPER_T_COMMAND],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    trains = [block for block in res.stdout.split("\n\n") if "rule train_seeds0_9:" in block]
    assert len(trains) == 2  # cbf_decay and cbf_filter, 10 seeds each
    for block in trains:
        assert "results/budget/t5m/runs/" in block and "seed9/done.json" in block
        assert "runtime=1500" in block  # 25 h, not the planned rate's 198 h (docs/cluster.md)
    counts = {line.split()[0]: int(line.split()[1]) for line in res.stdout.split("Job stats:")[1].splitlines()[3:]
              if len(line.split()) == 2 and line.split()[1].isdigit()}
    assert counts["evaluate"] == 20 and counts["values"] == 20 and counts["total"] == 48


#: docs/cluster.md, "At the paper's network size": the same at [256, 256], a job per seed.
PAPER_T_256_COMMAND = ["--profile", "workflow/profiles/slurm", "--config", "scale=budget",
                       "sac={net_arch: [256, 256]}", "train={seeds_per_job: 1}",
                       "--", "results/budget/t5m/tables/claims.md"]


def test_the_paper_t_command_at_the_papers_networks_plans_a_job_per_seed_asking_more_than_the_measured_time(tmp_path):
    res = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--nolock", "-s", str(ROOT / "Snakefile"),
                          "-d", str(tmp_path), *PAPER_T_256_COMMAND], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    trains = [block for block in res.stdout.split("\n\n") if re.search(r"rule train_seed\d+:", block)]
    assert len(trains) == 20  # 2 methods x 10 seeds, one seed a job
    for block in trains:
        minutes = int(re.search(r"runtime=(\d+)", block)[1])
        assert 13.5 * 60 < minutes < 48 * 60  # above the 13.5 h measured (docs/cluster.md), under two days
    counts = {line.split()[0]: int(line.split()[1]) for line in res.stdout.split("Job stats:")[1].splitlines()[3:]
              if len(line.split()) == 2 and line.split()[1].isdigit()}
    assert counts["evaluate"] == 20 and counts["values"] == 20 and counts["total"] == 66


@pytest.mark.parametrize("argv, said", [
    (["evaluate", "--run", "r", "--out", "{dir}"], "is a folder"),
    (["values", "--run", "r", "--out", "{ro}/sub/v.csv"], "not writable"),
    (["demo", "--out", "{dir}/x.txt"], "must end in .pdf"),
    (["train", "--method", "sac", "--seed", "0", "--out", ""], "empty path"),
    (["train", "--method", "sac", "--seed", "0", "--out", "{file}"], "is a file"),
    (["evaluate", "--run", "r", "--out", "{file}/t.csv"], "is a file, not a folder"),
])
def test_output_paths_are_checked_before_any_work(argv, said, tmp_path, capsys):
    """Issue 33: an existing folder as --out was found after the whole evaluation (a raw
    IsADirectoryError and a <dir>.tmp left), an empty --out trained into the current folder; each
    is now one line from argparse, before anything runs."""
    import os
    import stat

    (tmp_path / "d").mkdir()
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    (tmp_path / "f").write_text("x")
    subs = {"{dir}": str(tmp_path / "d"), "{ro}": str(ro), "{file}": str(tmp_path / "f")}
    args = [a for a in argv]
    for i, a in enumerate(args):
        for k, v in subs.items():
            a = a.replace(k, v)
        args[i] = a
    try:
        if os.geteuid() == 0 and "{ro}" in " ".join(argv):
            pytest.skip("root writes anywhere")
        with pytest.raises(SystemExit) as exit_:
            main(args)
        assert exit_.value.code == 2 and said in capsys.readouterr().err
        assert not list((tmp_path / "d").glob("*.tmp"))
    finally:
        ro.chmod(stat.S_IRWXU)
