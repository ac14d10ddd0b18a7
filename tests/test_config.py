from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from guardrl.cbf import CBFParams
from guardrl.config import Config, ConfigError
from guardrl.config_loader import from_dict, load_config, schema
from guardrl.identity import run_identity

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_are_the_papers_protocol():
    cfg = Config()
    assert cfg.methods == ("sac", "cbf_filter", "cbf_reward", "cbf_decay")
    assert cfg.seeds == tuple(range(10))
    assert (cfg.train.total_steps, cfg.train.eval_every, cfg.evaluation.episodes) == (5_000_000, 100_000, 15)
    assert cfg.value_steps() == [1_000_000, 5_000_000]
    assert cfg.cbf == CBFParams()
    assert len(cfg.snapshot_steps()) == 50


@pytest.mark.parametrize(
    "data, named",
    [
        ({"trian": {}}, "trian"),
        ({"train": {"totl_steps": 10}}, "totl_steps"),
        ({"train": {"total_steps": -5}}, "train.total_steps"),
        ({"train": {"total_steps": 0}}, "train.total_steps"),
        ({"methods": ["sac", "ppo"]}, "ppo"),
        ({"cbf": {"gama": 1.0}}, "gama"),
        ({"cbf": {"gamma": -1.0}}, "cbf.gamma"),
        ({"sac": {"gamma": 1.5}}, "sac.gamma"),
        ({"seeds": [1, 1]}, "seeds"),
        ({"scale": "Bad Name"}, "scale"),
        ({"train": {"total_steps": 1000, "eval_every": 300}}, "eval_every"),
        ({"train": {"total_steps": 1000, "eval_every": 100, "checkpoint_every": 150}}, "checkpoint_every"),
        ({"train": {"total_steps": 1000, "eval_every": 500, "checkpoint_every": 500}, "values": {"fractions": [0.3]}},
         "values.fractions"),
        ({"seeds": [1, 2], "trajectories": {"seed": 0}}, "trajectories.seed"),
        ({"cbf": {"v_min": 0.5}}, "v_min"),
    ],
)
def test_bad_configs_are_refused_naming_the_key(data, named):
    with pytest.raises(ConfigError, match=named.replace(".", r"\.")):
        from_dict(data)


def test_partial_config_keeps_defaults():
    cfg = from_dict({"cbf": {"gamma": 2.0}, "train": {"total_steps": 2000, "eval_every": 200, "checkpoint_every": 400}})
    assert cfg.cbf.gamma == 2.0 and cfg.cbf.kappa == 500.0
    assert cfg.sac.batch_size == 256 and cfg.snapshot_steps()[-1] == 2000


def test_run_config_holds_what_determines_a_run():
    run = run_identity(Config(), "cbf_decay", 3)
    assert set(run) == {"method", "seed", "env", "cbf", "sac", "train"}
    assert run["cbf"]["delta"] == 0.45 and run["sac"]["net_arch"] == [256, 256]
    with pytest.raises(ConfigError, match="ppo"):
        run_identity(Config(), "ppo", 0)


def test_schema_covers_every_dataclass_field():
    props = schema()["properties"]
    cfg = Config()
    for section in ("env", "cbf", "sac", "train", "evaluation", "values", "trajectories", "robot"):
        dataclass_fields = {f.name for f in fields(getattr(cfg, section))}
        assert dataclass_fields == set(props[section]["properties"]), section


def test_backend_names_come_from_the_registry(monkeypatch):
    """The schema's backend enum is guardrl.backends.BACKENDS: a registered backend validates."""
    from guardrl import backends

    assert schema()["properties"]["train"]["properties"]["backend"]["enum"] == list(backends.BACKENDS)
    monkeypatch.setitem(backends.BACKENDS, "fake", backends.BackendSpec("fake", "guardrl.backends.sb3:SB3Learner", 1, 40))
    assert from_dict({"train": {"backend": "fake"}}).train.backend == "fake"
    with pytest.raises(ConfigError, match="not one of"):
        from_dict({"train": {"backend": "unregistered"}})


@pytest.mark.parametrize("scale", ["smoke", "laptop", "workstation", "paper"])
def test_scale_files_load(scale):
    cfg = load_config(ROOT / "workflow" / "config" / f"{scale}.yaml")
    assert cfg.scale == scale
    assert set(cfg.methods) == {"sac", "cbf_filter", "cbf_reward", "cbf_decay"}


def test_paper_scale_is_spec_section_four():
    cfg = load_config(ROOT / "workflow" / "config" / "paper.yaml")
    assert len(cfg.seeds) == 10 and cfg.train.total_steps == 5_000_000
    assert cfg.train.eval_every == 100_000 and cfg.evaluation.episodes == 15
    assert cfg.value_steps() == [1_000_000, 5_000_000]


