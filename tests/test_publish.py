"""scripts/publish_variant.py: the provenance table of a finished variant's runs."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path

import pytest
import yaml

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "publish_variant.py"
spec = importlib.util.spec_from_file_location("publish_variant", SCRIPT)
publish = importlib.util.module_from_spec(spec)
spec.loader.exec_module(publish)


def _run(root: Path, method: str, seed: int, commits: list[str], finished: bool = True) -> Path:
    run = root / "runs" / method / f"seed{seed}"
    run.mkdir(parents=True)
    (run / "run.yaml").write_text(yaml.safe_dump({"method": method, "seed": seed, "train": {
        "total_steps": 1000, "backend": "jax", "seeds_per_job": 2}}))
    (run / "provenance.json").write_text(json.dumps([{"git_commit": c * 40, "git_dirty": False,
                                                      "kernels": {"pinned": True}} for c in commits]))
    if finished:
        (run / "outputs.json").write_text(json.dumps({"train_log.csv": {"sha256": f"{method}{seed}"}}))
    return run


def test_one_row_per_run_with_its_commits_in_order_and_its_manifests_digest(tmp_path):
    a = _run(tmp_path, "cbf_filter", 1, ["b", "c"])
    _run(tmp_path, "cbf_decay", 0, ["a", "a", "b"])
    table = publish.provenance(tmp_path)
    assert table[["method", "seed"]].values.tolist() == [["cbf_decay", 0], ["cbf_filter", 1]]
    assert table["commits"].tolist() == ["aaaaaaa -> bbbbbbb", "bbbbbbb -> ccccccc"]
    assert table["starts"].tolist() == [3, 2] and table["seed_axis"].tolist() == ["map", "map"]
    assert table["total_steps"].tolist() == [1000, 1000] and table["kernels_pinned"].all()
    assert table["outputs_sha256"].iloc[1] == hashlib.sha256((a / "outputs.json").read_bytes()).hexdigest()


def test_an_unfinished_run_is_refused_naming_it(tmp_path):
    _run(tmp_path, "cbf_decay", 0, ["a"])
    _run(tmp_path, "cbf_decay", 1, ["a"], finished=False)
    with pytest.raises(SystemExit, match="seed1 has no outputs.json"):
        publish.provenance(tmp_path)


def test_the_variants_config_is_its_scales_and_a_run_it_would_not_train_is_refused(tmp_path):
    """The figures read the scale's config (its heatmap steps, checkpoints: not the defaults, which
    refused every budget T but 1e6), and a run folder made by another config is refused."""
    from guardrl.identity import run_identity
    from guardrl.registries import load_config

    configs = tmp_path / "config"
    configs.mkdir()
    (configs / "toy.yaml").write_text(yaml.safe_dump({
        "scale": "toy", "methods": ["cbf_decay"], "seeds": [0],
        "train": {"total_steps": 3000, "eval_every": 300, "checkpoint_every": 600},
        "values": {"fractions": [0.5, 1.0]},
        "variants": {"t6k": {"train": {"total_steps": 6000, "eval_every": 600, "checkpoint_every": 1200}}}}))
    variant = tmp_path / "results" / "toy" / "t6k"
    run = variant / "runs" / "cbf_decay" / "seed0"
    run.mkdir(parents=True)
    wanted = run_identity(load_config(configs / "toy.yaml").variant("t6k"), "cbf_decay", 0)
    (run / "run.yaml").write_text(yaml.safe_dump(wanted))
    cfg = publish.variant_config(variant, configs)
    assert cfg.train.total_steps == 6000 and cfg.value_steps() == [3000, 6000]
    (run / "run.yaml").write_text(yaml.safe_dump({**wanted, "cbf": {**wanted["cbf"], "gamma": 3.0}}))
    with pytest.raises(SystemExit, match=r"toy.yaml's t6k: .*seed0 was trained with another config than this one:\s+cbf.gamma: 3.0"):
        publish.variant_config(variant, configs)
    with pytest.raises(SystemExit, match="no scale file"):
        publish.variant_config(tmp_path / "results" / "other" / "t6k", configs)
