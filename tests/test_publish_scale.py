"""scripts/publish_scale.py: a scale's run published under docs/, checked before anything is written."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pandas as pd
import pytest

from conftest import toy_checkout

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


publish_scale = _load("publish_scale")


@pytest.fixture
def toy(tmp_path):
    """The publish tests' toy checkout, with what the workflow adds for a scale's page: the along-run
    and reporting tables from its episodes, the copied tables, every figure's PNG."""
    from guardrl.analysis import reporting
    from guardrl.analysis.claims import along_run_claims
    from guardrl.config_loader import load_config
    from guardrl.evaluate import read_episodes
    from guardrl.layout import Layout, T

    configs, variant = toy_checkout(tmp_path)
    scale = load_config(configs / "toy.yaml")
    cfg, layout = scale.variant("base"), Layout("toy")
    episodes = read_episodes([tmp_path / layout.eval_csv("base", m, s) for m in cfg.methods for s in cfg.seeds])
    along_run_claims(episodes, None, None, cfg.snapshot_steps(), cfg.train.total_steps).to_csv(
        tmp_path / layout.table("base", T.claims_along_run), index=False)
    reporting.summary(episodes, cfg.train.total_steps).to_csv(tmp_path / layout.table("base", T.reporting), index=False)
    for name in ("final_summary.md", "sim2real_gap.md", "reporting.md"):
        (tmp_path / layout.table("base", name)).write_text(f"{name}\n")
    for name in publish_scale.figures_of(scale):
        png = tmp_path / layout.figure(name, "png")
        png.parent.mkdir(parents=True, exist_ok=True)
        png.write_bytes(name.encode())
    out = tmp_path / "docs" / "toy"
    return variant, out, ["--out", str(out), "--configs", str(configs)], episodes


def test_a_scales_run_is_published_with_its_figures_samples_and_episodes(toy):
    from guardrl.analysis.claims import load_samples

    variant, out, args, episodes = toy
    assert publish_scale.main([str(variant), *args, "--was", "round two"]) == 0
    assert (out / "value_func.png").read_bytes() == b"value_func" and (out / "claims_along_run.png").exists()
    assert "re-judged after the fact" in (out / "claims.md").read_text() and "round two" in (out / "claims.md").read_text()
    assert len(pd.read_csv(out / "provenance.csv")) == 4 and load_samples(out / "claims_samples.npz")
    back = pd.read_csv(out / "episodes.csv.gz")
    assert len(back) == len(episodes) and (back["return"].to_numpy() == episodes["return"].to_numpy()).all()
    record = json.loads((out / "published.json").read_text())
    assert "re-judged after the fact" in record["rules"] and "episodes.csv.gz" in record["written"]
    claims, made = pd.read_csv(out / "claims.csv"), pd.read_csv(variant / "tables" / "claims.csv")
    assert (claims["rules"] == record["rules"]).all()  # the README's headline reads each row's round
    pd.testing.assert_frame_equal(claims.drop(columns="rules"), made)  # every other value as the workflow wrote it
    with pytest.raises(SystemExit, match="is published already"):
        publish_scale.main([str(variant), *args])
    assert publish_scale.main([str(variant), *args, "--replace"]) == 0
    assert "re-judged" not in (out / "claims.md").read_text()  # judged by the rules it was first published under
    assert not pd.read_csv(out / "claims.csv")["rules"].str.contains("re-judged").any()


@pytest.mark.parametrize("damage", ["along_run", "figure"])
def test_an_edited_along_run_table_or_a_missing_figure_is_refused_before_any_write(toy, damage):
    from guardrl.layout import Layout, T

    variant, out, args, _ = toy
    root, layout = variant.parents[2], Layout("toy")
    if damage == "along_run":
        path = root / layout.table("base", T.claims_along_run)
        table = pd.read_csv(path)
        table.loc[0, "verdict"] = "reproduced" if table.loc[0, "verdict"] != "reproduced" else "inconclusive"
        table.to_csv(path, index=False)
        match = "claims_along_run.csv is not what its evaluation episodes give"
    else:
        (root / layout.figure("traj", "png")).unlink()
        match = r"traj.png is missing: make it first"
    with pytest.raises(SystemExit, match=match):
        publish_scale.main([str(variant), *args])
    assert not out.exists()


def test_the_record_reads_the_trees_state_before_its_own_files_are_written(toy, monkeypatch):
    import guardrl.run_folder

    variant, out, args, _ = toy
    seen = []
    monkeypatch.setattr(guardrl.run_folder, "git_state", lambda where=None: seen.append(out.exists()) or ("c" * 40, False))
    assert publish_scale.main([str(variant), *args]) == 0
    assert seen == [False] and json.loads((out / "published.json").read_text())["dirty"] is False
