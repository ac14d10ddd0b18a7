"""The vectorised backend is stable-baselines3's SAC: update for update, step for step, resume for resume."""

from __future__ import annotations

import copy

import json
import shutil
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from conftest import kill_at_first_checkpoint, sb3_model, sb3_moments, sb3_stepper, sb3_update_batches, tiny
from guardrl.backends.common import TRAIN_LOG_COLUMNS
from guardrl.backends.vectorized import VecSACLearner, stacked_from_sb3
from guardrl.checkpoints import latest_checkpoint, snapshot_path
from guardrl.config import from_dict
from guardrl.env import VecUnicycle, make_env
from guardrl.methods import METHODS, guard, spec
from guardrl.train import train_seeds
from guardrl.wrappers import make_training_env


def _moments_as_sb3(nets, moment: str) -> dict[str, torch.Tensor]:
    """Seed 0's Adam ``moment`` of the actor and critic, laid out as SB3's parameters (the weights' own transform)."""
    view = copy.copy(nets)
    view.actor = [nets.actor_opt.state[p][moment] for p in nets.actor]
    view.critic = [nets.critic_opt.state[p][moment] for p in nets.critic]
    view.target = view.critic
    return {k: v for k, v in type(nets).sb3_state_dict(view, 0).items() if not k.startswith("critic_target")}


@pytest.mark.parametrize("net_arch", [[64, 64], [256, 256]])
@pytest.mark.parametrize("n", [1, 3])
def test_updates_equal_sb3(net_arch, n, monkeypatch):
    """Seed 0 of a stacked learner, fed SB3's initial weights, SB3's minibatches and its noise,
    follows SB3's own SAC.train for 100 updates; the other seeds see other data.

    Both run in float64: in float32 the two differ in summation order (``bmm`` against
    ``addmm``), and Adam's normalisation turns that rounding into steps of up to the learning
    rate in coordinates whose gradient is a cancellation, so the weights drift apart by ~1e-4
    within 100 updates although every loss agrees to 1e-5 (measured). In float64 the same
    code agrees to ~1e-12.
    """
    cfg = from_dict({"sac": {"net_arch": net_arch}})
    model = sb3_model(cfg, seed=7)
    step = sb3_stepper(model, monkeypatch)
    others = [sb3_model(cfg, seed=100 + k).policy.state_dict() for k in range(n - 1)]
    nets = stacked_from_sb3([model.policy.state_dict()] + others, [0.0] * n, 1.0, cfg.sac.learning_rate,
                            cfg.sac.gamma, cfg.sac.tau, dtype=torch.float64)
    for update, batch in enumerate(sb3_update_batches(n, cfg.sac.batch_size, 100)):
        logged = step(*(x[0] for x in batch))
        losses = nets.update(*(torch.as_tensor(x, dtype=torch.float64) for x in batch))
        for key, value in logged.items():
            np.testing.assert_allclose(losses[key][0].item(), value, rtol=1e-9, atol=1e-12,
                                       err_msg=f"update {update}: {key}")
    ours, theirs = nets.sb3_state_dict(0), model.policy.state_dict()
    assert ours.keys() == theirs.keys()
    for key in theirs:
        torch.testing.assert_close(ours[key], theirs[key], rtol=1e-9, atol=1e-12, msg=lambda m: f"{key}: {m}")
    torch.testing.assert_close(nets.log_alpha[0].detach(), model.log_ent_coef.detach()[0], rtol=1e-9, atol=1e-12)
    # every Adam moment of the three optimisers (SB3: actor, critic, entropy coefficient), element by element
    for moment in ("exp_avg", "exp_avg_sq"):
        ours_m = _moments_as_sb3(nets, moment)
        theirs_m = {**sb3_moments(model.actor, model.actor.optimizer, "actor", moment),
                    **sb3_moments(model.critic, model.critic.optimizer, "critic", moment)}
        assert ours_m.keys() == theirs_m.keys() and len(theirs_m) > 0
        for key in theirs_m:
            torch.testing.assert_close(ours_m[key], theirs_m[key], rtol=1e-9, atol=1e-12,
                                       msg=lambda m: f"{moment} of {key}: {m}")
        torch.testing.assert_close(nets.alpha_opt.state[nets.log_alpha][moment][0],
                                   model.ent_coef_optimizer.state[model.log_ent_coef][moment][0], rtol=1e-9, atol=1e-12)
    if n > 1:  # the other seeds trained on their own data
        assert not torch.allclose(nets.actor[0][1], nets.actor[0][0])


