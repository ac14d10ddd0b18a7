"""The ablation's statistics and figure, and the claims of several variants side by side."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from guardrl.analysis.ablation import METRICS, ablation_table, markdown, seed_metrics
from guardrl.analysis.claims import by_variant
from guardrl.evaluate import COLUMNS
from guardrl.plots import ablation as ablation_plot


def episodes(shift: float = 0.0, seeds=(0, 1, 2), total: int = 100) -> pd.DataFrame:
    """Evaluations at steps 50 and 100 (only 100 is in the final window) with known QP sums."""
    rows = []
    for method in ("sac", "cbf_filter"):
        for seed in seeds:
            for step in (50, 100):
                for mode in ("with_cbf", "without_cbf"):
                    for episode in range(2):
                        late = step == 100
                        rows.append({
                            "method": method, "seed": seed, "step": step, "mode": mode, "episode": episode,
                            "return": (10.0 if late else -50.0) + shift + seed, "length": 100,
                            "goal_reached": True, "collision_steps": 0, "zone_share": 0.1 * (mode == "with_cbf"),
                            "out_of_arena": False, "zone_steps": 10,
                            # v / v_des summed over 10 zone steps: 0.5 per step in the window
                            "zone_v": 5.0 if late else 10.0,
                            "steer_fix": (3.0 if method == "sac" else 1.0) * (mode == "with_cbf"),
                            "brake_fix": 1.0 * (mode == "with_cbf"),
                        })
    table = pd.DataFrame(rows)
    assert tuple(table.columns) == COLUMNS
    return table


def test_seed_metrics_use_the_final_window_and_the_qp_sums():
    m = seed_metrics(episodes(), total_steps=100).set_index(["method", "seed"])
    assert list(m.columns) == list(METRICS)
    assert m.loc[("sac", 2), "return_with_cbf"] == 12.0  # step 100 only: 10 + seed
    np.testing.assert_allclose(m["v_ratio"], 0.5)
    assert m.loc[("sac", 0), "steer_share"] == pytest.approx(0.75)
    assert m.loc[("cbf_filter", 0), "steer_share"] == pytest.approx(0.5)
    assert m.loc[("sac", 0), "zone_share_with_cbf"] == pytest.approx(0.1) and m["zone_share_without_cbf"].eq(0).all()


def test_a_seed_without_corrections_has_no_steer_share():
    table = episodes()
    table.loc[table["seed"] == 1, ["steer_fix", "brake_fix"]] = 0.0
    m = seed_metrics(table, total_steps=100).set_index(["method", "seed"])
    assert np.isnan(m.loc[("sac", 1), "steer_share"]) and not np.isnan(m.loc[("sac", 0), "steer_share"])
    out = ablation_table({"base": table}, {"cbf.eps": {"base": 0.05}}, {"base": 100})
    row = out[(out["method"] == "sac") & (out["metric"] == "steer_share")].iloc[0]
    assert row["n_seeds"] == 2


def test_ablation_table_orders_values_and_intervals_cover_the_mean(tmp_path):
    eps = {"base": episodes(), "eps_0.2": episodes(shift=5.0), "eps_0.1": episodes(shift=2.0)}
    sweeps = {"cbf.eps": {"base": 0.05, "eps_0.2": 0.2, "eps_0.1": 0.1}}
    out = ablation_table(eps, sweeps, {v: 100 for v in eps})
    ret = out[(out["metric"] == "return_with_cbf") & (out["method"] == "sac")]
    assert list(ret["value"]) == [0.05, 0.1, 0.2] and list(ret["variant"]) == ["base", "eps_0.1", "eps_0.2"]
    np.testing.assert_allclose(ret["mean"], [11.0, 13.0, 16.0])
    assert ((out["ci_low"] <= out["mean"] + 1e-12) & (out["mean"] <= out["ci_high"] + 1e-12)).all()
    text = markdown(out)
    assert text.startswith("## cbf.eps") and "eps_0.2" in text and METRICS["steer_share"] in text
    ablation_plot.plot(out, "cbf.eps", tmp_path / "ablation.pdf", base_value=0.05, scale="test")
    assert (tmp_path / "ablation.pdf").read_bytes().startswith(b"%PDF") and (tmp_path / "ablation.png").exists()
    # the workflow's way: the figure row's draw, the key from the figure's name, the base value from the table
    out.to_csv(tmp_path / "ablation.csv", index=False)
    from guardrl.figures import draw

    draw("ablation_cbf.eps", [str(tmp_path / "ablation.csv")], str(tmp_path / "drawn.pdf"), {}, "test")
    assert (tmp_path / "drawn.png").read_bytes() == (tmp_path / "ablation.png").read_bytes()
    with pytest.raises(ValueError, match="cbf.gamma"):
        ablation_plot.plot(out, "cbf.gamma", tmp_path / "none.pdf")


def test_claims_by_variant_puts_each_variants_verdict_side_by_side():
    def table(verdict, value):
        return pd.DataFrame({"id": ["F1a", "F2a"], "claimed": ["< 2", "> 5"], "value": [value, np.nan],
                             "ci_low": [value - 1, np.nan], "ci_high": [value + 1, np.nan],
                             "verdict": [verdict, "not computed"]})
    text = by_variant({"base": table("reproduced", 0.5), "gamma_3.0": table("inconclusive", 1.5)})
    first = [line for line in text.splitlines() if line.startswith("| F1a")][0]
    assert "reproduced: 0.5 [-0.5, 1.5]" in first and "inconclusive: 1.5 [0.5, 2.5]" in first
    assert "- gamma_3.0: 1 inconclusive, 1 not computed" in text
