"""The stacked backends' runs (vectorized and jax): a seed's bits do not depend on its batch,
the training log, the run folder evaluation reads, and resume after an interruption or a kill."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from conftest import kill_at_first_checkpoint, tiny, train_interrupted
from guardrl.backends.common import TRAIN_LOG_COLUMNS
from guardrl.run_folder import latest_checkpoint, snapshot_path
from guardrl.config_loader import from_dict
from guardrl.train import train_seeds

#: jax's tests compile its loop once per batch size (1, 2, 3 seeds here), a few seconds each.
STACKED = ("vectorized", "jax")


def weights(path):
    return torch.load(path, weights_only=True)["state_dict"]


def assert_same_runs(a, b, cfg) -> None:
    """Two run folders hold the same snapshots, bit for bit, and the same training log."""
    for step in cfg.snapshot_steps():
        wa, wb = weights(snapshot_path(a, step)), weights(snapshot_path(b, step))
        assert wa.keys() == wb.keys()
        for key in wa:
            assert torch.equal(wa[key], wb[key]), f"{a} vs {b}, step {step}: {key} differs"
    pd.testing.assert_frame_equal(pd.read_csv(a / "train_log.csv"), pd.read_csv(b / "train_log.csv"))


@pytest.fixture(scope="module", params=STACKED)
def name(request):
    return request.param


@pytest.fixture(scope="module")
def cfg(name):
    return from_dict(tiny(name))


_REFERENCES: dict[str, list] = {}


def reference_runs(name: str, tmp_path_factory) -> list:
    """Seeds 0, 1, 2 of cbf_decay on backend ``name``, uninterrupted, in one batch (trained once)."""
    if name not in _REFERENCES:
        root = tmp_path_factory.mktemp(name)
        _REFERENCES[name] = train_seeds(from_dict(tiny(name)), "cbf_decay", [0, 1, 2],
                                        [root / f"seed{s}" for s in (0, 1, 2)], progress=False)
    return _REFERENCES[name]


@pytest.fixture(scope="module")
def reference(name, tmp_path_factory):
    return reference_runs(name, tmp_path_factory)


def test_a_seed_does_not_depend_on_its_batch(reference, cfg, tmp_path):
    """Seed 1 trained alone gives the bits it gave in a batch of three (so a rerun of the same
    seed gives the same numbers whatever it is batched with)."""
    alone = train_seeds(cfg, "cbf_decay", [1], [tmp_path / "seed1"], progress=False)[0]
    assert_same_runs(reference[1], alone, cfg)
    a, b = weights(snapshot_path(reference[0], 1000)), weights(snapshot_path(reference[1], 1000))
    assert any(not torch.equal(a[k], b[k]) for k in a)  # and seeds differ


def test_training_log(reference):
    log = pd.read_csv(reference[0] / "train_log.csv")
    assert tuple(log.columns) == TRAIN_LOG_COLUMNS and len(log) >= 1000 // 150
    assert log["step"].is_monotonic_increasing and log["step"].max() <= 1000
    assert (log["length"] <= 150).all() and log["length"].sum() <= 1000
    np.testing.assert_array_equal(log["return"], 10 * log["goal_reached"] - 10 * log["collision_steps"])
    assert (log["beta"].diff().dropna() < 0).all() and log["beta"].between(0, 1).all()  # cbf_decay's beta falls
    assert (log["shaped_return"] == log["return"]).all()  # cbf_decay shapes nothing


def test_run_folder_is_what_evaluation_reads(reference, cfg, name):
    from guardrl.evaluate import evaluate_run

    rec = yaml.safe_load((reference[2] / "run.yaml").read_text())
    assert rec["seed"] == 2 and rec["train"]["backend"] == name and "seeds_per_job" not in rec["train"]
    assert json.loads((reference[2] / "done.json").read_text())["steps"] == 1000
    assert latest_checkpoint(reference[2]) is None
    table = evaluate_run(reference[2], cfg, progress=False)
    assert len(table) == 5 * 2 * 3 and (table.query("mode == 'with_cbf'")["collision_steps"] == 0).all()


def test_interrupted_then_uneven_checkpoints_resume_exactly(reference, cfg, name, tmp_path, monkeypatch):
    """Stopped after step 600; then seed 1's checkpoint is lost, so seeds 0 and 2 resume at 600
    and seed 1 restarts from 0 alone until it catches up: all end as the uninterrupted run."""
    dirs = [tmp_path / f"seed{s}" for s in (0, 1, 2)]
    assert cfg.train.backend == name
    train_interrupted(cfg, "cbf_decay", [0, 1, 2], dirs, monkeypatch, after=600)
    assert all(latest_checkpoint(d) is not None for d in dirs) and not snapshot_path(dirs[0], 800).exists()
    shutil.rmtree(latest_checkpoint(dirs[1]))
    train_seeds(cfg, "cbf_decay", [0, 1, 2], dirs, progress=False)
    for a, b in zip(reference, dirs):
        assert_same_runs(a, b, cfg)


@pytest.mark.parametrize("name, sig", [pytest.param("vectorized", 9, marks=pytest.mark.slow),
                                       pytest.param("vectorized", 15, marks=pytest.mark.slow),
                                       pytest.param("jax", 9, marks=pytest.mark.slow)])  # jax: 2 processes compile
def test_killed_job_resumes_to_the_same_snapshots(name, sig, tmp_path, tmp_path_factory):
    """SIGKILL (or SIGTERM) at the first checkpoint of a `guardrl train` process, then the same
    command again: the uninterrupted run's snapshots and training logs, bit for bit."""
    reference = reference_runs(name, tmp_path_factory)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(tiny(name)))
    out = tmp_path / "runs" / "seed{seed}"
    cmd = [sys.executable, "-m", "guardrl.cli", "train", "--method", "cbf_decay", "--seed", "0", "1", "2",
           "--config", str(config), "--out", str(out), "--quiet"]
    first = tmp_path / "runs" / "seed0"
    kill_at_first_checkpoint(cmd, first, sig)
    assert not snapshot_path(first, 1000).exists()
    subprocess.run(cmd, check=True, timeout=300)
    cfg = from_dict(tiny(name))
    for s, ref in zip((0, 1, 2), reference):
        assert_same_runs(ref, tmp_path / "runs" / f"seed{s}", cfg)
