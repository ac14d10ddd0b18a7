"""scripts/publish_ablation.py: a scale's ablation published under docs/, every variant checked before any is written."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

from conftest import toy_checkout

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("publish_ablation", ROOT / "scripts" / "publish_ablation.py")
publish_ablation = importlib.util.module_from_spec(spec)
spec.loader.exec_module(publish_ablation)


@pytest.fixture
def toy(tmp_path):
    """A toy scale sweeping cbf.eps over one variant, both variants made, with the scale's tables and figure."""
    from guardrl.analysis.ablation import ablation_table, markdown
    from guardrl.analysis.claims import by_variant
    from guardrl.config_loader import load_config
    from guardrl.evaluate import read_episodes
    from guardrl.layout import Layout, T

    configs, base = toy_checkout(tmp_path, {"variants": {"eps_0.1": {"cbf": {"eps": 0.1}}}, "sweeps": {"cbf.eps": ["eps_0.1"]},
                                            "budgets": None}, made=("base", "eps_0.1"))
    scale, layout = load_config(configs / "toy.yaml"), Layout("toy")
    episodes = {v: read_episodes([tmp_path / layout.eval_csv(v, m, s) for m in scale.methods for s in scale.seeds])
                for v in scale.variant_names()}
    table = ablation_table(episodes, scale.sweep_points(), {v: scale.variant(v).train.total_steps for v in episodes})
    (tmp_path / layout.scale_table(T.ablation)).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(tmp_path / layout.scale_table(T.ablation), index=False)
    (tmp_path / layout.scale_table(T.ablation_md)).write_text(markdown(table))
    claims = {v: pd.read_csv(tmp_path / layout.table(v, T.claims)) for v in scale.variant_names()}
    (tmp_path / layout.scale_table(T.claims_by_variant)).write_text(by_variant(claims))
    figure = tmp_path / layout.figure("ablation_cbf.eps", "png")
    figure.parent.mkdir(parents=True, exist_ok=True)
    figure.write_bytes(b"png")
    out = tmp_path / "docs" / "ablation"
    return base.parent, out, ["--out", str(out), "--configs", str(configs)], layout


def test_every_variant_and_the_scales_tables_are_published(toy):
    scale_dir, out, args, _ = toy
    assert publish_ablation.main([str(scale_dir), *args, "--was", "round two"]) == 0
    for v in ("base", "eps_0.1"):
        assert (out / f"provenance_{v}.csv").exists() and (out / f"claims_samples_{v}.npz").exists()
        assert "re-judged after the fact" in (out / f"claims_{v}.md").read_text()
    assert set(pd.read_csv(out / "ablation.csv")["variant"]) == {"base", "eps_0.1"}
    assert (out / "ablation_cbf.eps.png").read_bytes() == b"png" and (out / "claims_by_variant.md").exists()
    with pytest.raises(SystemExit, match="is published already"):
        publish_ablation.main([str(scale_dir), *args])


@pytest.mark.parametrize("damage", ["ablation", "by_variant", "variant_claims"])
def test_a_stale_table_in_any_variant_is_refused_before_any_variant_is_written(toy, damage):
    from guardrl.layout import T

    scale_dir, out, args, layout = toy
    root = scale_dir.parents[1]
    if damage == "ablation":
        path = root / layout.scale_table(T.ablation)
        table = pd.read_csv(path)
        table.loc[0, "mean"] += 1.0
        table.to_csv(path, index=False)
        match = "ablation.csv is not what the variants' evaluations give"
    elif damage == "by_variant":
        path = root / layout.scale_table(T.claims_by_variant)
        path.write_text(path.read_text().replace("inconclusive", "reproduced", 1))
        match = "claims_by_variant.md is not the variants' claims side by side"
    else:  # the last variant's claims edited (and the side-by-side table made from them): base, checked
        from guardrl.analysis.claims import by_variant  # first, must not be written either

        path = root / layout.table("eps_0.1", T.claims)
        table = pd.read_csv(path)
        table.loc[0, "value"] = 99.0
        table.to_csv(path, index=False)
        claims = {v: pd.read_csv(root / layout.table(v, T.claims)) for v in ("base", "eps_0.1")}
        (root / layout.scale_table(T.claims_by_variant)).write_text(by_variant(claims))
        match = r"eps_0.1/tables/claims.csv is not what its per-seed tables give"
    with pytest.raises(SystemExit, match=match):
        publish_ablation.main([str(scale_dir), *args])
    assert not out.exists()


def test_a_scale_without_sweeps_has_no_ablation(tmp_path):
    configs, base = toy_checkout(tmp_path)
    with pytest.raises(SystemExit, match="declares no sweeps"):
        publish_ablation.main([str(base.parent), "--out", str(tmp_path / "out"), "--configs", str(configs)])
