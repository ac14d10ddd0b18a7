from __future__ import annotations

import numpy as np
import pytest
from matplotlib.patches import Circle

from guardrl.cbf import CBFParams, shifted_point
from guardrl.config import EnvConfig
from guardrl.plots import unicycle


@pytest.mark.parametrize("params", [CBFParams(), CBFParams(delta=0.3, eps=0.1)])
def test_unicycle_schematic_is_drawn_from_the_codes_numbers(params):
    fig = unicycle.figure(params, EnvConfig(agent_radius=0.2, obstacle_radius=0.15))
    ax = fig.axes[0]
    radii = sorted(round(p.get_radius(), 9) for p in ax.patches if isinstance(p, Circle))
    assert radii == sorted([0.2, 0.15, round(0.2 + 0.15, 9), round(params.delta + params.eps, 9)])
    pose = (0.0, 0.0, np.radians(25))
    points = [line.get_xydata()[0] for line in ax.lines if len(line.get_xydata()) == 1]
    assert any(np.allclose(p, shifted_point(pose, params)) for p in points)


def test_unicycle_plot_writes_pdf_and_png(tmp_path):
    out = tmp_path / "u.pdf"
    unicycle.plot(CBFParams(), EnvConfig(), out, scale="test")
    assert out.read_bytes().startswith(b"%PDF") and out.with_suffix(".png").exists()
    first = out.read_bytes()
    unicycle.plot(CBFParams(), EnvConfig(), out, scale="test")
    assert out.read_bytes() == first  # no creation date: same input, same bytes


@pytest.mark.parametrize("modes", [["without_cbf"], ["without_cbf", "with_cbf"]])
def test_trajectory_figure_draws_a_row_per_deployment_mode(tmp_path, monkeypatch, modes):
    import pandas as pd

    from guardrl.plots import traj

    rows = [{"method": m, "seed": 0, "plant": p, "mode": mode, "start": 0, "t": t, "x": 0.1 * t, "y": 0.0,
             "theta": 0.0, "outcome": "out"}
            for m in ("sac", "cbf_filter") for p in ("sim", "real") for mode in modes for t in range(3)]
    drawn = {}
    monkeypatch.setattr(traj, "save", lambda fig, out, scale=None: drawn.update(axes=fig.axes))
    traj.plot(pd.DataFrame(rows), tmp_path / "t.pdf", goal=(0.5, 0.5), obstacle=(0, 0), obstacle_radius=0.2,
              collision_distance=0.4, goal_radius=0.05, half=0.75)
    titles = [ax.get_title() for ax in drawn["axes"]]
    assert len(titles) == 2 * len(modes)
    if len(modes) == 2:
        assert titles[0].endswith("w/o CBF)") and titles[-1].endswith("w/ CBF)")
    assert all(len(ax.lines) == 2 + 1 for ax in drawn["axes"])  # sim + real + the arena's outline


def test_drawing_a_figure_loads_no_gymnasium():
    """Issue 46: the plot modules took EnvConfig through guardrl.env, which loads gymnasium."""
    import subprocess
    import sys

    code = ("import sys, pkgutil, importlib, guardrl.plots as p\n"
            "for m in pkgutil.iter_modules(p.__path__): importlib.import_module('guardrl.plots.' + m.name)\n"
            "print('gymnasium' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "False"
