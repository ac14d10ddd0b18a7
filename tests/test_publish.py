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
