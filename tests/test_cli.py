from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

from guardrl.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def test_help_lists_every_command(capsys):
    parser = build_parser()
    text = parser.format_help()
    for command in ("train", "evaluate", "values", "demo"):
        assert command in text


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
    assert "train" in res.stdout and "40" in res.stdout
