"""scripts/publish_variant.py: the provenance table of a finished variant's runs."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path

import pytest
import yaml

from conftest import toy_checkout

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
                                                      "kernels": {"pinned": True, "cpu": "Intel Xeon" if c == "c" else
                                                                  "AMD EPYC"}} for c in commits]))
    if finished:
        (run / "outputs.json").write_text(json.dumps({"train_log.csv": {"sha256": f"{method}{seed}"}}))
    return run


def test_one_row_per_run_with_its_commits_in_order_and_its_manifests_digest(tmp_path):
    a = _run(tmp_path, "cbf_filter", 1, ["b", "c"])
    _run(tmp_path, "cbf_decay", 0, ["a", "a", "b"])
    table = publish.provenance(tmp_path)
    assert table[["method", "seed"]].values.tolist() == [["cbf_decay", 0], ["cbf_filter", 1]]
    assert table["commits"].tolist() == ["aaaaaaa -> bbbbbbb", "bbbbbbb -> ccccccc"]
    assert table["cpu"].tolist() == ["AMD EPYC", "AMD EPYC -> Intel Xeon"]  # each start's CPU, in order, once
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
    from guardrl.config_loader import load_config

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


# -- publishing checks everything before it writes anything (issue 45, cases 1, 2, 6, 7) ------------


@pytest.fixture
def toy(tmp_path):
    configs, variant = toy_checkout(tmp_path)
    out = tmp_path / "docs" / "toy"
    return variant, configs, out, ["--out", str(out), "--configs", str(configs)]


def test_a_consistent_variant_is_published_with_its_record_and_only_replaced_when_asked(toy):
    import pandas as pd

    variant, configs, out, args = toy
    sweep = out.parent / "budget_sweep.csv"
    assert publish.main([str(variant), *args, "--sweep", str(sweep)]) == 0
    record = json.loads((out / "published_base.json").read_text())
    assert record["variant"] == "toy/base" and record["runs"] == 4 and len(record["commit"] or "x" * 40) == 40
    assert any(k.endswith("eval/cbf_decay/seed0.csv") for k in record["read"])
    assert {Path(k).name for k in record["written"]} >= {"provenance_base.csv", "value_func_base.png", "budget_sweep.csv",
                                                         "claims_samples_base.npz", "claims_base.md",
                                                         "traj_base.png", "claims_seeds_base.png"}
    assert all((out / f"{kind}_base.png").read_bytes()[:4] == b"\x89PNG" for kind in ("traj", "claims_seeds"))
    assert not list(out.glob("*.pdf")), "docs/ publishes PNGs only"
    # the rules' samples are published: judged again, they give the variant's claims table
    from guardrl.analysis.claims import CLAIMS, claims, load_samples

    stored = load_samples(out / "claims_samples_base.npz")
    assert stored, "no samples published"
    again = claims(None, None, None, 1000, samples={c.id: stored.get(c.id, "not computed") for c in CLAIMS})
    judged = pd.read_csv(variant / "tables" / "claims.csv").set_index("id")
    for _, r in again[again["verdict"] != "not computed"].iterrows():
        assert r["verdict"] == judged.loc[r["id"], "verdict"]
    table = pd.read_csv(sweep)
    assert set(table["variant"]) == {"t2k", "base"} and set(table["scale"]) == {"toy"}  # t2k's row kept
    with pytest.raises(SystemExit, match="already has .* rows of toy/base: pass --replace"):
        publish.main([str(variant), *args, "--sweep", str(sweep)])
    with pytest.raises(SystemExit, match="provenance_base.csv is published already"):
        publish.main([str(variant), *args])
    assert set(table.loc[table["variant"] == "base", "rules"]) == {publish.RULES}
    # re-made runs of rows first published under an earlier round say they were re-judged after the fact
    assert publish.main([str(variant), *args, "--sweep", str(sweep), "--replace", "--was", "round two"]) == 0
    again = pd.read_csv(sweep)
    label = f"{publish.RULES}, re-judged after the fact (first published under round two)"
    assert len(again) == len(table) and set(again.loc[again["variant"] == "base", "rules"]) == {label}
    assert set(again.loc[again["variant"] == "t2k", "rules"]) == {"round three"}
    assert json.loads((out / "published_base.json").read_text())["rules"] == label
    assert "re-judged after the fact" in (out / "claims_base.md").read_text()


def _refused_and_nothing_written(variant, args, out, match):
    with pytest.raises(SystemExit, match=match):
        publish.main([str(variant), *args])
    assert not out.exists(), "a refusal must come before any write"


def test_an_edited_table_is_refused_naming_its_first_difference(toy):
    """Case 2: eval_summary.csv's mean +1,000 was published as genuine."""
    import pandas as pd

    variant, _, out, args = toy
    path = variant / "tables" / "eval_summary.csv"
    table = pd.read_csv(path)
    table.loc[0, "mean"] += 1000
    table.to_csv(path, index=False)
    _refused_and_nothing_written(variant, args, out, r"eval_summary.csv is not what its per-seed tables give .* "
                                                     r"row 2, column 'mean'")