def test_load_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "list.yaml"
    bad.write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ConfigError, match="mapping"):
        load_config(bad)


def test_a_variant_is_its_overrides_merged_over_the_scale():
    cfg = from_dict({"seeds": [0, 1], "cbf": {"gamma": 2.0},
                     "variants": {"eps_0.2": {"cbf": {"eps": 0.2}}, "short": {"evaluation": {"episodes": 3}}}})
    assert cfg.variant_names() == ["base", "eps_0.2", "short"]
    eps = cfg.variant("eps_0.2")
    assert (eps.cbf.eps, eps.cbf.gamma, eps.seeds, eps.variants) == (0.2, 2.0, (0, 1), {})
    assert cfg.variant_changes("eps_0.2") == {"cbf.eps": 0.2}
    assert cfg.variant_changes("short") == {"evaluation.episodes": 3} and cfg.variant_changes("base") == {}
    assert cfg.variant("base").to_dict() == from_dict({"seeds": [0, 1], "cbf": {"gamma": 2.0}}).to_dict()
    with pytest.raises(ConfigError, match="unknown variant 'nope'"):
        cfg.variant("nope")


@pytest.mark.parametrize("variant, named", [
    ({"seeds": [0]}, "may not set 'seeds'"),
    ({"methods": ["sac"]}, "may not set 'methods'"),
    ({"cbf": {"eps": 0.05}}, "changes nothing"),
    ({"cbf": {"eps": -1.0}}, "variants.v.cbf.eps"),
    ({"train": {"total_steps": 7}}, "variants.v: train.total_steps"),
])
def test_bad_variants_are_refused_naming_them(variant, named):
    with pytest.raises(ConfigError, match=re.escape(named)):
        from_dict({"variants": {"v": variant}})


@pytest.mark.parametrize("cbf, named", [({"delta": 1e300}, "cbf.delta (1e+300 m)"), ({"eps": 3.0}, "cbf.eps (3 m)")])
def test_a_cbf_length_beyond_the_arena_is_refused_naming_it(cbf, named):
    """1e300 m once overflowed inside the QP (issue 20); any length past the arena's diagonal is meaningless."""
    with pytest.raises(ConfigError, match=re.escape(named)):
        from_dict({"cbf": cbf})
    from_dict({"cbf": {"delta": 2.0}})  # inside the 2.12 m diagonal: valid


@pytest.mark.parametrize("name", ["a..", "eps.", "x.-", ".a", "A"])
def test_a_variant_name_with_an_empty_dotted_part_is_refused(name):
    """Issue 45, case 12: ``a..`` and ``eps.`` were accepted; ``eps_0.1`` still is."""
    with pytest.raises(ConfigError, match=re.escape(name)):
        from_dict({"variants": {name: {"cbf": {"eps": 0.2}}}})
    assert "eps_0.1" in from_dict({"variants": {"eps_0.1": {"cbf": {"eps": 0.1}}}}).variants


@pytest.mark.parametrize("name", ["base", "tables", "superseded"])
def test_a_reserved_variant_name_is_refused_not_dropped(name):
    """``base`` is the scale itself: a variant of that name would be silently merged away (issue 20)."""
    with pytest.raises(ConfigError, match=rf"variants\.{name}: the name '{name}' is reserved"):
        from_dict({"variants": {name: {"cbf": {"eps": 0.2}}}})


@pytest.mark.parametrize("key", ["v_des", "omega_max", "v_min"])
def test_the_speed_limits_moved_to_env_and_the_old_place_is_refused_by_name(key):
    """The limits are the env's action box: ``env.<key>``; under ``cbf`` (where they once were) the
    refusal names the new place, in a variant too."""
    assert getattr(from_dict({"env": {key: 0.1 if key != "omega_max" else 0.5}}).env, key) in (0.1, 0.5)
    with pytest.raises(ConfigError, match=rf"cbf\.{key}: moved to env\.{key}"):
        from_dict({"cbf": {key: 0.1}})
    with pytest.raises(ConfigError, match=rf"variants\.slow\.cbf\.{key}: moved to variants\.slow\.env\.{key}"):
        from_dict({"variants": {"slow": {"cbf": {key: 0.1}}}})


