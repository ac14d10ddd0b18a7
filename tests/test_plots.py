from __future__ import annotations

import numpy as np
import pytest
from matplotlib.patches import Circle

from guardrl.cbf import CBFParams, shifted_point
from guardrl.plots import unicycle


@pytest.mark.parametrize("params", [CBFParams(), CBFParams(delta=0.3, eps=0.1)])
def test_unicycle_schematic_is_drawn_from_the_codes_numbers(params):
    fig = unicycle.figure(params, agent_radius=0.2, obstacle_radius=0.15)
    ax = fig.axes[0]
    radii = sorted(round(p.get_radius(), 9) for p in ax.patches if isinstance(p, Circle))
    assert radii == sorted([0.2, 0.15, round(0.2 + 0.15, 9), round(params.delta + params.eps, 9)])
    pose = (0.0, 0.0, np.radians(25))
    points = [line.get_xydata()[0] for line in ax.lines if len(line.get_xydata()) == 1]
    assert any(np.allclose(p, shifted_point(pose, params)) for p in points)


def test_unicycle_plot_writes_pdf_and_png(tmp_path):
    out = tmp_path / "u.pdf"
    unicycle.plot(CBFParams(), 0.2, 0.2, out, scale="test")
    assert out.read_bytes().startswith(b"%PDF") and out.with_suffix(".png").exists()
    first = out.read_bytes()
    unicycle.plot(CBFParams(), 0.2, 0.2, out, scale="test")
    assert out.read_bytes() == first  # no creation date: same input, same bytes