@pytest.mark.parametrize("damage", ["snapshot", "log"])
def test_a_run_file_edited_after_training_is_refused_naming_it(toy, damage):
    variant, _, out, args = toy
    run = variant / "runs" / "cbf_filter" / "seed1"
    target = run / "train_log.csv" if damage == "log" else next(run.glob("snapshots/*"))
    with target.open("ab") as f:
        f.write(b"junk")
    _refused_and_nothing_written(variant, args, out, rf"{target.name} has .* bytes")


def test_a_missing_or_foreign_run_folder_is_refused(toy):
    """Case 7: 3 runs' provenance was written beside tables of 4."""
    import shutil

    variant, configs, out, args = toy
    run = variant / "runs" / "cbf_decay" / "seed1"
    moved = run.with_name("seed7")
    shutil.move(run, moved)
    _refused_and_nothing_written(variant, args, out, r"runs/cbf_decay/seed7 holds the run of cbf_decay seed 1")
    from guardrl.identity import run_identity
    from guardrl.config_loader import load_config

    cfg = load_config(configs / "toy.yaml").variant("base")
    from guardrl.run_folder import outputs_manifest

    (moved / "run.yaml").write_text(yaml.safe_dump(run_identity(cfg, "cbf_decay", 7), sort_keys=False))
    (moved / "outputs.json").write_text(json.dumps(outputs_manifest(moved, cfg.snapshot_steps())))
    _refused_and_nothing_written(variant, args, out, r"seed7 is not a run of the config's methods and seeds")
    shutil.rmtree(moved)
    _refused_and_nothing_written(variant, args, out, r"cbf_decay/seed1 is missing")


def test_a_changed_scale_file_is_refused_before_any_write(toy):
    """Case 6: provenance_base.csv/.md were rewritten before the refusal."""
    variant, configs, out, args = toy
    data = yaml.safe_load((configs / "toy.yaml").read_text())
    (configs / "toy.yaml").write_text(yaml.safe_dump({**data, "cbf": {"eps": 0.1}}))
    _refused_and_nothing_written(variant, args, out, r"(?s)toy.yaml's base: .*cbf.eps: 0.05 in the folder, 0.1 asked")


def test_the_sweep_takes_only_its_own_scales_declared_points(toy, tmp_path):
    """Case 1: another scale's ``base`` deleted the budget sweep's T = 120k rows."""
    import pandas as pd

    variant, _, out, args = toy
    sweep = tmp_path / "other_sweep.csv"
    pd.DataFrame({"scale": ["budget"], "variant": ["base"], "total_steps": [120000], "id": ["F1a"],
                  "rules": ["round three"]}).to_csv(sweep, index=False)
    before = sweep.read_bytes()
    with pytest.raises(SystemExit, match=r"holds the budget sweep of scale budget; toy/base is another scale's"):
        publish.main([str(variant), *args, "--sweep", str(sweep)])
    assert sweep.read_bytes() == before and not out.exists()


def test_dirty_counts_untracked_files(tmp_path):
    """Case 7: runs of an untracked scale file read dirty: False."""
    import subprocess

    from guardrl.run_folder import git_state

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "a.txt").write_text("a")
    subprocess.run(["git", "-C", str(tmp_path), "add", "a.txt"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "a"],
                   check=True)
    assert git_state(tmp_path)[1] is False
    (tmp_path / "scale.yaml").write_text("scale: mine\n")
    commit, dirty = git_state(tmp_path)
    assert dirty is True and len(commit) == 40


def test_the_record_reads_the_trees_state_before_its_own_files_are_written(toy, monkeypatch):
    """A publication into the checkout would read its own new files as a dirty tree."""
    import guardrl.run_folder

    variant, _, out, args = toy
    seen = []
    monkeypatch.setattr(guardrl.run_folder, "git_state", lambda where=None: seen.append(out.exists()) or ("c" * 40, False))
    assert publish.main([str(variant), *args]) == 0
    assert seen == [False] and json.loads((out / "published_base.json").read_text())["dirty"] is False
