"""The jax backend is stable-baselines3's SAC: update for update, env step for env step, rule for rule
(its runs and resume: tests/test_stacked_runs.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

pytest.importorskip("jax")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from conftest import sb3_model, sb3_moments, sb3_stepper, sb3_update_batches, tiny  # noqa: E402
from guardrl.backends.jax_sac import (  # noqa: E402
    Buffer,
    JaxSACLearner,
    _ACT,
    _consts,
    draw_scenario,
    exploration,
    init_state,
    minibatch,
    sac_update,
    seed_keys,
    to_sb3,
)
from guardrl.run_folder import load_policy  # noqa: E402
from guardrl.config_loader import from_dict  # noqa: E402
from guardrl.env import VecUnicycle, clipped_obs, goal_fits, start_fits, transition  # noqa: E402
from guardrl.config import PAPER_METHODS  # noqa: E402
from guardrl.methods import guard, spec  # noqa: E402

TOL = dict(rtol=1e-9, atol=1e-12)


# -- the update: SB3's SAC.train, element by element ---------------------------------------


@pytest.mark.parametrize("net_arch", [[64, 64], pytest.param([256, 256], marks=pytest.mark.slow)])
@pytest.mark.parametrize("n", [1, 3])
def test_updates_equal_sb3(net_arch, n, monkeypatch):
    """Seed 0 of a vmapped batch of n, fed SB3's initial weights, SB3's minibatches and its noise,
    follows SB3's own SAC.train for 100 updates in float64: every loss, weight, target weight,
    log alpha and Adam moment of the three optimisers; the other seeds see other data."""
    cfg = from_dict({"sac": {"net_arch": net_arch}})
    model = sb3_model(cfg, seed=7)
    step = sb3_stepper(model, monkeypatch)
    c = _consts(cfg)
    others = [sb3_model(cfg, seed=100 + k).policy.state_dict() for k in range(n - 1)]
    states = [init_state(c, sd, 0.0, dtype=jnp.float64) for sd in [model.policy.state_dict(), *others]]
    st = jax.tree.map(lambda *xs: jnp.stack(xs), *states)
    update = jax.jit(jax.vmap(lambda s, *d: sac_update(c, s, *d)))
    for i, batch in enumerate(sb3_update_batches(n, cfg.sac.batch_size, 100)):
        logged = step(*(x[0] for x in batch))
        st, losses = update(st, *(jnp.asarray(x) for x in batch))
        for key, value in logged.items():
            np.testing.assert_allclose(float(losses[key][0]), value, **TOL, err_msg=f"update {i}: {key}")
    seed0 = jax.tree.map(lambda x: x[0], st)
    ours, theirs = to_sb3(seed0), model.policy.state_dict()
    assert ours.keys() == theirs.keys()
    for key in theirs:
        np.testing.assert_allclose(ours[key], theirs[key].numpy(), **TOL, err_msg=key)
    np.testing.assert_allclose(float(seed0.log_alpha), model.log_ent_coef.item(), **TOL)
    for moment, field in (("exp_avg", "mu"), ("exp_avg_sq", "nu")):
        theirs_m = {**sb3_moments(model.actor, model.actor.optimizer, "actor", moment),
                    **sb3_moments(model.critic, model.critic.optimizer, "critic", moment)}
        ours_m = {**{f"actor.{k}": v for k, v in getattr(seed0.actor_opt[0], field).items()},
                  **{f"critic.{k}": v for k, v in getattr(seed0.critic_opt[0], field).items()}}
        assert ours_m.keys() == theirs_m.keys() and len(theirs_m) > 0
        for key in theirs_m:
            np.testing.assert_allclose(np.asarray(ours_m[key]), theirs_m[key].numpy(), **TOL, err_msg=f"{moment} {key}")
        np.testing.assert_allclose(float(getattr(seed0.alpha_opt[0], field)),
                                   model.ent_coef_optimizer.state[model.log_ent_coef][moment][0].item(), **TOL)
    assert int(seed0.actor_opt[0].count) == 100
    if n > 1:  # the other seeds trained on their own data
        assert not np.allclose(np.asarray(st.actor["mu.weight"][1]), np.asarray(st.actor["mu.weight"][0]))


# -- the environment and guard: the NumPy functions, traced -------------------------------


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_jnp_env_and_guard_equal_numpy(method):
    """From every state of a NumPy rollout of 4 seeds (CBF zone visited, resets included), one
    traced step of guard + transition gives the NumPy one: values to 1e-12, flags exactly."""
    cfg = from_dict({"env": {"max_steps": 60}})
    env = cfg.env
    m, p = spec(method), cfg.cbf
    venv = VecUnicycle(env, p, [3, 4, 5, 6])

    @jax.jit
    def jstep(pose, goal, obstacle, steps, omega, b):
        g = guard(m, pose, obstacle, omega, b, p, env)
        out = transition(env, p, pose, goal, obstacle, steps, g.v.astype(jnp.float32), g.omega.astype(jnp.float32))
        return vars(g), vars(out), clipped_obs(env, out.pose, goal, obstacle)

    rng = np.random.default_rng(1)
    zone_steps = 0
    for t in range(300):
        obs = venv.obs()
        omega = rng.uniform(-0.8, 0.8, 4)
        omega[::2] = np.clip(3.0 * np.arctan2(obs[::2, 3], obs[::2, 2]), -0.7, 0.7)  # steer at the obstacle
        b = 1.0 - t / 300
        state = (venv.pose.copy(), venv.goal.copy(), venv.obstacle.copy(), venv.steps.copy())
        g = guard(m, venv.pose, venv.obstacle, omega, b, p, env)
        out = venv.step(g.v.astype(np.float32), g.omega.astype(np.float32))
        gj, outj, obsj = jstep(*state, jnp.asarray(omega), jnp.asarray(b))
        for name in ("v", "omega", "omega_rl", "v_cbf", "omega_cbf", "shaping"):
            np.testing.assert_allclose(np.asarray(gj[name]), getattr(g, name), rtol=1e-12, atol=1e-12)
        for name in ("zone", "cbf_active"):
            np.testing.assert_array_equal(np.asarray(gj[name]), getattr(g, name))
        np.testing.assert_allclose(np.asarray(outj["pose"]), out.pose, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(obsj), venv.obs(), rtol=1e-6, atol=1e-6)
        for name in ("reward", "terminated", "truncated", "steps"):
            np.testing.assert_array_equal(np.asarray(outj[name]), getattr(out, name), err_msg=name)
        for name, value in out.events.items():
            np.testing.assert_allclose(np.asarray(outj["events"][name]), value, rtol=1e-12, atol=1e-12, err_msg=name)
        zone_steps += int(g.zone.sum())
        venv.reset(out.terminated | out.truncated)
    assert zone_steps > 20


def test_jax_resets_draw_the_env_law():
    """The jax reset draws only scenarios that the NumPy reset's tests accept, and covers the arena as it does."""
    cfg = from_dict({})
    env = cfg.env
    keys = jax.vmap(jax.random.fold_in, in_axes=(None, 0))(jax.random.key(0), jnp.arange(2000))
    pose, goal, obstacle = (np.asarray(x) for x in jax.jit(jax.vmap(lambda k: draw_scenario(env, cfg.cbf, k)))(keys))
    assert goal_fits(env, goal, obstacle).all() and start_fits(env, cfg.cbf, pose, goal, obstacle).all()
    assert np.abs(pose[:, :2]).max() <= env.arena_half_size and np.abs(pose[:, 2]).max() <= np.pi
    venv = VecUnicycle(env, cfg.cbf, list(range(2000)))  # the NumPy law, one draw per seed
    for ours, theirs in ((pose, venv.pose), (goal, venv.goal), (obstacle, venv.obstacle)):
        se = np.sqrt(2 / len(ours)) * theirs.std(0)  # of a difference of two means
        assert np.all(np.abs(ours.mean(0) - theirs.mean(0)) < 4 * se)
        np.testing.assert_allclose(ours.std(0), theirs.std(0), rtol=0.08)
    d_ours = np.linalg.norm(pose[:, :2] - obstacle, axis=1)
    d_theirs = np.linalg.norm(venv.pose[:, :2] - venv.obstacle, axis=1)
    assert abs(np.median(d_ours) - np.median(d_theirs)) < 0.05  # the start's rejection near the obstacle