def test_initial_weights_are_sb3s():
    cfg = from_dict({"sac": {"net_arch": [32, 32]}, "train": {"backend": "vectorized"}})
    learner = VecSACLearner.build(cfg, "sac", [4, 5])
    for k, seed in enumerate((4, 5)):
        theirs = sb3_model(cfg, seed).policy.state_dict()
        ours = learner.nets.sb3_state_dict(k)
        assert all(torch.equal(ours[key], theirs[key]) for key in theirs)


# -- the batched env and the methods' one implementation -----------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_batched_env_and_guard_follow_the_gym_wrapper(method):
    """VecUnicycle + guard on 4 seeds == 4 gym envs under Guardrail, step for step, resets included."""
    cfg = from_dict({"env": {"max_steps": 60}, "train": {"total_steps": 400, "eval_every": 400,
                                                            "checkpoint_every": 400}, "values": {"fractions": [1.0]}})
    seeds = [3, 4, 5, 6]
    venv = VecUnicycle(make_env(cfg, control="twist").unwrapped, seeds)
    wrappers = [make_training_env(cfg, method) for _ in seeds]
    obs = np.array([w.reset(seed=s)[0] for w, s in zip(wrappers, seeds)])
    np.testing.assert_array_equal(venv.obs(), obs)
    rng = np.random.default_rng(1)
    zone_steps = 0
    for t in range(400):
        omega = rng.uniform(-0.8, 0.8, len(seeds))
        omega[::2] = np.clip(3.0 * np.arctan2(venv.obs()[::2, 3], venv.obs()[::2, 2]), -0.7, 0.7)  # steer at it
        omega = omega.astype(np.float32)
        g = guard(spec(method), venv.pose, venv.obstacle, omega.astype(np.float64), wrappers[0].beta, cfg.cbf)
        out = venv.step(g.v.astype(np.float32), g.omega.astype(np.float32))
        for k, w in enumerate(wrappers):
            o, r, term, trunc, info = w.step(omega[k : k + 1])
            np.testing.assert_array_equal(venv.pose[k], w.unwrapped.pose)
            assert r == out.reward[k] + g.shaping[k]
            assert (term, trunc, info["zone"]) == (out.terminated[k], out.truncated[k], g.zone[k])
            np.testing.assert_array_equal(venv.obs()[k], o)
            if term or trunc:
                w.reset()
        zone_steps += int(g.zone.sum())
        venv.reset(out.terminated | out.truncated)
        np.testing.assert_array_equal(venv.pose, np.array([w.unwrapped.pose for w in wrappers]))
    assert zone_steps > 20  # the CBF zone was visited


# -- the vectorised backend's runs: independence of seeds, resume, training log ---------------

TINY = tiny("vectorized")


def _weights(path):
    return torch.load(path, weights_only=True)["state_dict"]


def _same_runs(a, b, cfg) -> None:
    for step in cfg.snapshot_steps():
        wa, wb = _weights(snapshot_path(a, step)), _weights(snapshot_path(b, step))
        assert wa.keys() == wb.keys()
        for key in wa:
            assert torch.equal(wa[key], wb[key]), f"{a} vs {b}, step {step}: {key} differs"
    pd.testing.assert_frame_equal(pd.read_csv(a / "train_log.csv"), pd.read_csv(b / "train_log.csv"))


@pytest.fixture(scope="module")
def vec_cfg():
    return from_dict(TINY)


@pytest.fixture(scope="module")
def reference(vec_cfg, tmp_path_factory):
    """Seeds 0, 1, 2 of cbf_decay, uninterrupted, in one batch."""
    root = tmp_path_factory.mktemp("vec")
    return train_seeds(vec_cfg, "cbf_decay", [0, 1, 2], [root / f"seed{s}" for s in (0, 1, 2)], progress=False)


