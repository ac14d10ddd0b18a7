"""The figure table: every row names a plot module that draws, the tables it reads and its sections."""

from __future__ import annotations

import inspect
from importlib import import_module

import pandas as pd
import pytest

from guardrl.config import ConfigError
from guardrl.figures import FIGURES, by_name, draw
from guardrl.identity import decided
from guardrl.layout import T, VARIANT_TABLES
from guardrl.config_loader import from_dict
from guardrl.stages import STAGES


@pytest.mark.parametrize("fig", FIGURES, ids=[f.name for f in FIGURES])
def test_every_row_names_a_plot_module_its_tables_and_a_stage(fig):
    params = inspect.signature(import_module(f"guardrl.plots.{fig.plot}").draw).parameters
    assert list(params)[:4] == ["tables", "out", "cfg", "scale"]
    assert set(fig.options) <= set(params), f"{fig.name}: options its draw() does not take"
    assert fig.sections is None or fig.sections in STAGES
    names = set(vars(T).values())
    assert all(t in names or t.startswith("values_") for t in fig.tables), fig.tables
    assert fig.when in ("always", "sweeps", "budgets", "on demand") and fig.level in ("variant", "scale")


def test_rows_are_found_by_name_and_a_swept_key_by_its_pattern():
    assert by_name("traj").tables == (T.traj_without_cbf,)
    assert by_name("ablation_cbf.eps").name == "ablation_{key}"
    assert by_name("ablation_cbf.eps").key_of("ablation_cbf.eps") == "cbf.eps"  # what its plot gets as key
    assert by_name("traj").key_of("traj") == "" and by_name("traj").key_of("traj_cbf") is None
    with pytest.raises(ValueError, match="unknown figure 'nope'"):
        by_name("nope")
    assert T.claims in VARIANT_TABLES and T.claims_samples not in VARIANT_TABLES


def test_a_figure_is_drawn_from_paths_and_its_stages_sections_only(tmp_path):
    cfg = from_dict({})
    table = pd.DataFrame({"method": ["cbf_filter"] * 2, "t": [0, 1], "x": [0.0, 0.1], "y": [0.0, 0.0],
                          "theta": [0.0, 0.0], "omega_rl": [0.1, 0.2], "v": [0.2, 0.2], "omega": [0.1, 0.0],
                          "cbf_active": [False, True], "in_cbf_zone": [False, True], "shaping": [0.0, 0.0],
                          "obstacle_x": [0.0, 0.0], "obstacle_y": [0.0, 0.0]})
    path = tmp_path / "front_page.csv"
    table.to_csv(path, index=False)
    out = tmp_path / "front_page.pdf"
    draw("front_page", [str(path)], str(out), decided(cfg, "figure_schematic"), "smoke")
    assert out.stat().st_size > 2000 and out.with_suffix(".png").exists()
    with pytest.raises(ConfigError, match=r"missing \['cbf'\]"):
        draw("front_page", [str(path)], str(out), {"env": decided(cfg, "figure_schematic")["env"]}, "smoke")
    with pytest.raises(ValueError, match="reads no config section"):
        draw("rew_ep_length", [str(path)], str(out), {"env": {}}, "smoke")