# -- SB3's rollout rules -----------------------------------------------------------------------

TINY = tiny("jax")


@pytest.fixture(scope="module")
def jax_cfg():
    return from_dict(TINY)


def test_rollout_rules(jax_cfg):
    """On a scripted run of 300 steps (learning_starts 50): uniform warm-up actions drawn from
    the seed's stream, one update per step after learning_starts, the policy's scaled action and
    the true final observation stored, done on termination only, the ring's untouched rows zero."""
    cfg = jax_cfg
    learner = JaxSACLearner.build(cfg, "cbf_filter", [5, 6])
    ls = cfg.sac.learning_starts
    learner.learn(ls)
    assert int(learner.carry.n_updates) == 0
    keys = jax.vmap(jax.random.fold_in, in_axes=(None, 0))(seed_keys(5)[_ACT], jnp.arange(ls))
    warm = np.asarray(jax.vmap(exploration)(keys)[0])[:, 0]
    np.testing.assert_array_equal(np.asarray(learner.carry.buf.actions[0, :ls, 0]), warm)
    for until in range(2 * ls, 301, ls):  # chunks of one length: one compiled program
        learner.learn(until)
    assert int(learner.carry.n_updates) == 300 - ls  # train_freq 1, gradient_steps 1, from step ls + 1
    buf = jax.tree.map(np.asarray, learner.carry.buf)
    assert np.all(np.abs(buf.actions[:, :300]) <= 1.0) and not buf.obs[:, 300:].any()
    env = cfg.env
    reached = np.linalg.norm(buf.next_obs[:, :300, :2], axis=-1) <= env.goal_distance + 1e-6
    np.testing.assert_array_equal(buf.dones[:, :300, 0].astype(bool), reached)  # termination only
    follows = np.all(buf.obs[:, 1:300] == buf.next_obs[:, :299], axis=-1)
    # where an episode ended, the next row starts a fresh scenario: the stored next_obs is the final one
    ended = ~follows
    assert ended.sum() >= 2 and (ended.sum(axis=1) <= 300 // cfg.env.max_steps + reached.sum(axis=1) + 1).all()


def test_minibatches_are_drawn_with_replacement_from_the_filled_rows():
    cap, upper = 100, 7
    buf = Buffer(*(jnp.arange(cap, dtype=jnp.float32)[:, None] for _ in range(5)))
    rows = np.asarray(minibatch(buf, jax.random.key(3), jnp.asarray(upper), 256)[0])[:, 0]
    assert set(rows) == set(range(upper))  # every filled row, none beyond, repeats (256 > 7)


# -- runs (batch independence, resume, kills): tests/test_stacked_runs.py; here the snapshot ----------


def test_snapshot_is_the_trained_actor(jax_cfg, tmp_path):
    """The snapshot SB3 loads acts as the jax actor does (evaluation reads it unchanged)."""
    from guardrl.backends.jax_sac import actor_dist

    learner = JaxSACLearner.build(jax_cfg, "cbf_decay", [0])
    learner.learn(200)
    learner.save_snapshot(0, tmp_path / "step_200.pt")
    policy = load_policy(tmp_path / "step_200.pt")
    obs = np.random.default_rng(0).uniform(-1, 1, (64, 4)).astype(np.float32)
    with torch.no_grad():
        theirs = policy.actor(torch.from_numpy(obs), deterministic=True).numpy()
    ours = learner._seed_part(0).sac.actor
    np.testing.assert_allclose(np.tanh(np.asarray(actor_dist(ours, jnp.asarray(obs))[0])), theirs, rtol=1e-5, atol=1e-6)
    assert not np.allclose(theirs, theirs[0])  # a policy that depends on the observation


def test_checkpoint_is_plain_arrays(jax_cfg, tmp_path):
    """A checkpoint is .npz arrays (no pickle) and state.json, and loads back to the same state."""
    learner = JaxSACLearner.build(jax_cfg, "cbf_reward", [2])
    learner.learn(200)
    learner.save_checkpoint(0, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"buffer.npz", "env.npz", "learner.npz", "state.json"}
    for name in ("buffer.npz", "env.npz", "learner.npz"):
        with np.load(tmp_path / name, allow_pickle=False) as data:
            assert all(data[k].dtype != object for k in data)
    again = JaxSACLearner.load(jax_cfg, "cbf_reward", [2], [tmp_path])
    assert again.num_timesteps == 200
    for a, b in zip(jax.tree.leaves(learner.carry), jax.tree.leaves(again.carry)):
        if jnp.issubdtype(a.dtype, jax.dtypes.prng_key):
            a, b = jax.random.key_data(a), jax.random.key_data(b)
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.slow  # two more compiled programs
def test_vmap_over_seeds_equals_the_loop_up_to_rounding(jax_cfg):
    """The GPU layout (seeds ``vmap``-ped) runs the same per-seed code as the CPU loop: after 10
    updates its weights and buffers agree with the loop's to float32 rounding."""
    runs = {}
    for axis in ("map", "vmap"):
        learner = JaxSACLearner.build(jax_cfg, "cbf_filter", [3, 4])
        learner.seed_axis = axis
        learner.learn(jax_cfg.sac.learning_starts + 10)
        runs[axis] = learner
    np.testing.assert_allclose(np.asarray(runs["map"].carry.buf.obs), np.asarray(runs["vmap"].carry.buf.obs),
                               rtol=1e-5, atol=1e-6)
    for k in range(2):
        a, b = to_sb3(runs["map"]._seed_part(k).sac), to_sb3(runs["vmap"]._seed_part(k).sac)
        for key in a:
            np.testing.assert_allclose(a[key], b[key], rtol=1e-4, atol=1e-5, err_msg=key)
    assert int(runs["vmap"].carry.n_updates) == 10


# -- train.seed_axis: vmap, opt-in on CPU --------------------------------------------------------------


def _ten_updates(seed_axis: str) -> dict:
    """Three seeds of cbf_filter in one job, 60 steps: 10 updates after learning_starts 50."""
    return tiny("jax", sac={"learning_starts": 50}, values={"fractions": [1.0]},
                train={"total_steps": 60, "eval_every": 60, "checkpoint_every": 60, "seeds_per_job": 3,
                       "seed_axis": seed_axis}) | {"seeds": [0, 1, 2], "trajectories": {"seed": 0}}


@pytest.mark.slow  # two programs to compile: ~35 s on an idle core
def test_vmap_equals_map_to_float_rounding_over_ten_updates(tmp_path):
    from guardrl.train import train_seeds

    runs = {}
    for axis in ("map", "vmap"):
        outs = [tmp_path / axis / f"seed{s}" for s in range(3)]
        train_seeds(from_dict(_ten_updates(axis)), "cbf_filter", [0, 1, 2], outs, progress=False)
        runs[axis] = [torch.load(o / "snapshots" / "step_000000060.pt", weights_only=True)["state_dict"] for o in outs]
    for m, v in zip(runs["map"], runs["vmap"]):
        for key in m:
            np.testing.assert_allclose(v[key].numpy(), m[key].numpy(), rtol=1e-4, atol=1e-6, err_msg=key)
    first = runs["map"][0]["actor.latent_pi.0.weight"]
    assert not torch.equal(first, runs["map"][1]["actor.latent_pi.0.weight"])  # the seeds differ


def test_with_vmap_seeds_per_job_is_part_of_a_runs_identity():
    from guardrl.identity import mismatch, run_identity

    vmap, mapped = from_dict(_ten_updates("vmap")), from_dict(_ten_updates("map"))
    assert run_identity(vmap, "sac", 0)["train"]["seeds_per_job"] == 3
    assert run_identity(vmap, "sac", 0)["train"]["seed_axis"] == "vmap"
    assert "seeds_per_job" not in run_identity(mapped, "sac", 0)["train"]
    assert "seed_axis" not in run_identity(mapped, "sac", 0)["train"]  # runs recorded before the key: the same
    regrouped = from_dict(_ten_updates("vmap") | {"train": {**_ten_updates("vmap")["train"], "seeds_per_job": 1}})
    assert any("seeds_per_job" in d for d in mismatch(run_identity(vmap, "sac", 0), run_identity(regrouped, "sac", 0)))
    mapped_regrouped = from_dict(_ten_updates("map") | {"train": {**_ten_updates("map")["train"], "seeds_per_job": 1}})
    assert not mismatch(run_identity(mapped, "sac", 0), run_identity(mapped_regrouped, "sac", 0))


@pytest.mark.parametrize("change, named", [
    ({"train": {"backend": "vectorized"}}, "for a jax backend"),
    ({"seeds": [0, 1, 2, 3], "trajectories": {"seed": 0}}, "split into jobs of exactly"),
])
def test_vmap_is_refused_where_its_bits_would_be_ambiguous(change, named):
    from guardrl.config import ConfigError

    base = _ten_updates("vmap")
    cfg = {**base, **{k: ({**base[k], **v} if isinstance(v, dict) and k in base else v) for k, v in change.items()}}
    with pytest.raises(ConfigError, match=named):
        from_dict(cfg)


def test_a_vmap_job_of_another_size_is_refused_before_any_folder(tmp_path):
    from guardrl.config import ConfigError
    from guardrl.train import train_seeds

    with pytest.raises(ConfigError, match="exactly train.seeds_per_job"):
        train_seeds(from_dict(_ten_updates("vmap")), "sac", [0, 1], [tmp_path / "a", tmp_path / "b"], progress=False)
    assert not (tmp_path / "a").exists()