def test_a_seed_does_not_depend_on_its_batch(reference, vec_cfg, tmp_path):
    alone = train_seeds(vec_cfg, "cbf_decay", [1], [tmp_path / "seed1"], progress=False)[0]
    _same_runs(reference[1], alone, vec_cfg)
    a, b = _weights(snapshot_path(reference[0], 1000)), _weights(snapshot_path(reference[1], 1000))
    assert any(not torch.equal(a[k], b[k]) for k in a)  # and seeds differ


def test_training_log(reference, vec_cfg):
    log = pd.read_csv(reference[0] / "train_log.csv")
    assert tuple(log.columns) == TRAIN_LOG_COLUMNS and len(log) >= 1000 // 150
    assert log["step"].is_monotonic_increasing and log["step"].max() <= 1000
    assert (log["length"] <= 150).all() and log["length"].sum() <= 1000
    np.testing.assert_array_equal(log["return"], 10 * log["goal_reached"] - 10 * log["collision_steps"])
    assert (log["beta"].diff().dropna() < 0).all() and log["beta"].between(0, 1).all()  # cbf_decay's beta falls
    assert (log["shaped_return"] == log["return"]).all()  # cbf_decay shapes nothing


def test_run_folder_is_what_evaluation_reads(reference, vec_cfg):
    from guardrl.evaluate import evaluate_run

    rec = yaml.safe_load((reference[2] / "run.yaml").read_text())
    assert rec["seed"] == 2 and rec["train"]["backend"] == "vectorized" and "seeds_per_job" not in rec["train"]
    assert json_done(reference[2])["steps"] == 1000 and latest_checkpoint(reference[2]) is None
    table = evaluate_run(reference[2], vec_cfg, progress=False)
    assert len(table) == 5 * 2 * 3 and (table.query("mode == 'with_cbf'")["collision_steps"] == 0).all()


def json_done(run_dir):
    return json.loads((run_dir / "done.json").read_text())


def test_interrupted_then_uneven_checkpoints_resume_exactly(reference, vec_cfg, tmp_path, monkeypatch):
    """Stopped after step 600; then seed 1's checkpoint is lost, so seeds 0 and 2 resume at 600
    and seed 1 restarts from 0 alone until it catches up: all end as the uninterrupted run."""
    dirs = [tmp_path / f"seed{s}" for s in (0, 1, 2)]
    real_learn = VecSACLearner.learn

    def learn(self, until, bar=None):
        if until > 600:
            raise KeyboardInterrupt
        return real_learn(self, until, bar)

    monkeypatch.setattr(VecSACLearner, "learn", learn)
    with pytest.raises(KeyboardInterrupt):
        train_seeds(vec_cfg, "cbf_decay", [0, 1, 2], dirs, progress=False)
    monkeypatch.setattr(VecSACLearner, "learn", real_learn)
    assert all(latest_checkpoint(d) is not None for d in dirs) and not snapshot_path(dirs[0], 800).exists()
    shutil.rmtree(latest_checkpoint(dirs[1]))
    train_seeds(vec_cfg, "cbf_decay", [0, 1, 2], dirs, progress=False)
    for a, b in zip(reference, dirs):
        _same_runs(a, b, vec_cfg)


@pytest.mark.parametrize("sig", [signal.SIGKILL, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_killed_vectorized_job_resumes_to_the_same_snapshots(reference, vec_cfg, tmp_path, sig):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "runs" / "seed{seed}"
    cmd = [sys.executable, "-m", "guardrl.cli", "train", "--method", "cbf_decay", "--seed", "0", "1", "2",
           "--config", str(config), "--out", str(out), "--quiet"]
    first = tmp_path / "runs" / "seed0"
    kill_at_first_checkpoint(cmd, first, sig)
    assert not snapshot_path(first, 1000).exists()
    subprocess.run(cmd, check=True, timeout=300)
    for s, ref in zip((0, 1, 2), reference):
        _same_runs(ref, tmp_path / "runs" / f"seed{s}", vec_cfg)


def test_several_seeds_need_a_seed_pattern(tmp_path):
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "train", "--method", "sac", "--seed", "0", "1",
                          "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert res.returncode == 2 and "{seed}" in res.stderr