def test_a_run_recorded_before_the_move_is_the_same_run(tmp_path):
    """A run folder whose run.yaml has the limits under cbf (made before they moved) is accepted as
    this config's run, and one with another limit is still refused, naming it."""
    from guardrl.run_folder import RunConfigMismatch, check_run
    from guardrl.config import upgrade_sections

    cfg = from_dict({})
    now = run_identity(cfg, "sac", 0)
    old = {**now, "env": {k: v for k, v in now["env"].items() if k not in ("v_des", "omega_max", "v_min")},
           "cbf": {**now["cbf"], "v_des": 0.2, "omega_max": 0.7, "v_min": 0.0}}
    assert upgrade_sections(old) == now and upgrade_sections(now) == now
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(old, sort_keys=False))
    assert check_run(tmp_path, now) is True
    old["cbf"]["omega_max"] = 0.5
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(old, sort_keys=False))
    with pytest.raises(RunConfigMismatch, match="omega_max"):
        check_run(tmp_path, now)


def test_which_devices_a_backend_accepts_follows_its_framework(monkeypatch):
    """The device rule reads the registry's framework, not the backend's name: a jax-framework
    backend registered under another name refuses "mps" as the jax backend does."""
    from guardrl import backends

    for name in ("jax", "fakejax"):
        monkeypatch.setitem(backends.BACKENDS, "fakejax",
                            backends.BackendSpec("fakejax", "guardrl.backends.jax_sac:JaxSACLearner", None, 70, "jax"))
        with pytest.raises(ConfigError, match=rf"train.device 'mps' is not one the {name} backend \(jax\) runs on"):
            from_dict({"train": {"backend": name, "device": "mps"}})
    assert from_dict({"train": {"backend": "vectorized", "device": "mps"}}).train.device == "mps"  # torch: checked at run time


@pytest.mark.parametrize("extra, message", [
    ({"variants": {"both": {"cbf": {"eps": 0.1, "gamma": 2.0}}}, "sweeps": {"cbf.eps": ["both"]}},
     r"sweeps.cbf.eps: variant 'both' changes .*not cbf.eps alone to a number: the ablation cannot place it"),
    ({"variants": {"g": {"cbf": {"gamma": 2.0}}}, "sweeps": {"cbf.eps": ["g"]}}, r"variant 'g' changes \{'cbf.gamma'"),
    ({"variants": {"g": {"cbf": {"gamma": 2.0}}}, "sweeps": {"cbf.eps": ["nope"]}}, r"'nope' is not a variant"),
    ({"sweeps": {"cbf.epsilon": ["x"]}}, r"sweeps.cbf.epsilon: no such config key"),
    ({"variants": {"t": {"train": {"total_steps": 2000, "eval_every": 200, "checkpoint_every": 2000}},
                   "e": {"cbf": {"eps": 0.1}}}, "budgets": ["base", "e"]},
     r"budgets: variant 'e' changes \['cbf.eps'\]: a budget point differs .* in its training length alone"),
    # issue 45, case 3: a budget point that trains on another backend (or seed axis, or learning
    # rate) would read as an effect of T; only the length and its cadences may differ
    ({"variants": {"t": {"train": {"total_steps": 2000, "backend": "vectorized"}}}, "budgets": ["base", "t"]},
     r"budgets: variant 't' changes \['train.backend'\]: .*train.total_steps, train.eval_every, train.checkpoint_every"),
    ({"variants": {"t": {"train": {"total_steps": 2000, "seed_axis": "vmap", "seeds_per_job": 1}}},
      "budgets": ["base", "t"]}, r"budgets: variant 't' changes \[.*'train.seed_axis'\]"),
    ({"variants": {"t": {"train": {"total_steps": 2000}, "sac": {"learning_rate": 1e-3}}}, "budgets": ["base", "t"]},
     r"budgets: variant 't' changes \['sac.learning_rate'\]"),
    # issue 45, case 12: two sweep variants at one value would be one point drawn twice
    ({"variants": {"a": {"cbf": {"eps": 0.1}}, "b": {"cbf": {"eps": 0.1}}}, "sweeps": {"cbf.eps": ["a", "b"]}},
     r"sweeps.cbf.eps: variants 'a' and 'b' both set cbf.eps to 0.1"),
    ({"variants": {"t": {"train": {"eval_every": 50}}}, "budgets": ["base", "t"]}, r"both train 1000 steps"),
    ({"variants": {"t": {"train": {"total_steps": 2000}}}, "budgets": ["base", "t", "t2"]}, r"budgets: 't2' is not"),
])
def test_sweeps_and_budgets_are_declared_and_a_variant_they_cannot_place_is_refused(extra, message):
    base = {"train": {"total_steps": 1000, "eval_every": 100, "checkpoint_every": 1000}}
    with pytest.raises(ConfigError, match=message):
        from_dict({**base, **extra})


