from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from guardrl.config import ConfigError
from guardrl.config_loader import from_dict
from guardrl.identity import DECIDED_BY, NOT_IN_IDENTITY, TRAINED_BY, decided, mismatch, recorded, run_identity
from guardrl.layout import Layout, parse_run_dir, scale_of, superseded

ROOT = Path(__file__).resolve().parents[1]


def test_a_runs_identity_is_what_decides_training():
    cfg = from_dict({"train": {"seeds_per_job": 3}})
    ident = run_identity(cfg, "cbf_decay", 4)
    assert set(ident) == {"method", "seed", *DECIDED_BY["train"]} and ident["seed"] == 4
    assert ident == run_identity(cfg, "cbf_decay", 4)
    assert "seeds_per_job" not in ident["train"] and "checkpoint_every" not in ident["train"]
    assert NOT_IN_IDENTITY["train"] == ("seeds_per_job", "seed_axis", "checkpoint_every")
    # how seeds are grouped into jobs, and how often a run checkpoints, change no identity (on the
    # default seed_axis, map): a resumed run is bit-identical to an uninterrupted one
    assert run_identity(from_dict({"train": {"seeds_per_job": 5}}), "cbf_decay", 4) == ident
    assert run_identity(from_dict({"train": {"checkpoint_every": 200_000}}), "cbf_decay", 4) == ident
    with pytest.raises(ConfigError, match="ppo"):
        run_identity(cfg, "ppo", 0)


@pytest.mark.parametrize("change, stages", [
    ({"evaluation": {"episodes": 7}}, {"evaluate"}),
    ({"values": {"grid": 8}}, {"values", "trajectories", "front_page_table", "robot_table", "figure_curves",
                               "figure_traj"}),
    ({"cbf": {"gamma": 0.5}}, {"train", "evaluate", "values", "trajectories", "export", "front_page_table",
                               "robot_table", "figure_schematic"}),
    ({"robot": {"latency_steps": 3}}, {"trajectories"}),
])
def test_a_change_reaches_exactly_the_stages_it_decides(change, stages):
    base, other = from_dict({}), from_dict(change)
    assert {s for s in DECIDED_BY if decided(base, s) != decided(other, s)} == stages


def test_every_stage_of_training_decides_its_downstream():
    for stage, names in DECIDED_BY.items():
        if stage in ("evaluate", "values", "trajectories", "export"):
            assert set(TRAINED_BY) <= set(names), stage
    with pytest.raises(ValueError, match="unknown stage"):
        decided(from_dict({}), "evaluation")


def test_a_recorded_run_is_compared_key_by_key(tmp_path):
    cfg = from_dict({})
    assert recorded(tmp_path) is None
    (tmp_path / "run.yaml").write_text("- not a mapping\n")
    assert recorded(tmp_path) == "unreadable"
    other = run_identity(from_dict({"sac": {"net_arch": [64, 64]}}), "sac", 0)
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(other))
    lines = mismatch(recorded(tmp_path), run_identity(cfg, "sac", 0))
    assert lines == ["sac.net_arch: [64, 64] in the folder, [256, 256] asked"]


def test_evaluation_refuses_a_run_of_another_sac_naming_it(tmp_path):
    from guardrl.evaluate import read_run

    run = tmp_path / "run"
    run.mkdir()
    (run / "run.yaml").write_text(yaml.safe_dump(run_identity(from_dict({"sac": {"tau": 0.01}}), "sac", 0)))
    with pytest.raises(ConfigError, match=r"sac\.tau: 0\.01 in the folder, 0\.005 asked"):
        read_run(run, from_dict({}))


@pytest.mark.parametrize("scale, variant, method, seed", [("laptop", "base", "cbf_decay", 3),
                                                          ("budget", "t60k", "sac", 12)])
def test_the_layout_builds_and_parses_the_same_paths(scale, variant, method, seed):
    layout = Layout(scale)
    run = layout.run_dir(variant, method, seed)
    assert run == f"results/{scale}/{variant}/runs/{method}/seed{seed}"
    assert parse_run_dir(run) == {"scale": scale, "variant": variant, "method": method, "seed": seed}
    assert parse_run_dir(Path("/somewhere") / run) == parse_run_dir(run)
    assert scale_of(run) == scale
    assert superseded(run) == Path(f"results/{scale}/superseded/{variant}/runs/{method}/seed{seed}")
    assert parse_run_dir(superseded(run)) is None  # a run moved aside is no longer one of the scale's
    assert parse_run_dir(layout.eval_csv(variant, method, seed)) is None
    assert layout.figures == ("figures" if scale == "laptop" else f"figures/{scale}")


def test_a_run_recorded_with_its_checkpoint_interval_is_the_same_run(tmp_path):
    """Issue 33 (case 7): run.yaml files written before checkpoint_every left the identity still match."""
    cfg = from_dict({})
    old = run_identity(cfg, "sac", 0)
    old["train"] = {**old["train"], "checkpoint_every": 12_345}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(old))
    assert recorded(tmp_path) == run_identity(cfg, "sac", 0)
    vmap = from_dict({"train": {"backend": "jax", "seed_axis": "vmap"}})
    ident = run_identity(vmap, "sac", 0)  # with vmap the grouping is identity, the interval still not
    assert ident["train"]["seeds_per_job"] == 10 and "checkpoint_every" not in ident["train"]
    assert run_identity(from_dict({"train": {"backend": "jax", "seed_axis": "vmap", "seeds_per_job": 5}}),
                        "sac", 0) != ident