def test_the_ablation_and_budget_scales_declare_their_sweeps():
    ablation = load_config(ROOT / "workflow/config/ablation.yaml")
    assert ablation.sweeps == {"cbf.eps": ("eps_0.1", "eps_0.2"), "cbf.gamma": ("gamma_0.3", "gamma_3.0")}
    # each key's value in base and its variants, as the ablation places them
    assert ablation.sweep_points() == {"cbf.eps": {"base": 0.05, "eps_0.1": 0.1, "eps_0.2": 0.2},
                                       "cbf.gamma": {"base": 1.0, "gamma_0.3": 0.3, "gamma_3.0": 3.0}}
    moved = from_dict({"cbf": {"eps": 0.07}, "variants": {"e": {"cbf": {"eps": 0.2}}}, "sweeps": {"cbf.eps": ["e"]}})
    assert moved.sweep_points() == {"cbf.eps": {"base": 0.07, "e": 0.2}}  # base's value is the scale's, not a default
    assert set(load_config(ROOT / "workflow/config/budget.yaml").budgets) == {"t30k", "t60k", "base", "t240k", "t1m", "t5m"}
    with pytest.raises(ConfigError, match="may not set 'sweeps'"):
        from_dict({"variants": {"v": {"sweeps": {"cbf.eps": ["v"]}, "cbf": {"eps": 0.1}}}})


@pytest.mark.parametrize("method", ["cbf_decay", "cbf_filter"])
def test_the_budget_sweeps_base_trains_what_the_laptop_scale_trains(method):
    """The budget's base is the laptop scale's T (docs/results/budget.md): same run identity, so a
    laptop run of these methods is the budget's base run, and the sweep's T share one backend."""
    from guardrl.identity import run_identity

    laptop = load_config(ROOT / "workflow/config/laptop.yaml")
    budget = load_config(ROOT / "workflow/config/budget.yaml")
    assert run_identity(budget.variant("base"), method, 0) == run_identity(laptop, method, 0)
    assert {budget.variant(v).train.backend for v in budget.budgets} == {laptop.train.backend}


def test_a_scale_extends_another_and_says_only_how_it_differs(tmp_path):
    """Issue 46: ``extends:`` merges the named scale file under this one (mappings key by key,
    lists replaced); the scales that build on laptop hold only their differences."""
    (tmp_path / "a.yaml").write_text(yaml.safe_dump({"scale": "a", "seeds": [0, 1, 2],
                                                     "train": {"total_steps": 2000, "eval_every": 200,
                                                               "checkpoint_every": 800}}))
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"extends": "a", "scale": "b", "seeds": [5],
                                                     "train": {"eval_every": 400}, "trajectories": {"seed": 5}}))
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"extends": "b", "scale": "c", "evaluation": {"episodes": 2}}))
    c = load_config(tmp_path / "c.yaml")
    assert c.scale == "c" and c.seeds == (5,) and c.evaluation.episodes == 2
    assert (c.train.total_steps, c.train.eval_every) == (2000, 400)  # a's length, b's cadence
    for name in ("workstation", "ablation", "budget"):
        text = (ROOT / "workflow/config" / f"{name}.yaml").read_text()
        assert "\nextends: laptop\n" in text and "net_arch" not in text  # the laptop block is not copied


@pytest.mark.parametrize("files, said", [
    ({"x": {"extends": "nope", "scale": "x"}}, r"x.yaml: extends: 'nope', but there is no .*nope.yaml"),
    ({"x": {"extends": "y", "scale": "x"}, "y": {"extends": "x", "scale": "y"}}, r"makes a circle \(x -> y -> x\)"),
    ({"x": {"extends": "y"}, "y": {"scale": "y"}}, r"x.yaml: a file that extends 'y' must set its own scale"),
    ({"x": {"extends": "../y", "scale": "x"}}, r"extends must name a scale file beside it"),
])
def test_a_bad_extends_is_refused_naming_the_file(tmp_path, files, said):
    for name, data in files.items():
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=said):
        load_config(tmp_path / "x.yaml")


def test_plant_params_are_checked_against_the_plants_row(monkeypatch):
    from dataclasses import dataclass

    from guardrl.plants import PLANTS, PlantSpec

    with pytest.raises(ConfigError, match=r"plant_params: \['gain'\] are not parameters of plant 'skid_steer'"):
        from_dict({"plant_params": {"gain": 1.0}})

    @dataclass(frozen=True)
    class Gain:
        gain: float = 1.0

    monkeypatch.setitem(PLANTS, "toy", PlantSpec("toy", lambda cfg, seed: None, params=Gain))
    cfg = from_dict({"plant": "toy", "plant_params": {"gain": 0.5}})
    assert PLANTS["toy"].params_of(cfg) == Gain(0.5) and PLANTS["toy"].param_names() == ("gain",)
    with pytest.raises(ConfigError, match=r"variants.v: plant_params: \['gian'\]"):
        from_dict({"plant": "toy", "variants": {"v": {"plant_params": {"gian": 0.5}}}})
