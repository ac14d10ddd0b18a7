"""Faults and bad input: a second writer, damaged checkpoints, lost run.yaml, superseded runs,
unsafe snapshots, bad values, and SIGKILL at random moments. Both backends where it applies."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from conftest import kill_at_first_checkpoint, random_states, tiny, train_interrupted
from guardrl.cbf import CBFParams, barrier_gradient, safe_action
from guardrl.run_folder import (
    RunConfigMismatch,
    RunFolderBusy,
    latest_checkpoint,
    load_policy,
    run_lock,
    snapshot_path,
    verify_outputs,
)
from guardrl.cli import main
from guardrl.config import ConfigError, workflow_config
from guardrl.config_loader import from_dict, load_config
from guardrl.evaluate import evaluate_run
from guardrl.workflow_glue import stale_runs, supersede
from guardrl.train import train_seeds

#: The backends every fault is tried on. The default run tries them on ``vectorized``: the
#: manifest, lock and resume code it exercises is the one every backend shares; the same faults
#: on sb3's and jax's own state files (jax: each training process compiles its loop first) run
#: in the slow suite.
BACKENDS = (pytest.param("sb3", marks=pytest.mark.slow), "vectorized", pytest.param("jax", marks=pytest.mark.slow))


def same_snapshots(a: Path, b: Path, steps: list[int]) -> bool:
    for step in steps:
        wa = torch.load(snapshot_path(a, step), weights_only=True)["state_dict"]
        wb = torch.load(snapshot_path(b, step), weights_only=True)["state_dict"]
        if wa.keys() != wb.keys() or any(not torch.equal(wa[k], wb[k]) for k in wa):
            return False
    return True


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request):
    return request.param


@pytest.fixture(scope="module")
def reference(backend, tmp_path_factory):
    """An uninterrupted tiny cbf_filter run of seed 5."""
    cfg = from_dict(tiny(backend))
    out = tmp_path_factory.mktemp(f"ref_{backend}") / "seed5"
    train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    return cfg, out


def config_file(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def train_cmd(cfg_file: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "guardrl.cli", "train", "--method", "cbf_filter", "--seed", "5",
            "--config", str(cfg_file), "--out", str(out), "--quiet"]


# -- one writer per run folder --------------------------------------------------------------------


def test_a_second_writer_is_refused_naming_folder_and_holder(backend, tmp_path):
    cfg = from_dict(tiny(backend))
    out = tmp_path / "run"
    with run_lock(out, ["the", "first", "writer"]):
        with pytest.raises(RunFolderBusy, match=r"(?s)run.*first writer"):
            train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    assert not (out / "run.yaml").exists() and not (out / "provenance.json").exists()
    train_seeds(cfg, "cbf_filter", [5], [out], progress=False)  # released: now it trains
    assert (out / "done.json").exists()
    assert len(json.loads((out / "provenance.json").read_text())) == 1  # no start lost, none doubled


@pytest.mark.slow
def test_two_concurrent_trainings_one_refused_at_once(tmp_path):
    cfg_file = config_file(tmp_path, tiny("sb3"))
    out = tmp_path / "run"
    first = subprocess.Popen(train_cmd(cfg_file, out), stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / "run.yaml").exists() and time.time() < deadline:
        time.sleep(0.02)
    second = subprocess.run(train_cmd(cfg_file, out), capture_output=True, text=True, timeout=60)
    first.communicate(timeout=300)
    assert second.returncode == 2 and "another process" in second.stderr and str(out) in second.stderr
    assert first.returncode == 0 and (out / "done.json").exists()


def test_the_lock_dies_with_its_holder(tmp_path):
    out = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from guardrl.run_folder import run_lock\n"
                               f"with run_lock({str(out)!r}):\n    print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(RunFolderBusy, match=str(holder.pid)):
        with run_lock(out):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=30)
    with run_lock(out):  # free again
        pass


def test_ctrl_c_in_train_is_one_line_and_the_same_command_resumes(tmp_path):
    """Issue 45, case 13: Ctrl-C printed a KeyboardInterrupt traceback (rc 1)."""
    out = tmp_path / "run"
    cmd = train_cmd(config_file(tmp_path, tiny("vectorized")), out)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while latest_checkpoint(out) is None and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted: the same command resumes" in err
    subprocess.run(cmd, check=True, capture_output=True)
    assert (out / "done.json").exists()


# -- damaged checkpoints --------------------------------------------------------------------------


def killed_at_checkpoint(backend: str, tmp_path: Path) -> tuple[Path, list[str]]:
    cfg_file = config_file(tmp_path, tiny(backend))
    out = tmp_path / "run"
    cmd = train_cmd(cfg_file, out)
    kill_at_first_checkpoint(cmd, out, signal.SIGKILL)
    assert latest_checkpoint(out) is not None and not (out / "done.json").exists()
    return out, cmd


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncate", pytest.param("garbage", marks=pytest.mark.slow),
                                    pytest.param("delete", marks=pytest.mark.slow)])
def test_a_damaged_checkpoint_is_named_kept_aside_and_the_run_ends_the_same(reference, backend, damage, tmp_path):
    cfg, ref = reference
    out, cmd = killed_at_checkpoint(backend, tmp_path)
    folder = latest_checkpoint(out)
    victim = max((p for p in folder.iterdir() if p.name != "MANIFEST.json"), key=lambda p: p.stat().st_size)
    if damage == "truncate":
        victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])
    elif damage == "garbage":
        victim.write_bytes(os.urandom(victim.stat().st_size))
    else:
        victim.unlink()
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert victim.name in res.stderr and "damaged" in res.stderr
    kept = list((out / "damaged").iterdir())
    assert len(kept) == 1 and (damage == "delete" or (kept[0] / victim.name).exists())
    assert same_snapshots(ref, out, cfg.snapshot_steps())


@pytest.mark.slow
def test_a_checkpoint_that_matches_its_manifest_but_does_not_load_is_kept_aside(reference, backend, tmp_path,
                                                                                caplog):
    from guardrl.run_folder import replace_dir

    cfg, ref = reference
    out, _ = killed_at_checkpoint(backend, tmp_path)
    folder = latest_checkpoint(out)
    staging = out / "rewritten"
    folder.rename(staging)
    (staging / "MANIFEST.json").unlink()
    victim = next(p for p in staging.iterdir() if p.suffix in (".zip", ".pt") or p.name == "learner.npz")
    victim.write_bytes(b"not a checkpoint")
    replace_dir(staging, out / "checkpoint")  # a valid manifest of a bad file
    with caplog.at_level(logging.WARNING):
        train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    assert "does not load" in caplog.text and (out / "damaged").exists()
    assert same_snapshots(ref, out, cfg.snapshot_steps())


# -- refusals of run folders ----------------------------------------------------------------------


def test_a_folder_with_training_output_but_no_run_yaml_is_refused(reference, backend, tmp_path):
    cfg, _ = reference
    out, _ = killed_at_checkpoint(backend, tmp_path)
    (out / "run.yaml").unlink()
    other = from_dict(tiny(backend, sac={"batch_size": 16}))
    with pytest.raises(RunConfigMismatch, match="no readable run.yaml"):
        train_seeds(other, "cbf_filter", [5], [out], progress=False)
    assert not (out / "run.yaml").exists()


@pytest.mark.slow
def test_a_changed_scale_names_the_supersede_command_which_moves_runs_aside(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "workflow/config").mkdir(parents=True)
    old = {**tiny("vectorized"), "scale": "mine", "seeds": [0, 1], "methods": ["sac"]}
    new = {**old, "sac": {**old["sac"], "batch_size": 16}}
    runs = [Path(f"results/mine/base/runs/sac/seed{s}") for s in (0, 1)]
    train_seeds(from_dict(old), "sac", [0, 1], runs, progress=False)
    (tmp_path / "workflow/config/mine.yaml").write_text(yaml.safe_dump(new))
    with pytest.raises(RunConfigMismatch, match="guardrl supersede --all"):
        train_seeds(from_dict(new), "sac", [0, 1], runs, progress=False)
    assert stale_runs("results/mine", load_config("workflow/config/mine.yaml")) == runs
    assert main(["supersede", "results/mine"]) == 0
    assert not runs[0].exists() and (tmp_path / "results/mine/superseded/base/runs/sac/seed0/done.json").exists()
    train_seeds(from_dict(new), "sac", [0, 1], runs, progress=False)  # the rerun proceeds
    assert stale_runs("results/mine", load_config("workflow/config/mine.yaml")) == []
    moved = supersede([runs[0]])  # a second time: kept beside the first, never over it
    assert moved[0][1].name == "seed0.1"


@pytest.mark.slow
def test_the_refusals_hint_works_as_printed_from_anywhere_after_an_override(tmp_path, monkeypatch):
    """Issue 20, item 1: a training key changed by an override (not in the scale file) is refused
    with one command for all of the job's folders; run as printed from another directory, it moves
    exactly them, and the rerun proceeds. ``--set`` judges runs against the scale plus overrides."""
    import shlex

    monkeypatch.chdir(tmp_path)
    (tmp_path / "workflow/config").mkdir(parents=True)
    scale = {**tiny("vectorized"), "scale": "mine", "seeds": [0, 1], "methods": ["sac"]}
    (tmp_path / "workflow/config/mine.yaml").write_text(yaml.safe_dump(scale))
    runs = [Path(f"results/mine/base/runs/sac/seed{s}") for s in (0, 1)]
    train_seeds(from_dict(scale), "sac", [0, 1], runs, progress=False)
    overridden = {**scale, "sac": {**scale["sac"], "batch_size": 16}}
    assert main(["supersede", "results/mine"]) == 0 and all(r.exists() for r in runs)  # the scale file alone: not stale
    assert main(["supersede", "results/mine", "--set", "sac={batch_size: 16}"]) == 0
    assert not any(r.exists() for r in runs)  # judged against the scale file plus the override: both stale
    train_seeds(from_dict(overridden), "sac", [0, 1], runs, progress=False)
    with pytest.raises(RunConfigMismatch) as refused:
        train_seeds(from_dict(scale), "sac", [0, 1], runs, progress=False)
    message = str(refused.value)
    assert message.count("guardrl supersede") == 1 and "2 of this job's run folders" in message
    assert "sac.batch_size" in message and "sac.batch_size" in refused.value.problem
    assert [p.resolve() for p in refused.value.folders] == [r.resolve() for r in runs]
    import pickle

    assert str(pickle.loads(pickle.dumps(refused.value))) == message  # crosses process boundaries whole
    command = shlex.split(message.rsplit(" with: ", 1)[1])
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert command[:2] == ["guardrl", "supersede"] and main(command[1:]) == 0
    monkeypatch.chdir(tmp_path)
    assert not any(r.exists() for r in runs)
    train_seeds(from_dict(scale), "sac", [0, 1], runs, progress=False)  # the rerun proceeds


def test_evaluation_refuses_a_run_of_another_length(reference, backend):
    cfg, ref = reference
    shorter = from_dict(tiny(backend, train={"total_steps": 400}, values={"fractions": [0.5, 1.0]}))
    with pytest.raises(ConfigError, match="train"):
        evaluate_run(ref, shorter, progress=False)


def test_a_run_folder_copied_into_another_seeds_place_is_refused_by_every_reader(reference, backend, tmp_path):
    """Issue 33: `cp -a runs/sac/seed0 runs/sac/seed1` was evaluated as seed 0's rows under seed 1's
    file. Evaluation, value maps and trajectories read a run through `read_run`, which now checks
    the folder's place in the layout against its record; the run in its own place still reads."""
    import shutil

    from guardrl.evaluate import read_run

    cfg, ref = reference
    runs = tmp_path / "results" / "laptop" / "base" / "runs" / "cbf_filter"
    shutil.copytree(ref, runs / "seed5")
    assert read_run(runs / "seed5", cfg)["seed"] == 5
    shutil.copytree(ref, runs / "seed1")
    with pytest.raises(ConfigError, match=r"cbf_filter seed 5 .*not cbf_filter seed 1"):
        evaluate_run(runs / "seed1", cfg, progress=False)
    shutil.copytree(ref, runs.parent / "sac" / "seed5")
    with pytest.raises(ConfigError, match="not sac seed 5"):
        read_run(runs.parent / "sac" / "seed5", cfg)
    assert read_run(ref, cfg)["seed"] == 5  # a folder outside the layout: its record alone


def test_values_at_a_step_without_a_snapshot_names_the_steps_there_are(reference, backend, tmp_path, caplog):
    """Issue 33: `guardrl values --step 123` said the snapshot was "not in the manifest" and advised
    superseding a healthy run; it now names the steps that exist. A step named twice is one."""
    import pandas as pd

    from guardrl.run_folder import snapshot_steps_on_disk

    cfg, ref = reference
    cfg_file = config_file(tmp_path, tiny(backend))
    steps = snapshot_steps_on_disk(ref)
    with caplog.at_level(logging.ERROR):
        assert main(["values", "--run", str(ref), "--config", str(cfg_file), "--step", "123",
                     "--out", str(tmp_path / "v.csv")]) == 2
    said = caplog.text
    assert "no snapshot at step 123" in said and str(steps[0]) in said and "supersede" not in said
    out = tmp_path / "twice.csv"
    assert main(["values", "--run", str(ref), "--config", str(cfg_file), "--step", str(steps[-1]), "--step",
                 str(steps[-1]), "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert not table.duplicated().any() and set(table["step"]) == {steps[-1]}


@pytest.mark.parametrize("where", ["log", "snapshot"])
def test_a_stop_at_the_final_log_or_snapshot_write_ends_with_the_same_log(reference, backend, where, tmp_path,
                                                                          monkeypatch):
    """Issue 33: killed (or out of disk) between the final snapshot and the final log write, the
    rerun said "complete, nothing to do" and sealed a log with rows missing. The shared loop now
    writes the log's rows before the snapshot, so a run with every snapshot has its whole log;
    a stop at either write (injected here on the shared loop: the last call raises, as ENOSPC or
    a kill would end it) resumes to the uninterrupted run's log and snapshots."""
    import guardrl.train as train_module

    cfg, ref = reference
    steps = cfg.snapshot_steps()
    out = tmp_path / "seed5"
    if where == "log":
        real, calls = train_module._write_log, []

        def failing(run_dir, rows):
            calls.append(1)
            if len(calls) == len(steps):
                raise OSError(28, "No space left on device (injected)")
            return real(run_dir, rows)

        monkeypatch.setattr(train_module, "_write_log", failing)
    else:
        from guardrl.backends import backend as learner_class

        cls = learner_class(backend)
        real, calls = cls.save_snapshot, []

        def failing(self, k, path):
            calls.append(1)
            if len(calls) == len(steps):
                raise OSError(28, "No space left on device (injected)")
            return real(self, k, path)

        monkeypatch.setattr(cls, "save_snapshot", failing)
    with pytest.raises(OSError, match="injected"):
        train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    monkeypatch.undo()
    train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    assert (out / "train_log.csv").read_bytes() == (ref / "train_log.csv").read_bytes()
    assert same_snapshots(out, ref, steps) and (out / "done.json").exists()


@pytest.mark.slow  # trains twice through the CLI
def test_a_full_disk_during_a_checkpoint_is_one_line_and_the_run_resumes(reference, backend, tmp_path,
                                                                          monkeypatch, caplog):
    """Issue 33: a full disk during a checkpoint was a three-level traceback. It is one line naming
    what was written, where and at which step, and the checkpoint that is intact; the half-written
    checkpoint is removed, and the same command again ends with the uninterrupted run's bits."""
    from guardrl.backends import backend as learner_class

    cfg, ref = reference
    data = tiny(backend)
    cfg_file = config_file(tmp_path, data)
    out = tmp_path / "seed5"
    cls = learner_class(backend)
    real, calls = cls.save_checkpoint, []

    def failing(self, k, folder):
        calls.append(1)
        if len(calls) == 2:  # the second checkpoint: the first is on disk
            (Path(folder) / "partial.bin").write_bytes(b"x" * 1000)
            raise OSError(28, "No space left on device")
        return real(self, k, folder)

    monkeypatch.setattr(cls, "save_checkpoint", failing)
    args = ["train", "--method", "cbf_filter", "--seed", "5", "--config", str(cfg_file), "--out", str(out), "--quiet"]
    with caplog.at_level(logging.ERROR):
        assert main(args) == 2
    (line,) = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    first = cfg.train.checkpoint_every
    assert "No space left on device writing the resume checkpoint of" in line and str(out) in line
    assert f"at step {2 * first}" in line and f"resume checkpoint: step {first}" in line and "\n" not in line
    assert not (out / "checkpoint.tmp").exists() and latest_checkpoint(out) is not None
    monkeypatch.undo()
    assert main(args) == 0
    assert (out / "train_log.csv").read_bytes() == (ref / "train_log.csv").read_bytes()
    assert same_snapshots(out, ref, cfg.snapshot_steps())


def test_another_checkpoint_interval_neither_refuses_nor_retrains_a_finished_run(reference, backend):
    """Issue 33 (case 7): changing checkpoint_every refused a finished run. It changes no number."""
    from dataclasses import replace

    cfg, ref = reference
    def outputs():  # what training computed (a start appends to provenance.json and rewrites done.json)
        files = [*ref.glob("snapshots/*"), *(ref / n for n in ("train_log.csv", "run.yaml", "outputs.json"))]
        return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in files}

    before = outputs()
    other = replace(cfg, train=replace(cfg.train, checkpoint_every=2 * cfg.train.checkpoint_every))
    train_seeds(other, "cbf_filter", [5], [ref], progress=False)  # the same run, complete: nothing to do
    assert outputs() == before and len(before) > 3


def test_supersede_refuses_a_folder_being_read_and_a_reader_names_a_superseded_one(reference, backend, tmp_path):
    """Issue 33: supersede moved a folder an evaluation was reading (which then failed with
    "run.yaml is missing"). Readers hold a shared lock while they read; supersede takes it
    exclusively, so it refuses a folder being read, and a reader that finds its folder moved
    says it was superseded."""
    import shutil

    from guardrl.run_folder import reading

    cfg, ref = reference
    run = tmp_path / "results" / "laptop" / "base" / "runs" / "cbf_filter" / "seed5"
    shutil.copytree(ref, run)
    with reading(run), reading(run):  # readers share the lock
        with pytest.raises(RunFolderBusy, match="read by another process"):
            supersede([run])
        assert run.exists()
    assert len(evaluate_run(run, cfg, progress=False))  # released: the run reads as before
    supersede([run])
    with pytest.raises(RunFolderBusy, match="was superseded"):
        evaluate_run(run, cfg, progress=False)
    with run_lock(tmp_path / "writing", ["guardrl", "train"]):
        with pytest.raises(RunFolderBusy, match="guardrl train"):
            with reading(tmp_path / "writing"):
                pass


# -- snapshots are read without unpickling --------------------------------------------------------


class _Payload:
    def __reduce__(self):
        return (os.system, ("touch PWNED",))


def test_snapshots_load_weights_only_and_refuse_pickled_code(reference, tmp_path, monkeypatch):
    cfg, ref = reference
    policy = load_policy(snapshot_path(ref, cfg.train.total_steps))
    assert policy.actor.latent_pi[0].in_features == 4
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.pt"
    torch.save({"format": "guardrl-sac-policy/1", "state_dict": _Payload()}, bad)
    with pytest.raises(ValueError, match="not a readable policy snapshot"):
        load_policy(bad)
    assert not (tmp_path / "PWNED").exists()


@pytest.mark.slow
def test_resume_state_holds_no_pickle(reference, backend, tmp_path):
    out, _ = killed_at_checkpoint(backend, tmp_path)
    names = {p.name for p in latest_checkpoint(out).iterdir()}
    assert not any(n.endswith(".pkl") and n != "replay_buffer.pkl" for n in names), names
    assert "MANIFEST.json" in names


# -- config values ---------------------------------------------------------------------------------


@pytest.mark.parametrize("override, named", [
    ({"train": {"total_steps": 400.0}}, "total_steps"),
    ({"seeds": [2**40]}, "seeds"),
    ({"env": {"collision_reward": float("-inf")}}, "collision_reward"),
    ({"env": {"goal_reward": float("nan")}}, "goal_reward"),
    ({"env": {"dt": float("inf")}}, "dt"),
    ({"sac": {"learning_rate": float("inf")}}, "learning_rate"),
    ({"values": {"goal": [float("inf"), 0.5]}}, "values.goal"),
    ({"robot": {"track": float("nan")}}, "robot.track"),
    ({"train": {"total_steps": 1000, "eval_every": 200, "checkpoint_every": 2000}}, "checkpoint_every"),
    ({"train": {"backend": "jax", "device": "mps"}}, "train.device"),
])
def test_bad_values_are_refused_at_parse_time_naming_the_key(override, named, tmp_path):
    with pytest.raises(ConfigError, match=named.replace(".", r"\.")):
        from_dict(override)
    cfg_file = tmp_path / "bad.yaml"
    cfg_file.write_text(yaml.safe_dump(override))
    out = tmp_path / "run"
    assert main(["train", "--method", "sac", "--seed", "0", "--config", str(cfg_file), "--out", str(out)]) == 2
    assert not out.exists()


def test_nested_and_list_overrides_are_read_as_yaml_and_errors_name_them(tmp_path):
    scale = config_file(tmp_path, {"scale": "s", "train": {"total_steps": 1000, "eval_every": 200,
                                                             "checkpoint_every": 200}})
    data, source = workflow_config(scale, [], {"train": {"total_steps": "400", "eval_every": "200",
                                                        "checkpoint_every": "200"}, "seeds": ["0", "3"]})
    assert data["train"] == {"total_steps": 400, "eval_every": 200, "checkpoint_every": 200} and data["seeds"] == [0, 3]
    data, _ = workflow_config(scale, [], {"train": "{eval_every: 100}"})
    assert data["train"] == {"total_steps": 1000, "eval_every": 100, "checkpoint_every": 200}
    data, source = workflow_config(scale, [], {"train": {"total_steps": "400.0"}})
    with pytest.raises(ConfigError, match=r"--config train=.*total_steps"):
        from_dict(data, source=source)


@pytest.mark.parametrize("text, named", [("train: {total_steps: 5\n", "line"), (None, "directory")])
def test_unreadable_config_files_give_one_line_errors(text, named, tmp_path, caplog):
    path = tmp_path / "cfg.yaml"
    if text is None:
        path.mkdir()
    else:
        path.write_text(text)
    assert main(["train", "--method", "sac", "--seed", "0", "--config", str(path), "--out", str(tmp_path / "r")]) == 2
    errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and named in errors[0] and str(path) in errors[0] and "\n" not in errors[0]


def test_demo_refuses_zero_episodes(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["demo", "--out", "x.pdf", "--episodes", "0"])
    assert exit_.value.code == 2 and "--episodes" in capsys.readouterr().err


# -- the QP on every valid parameter set -------------------------------------------------------------


@pytest.mark.parametrize("draw", range(8))
def test_closed_form_equals_cvxpy_for_random_valid_params(draw):
    """Property test: random valid CBFParams and env boxes, half of them with a zero-width v box (v_min == v_des)."""
    from guardrl.config import EnvConfig

    rng = np.random.default_rng(1000 + draw)
    v_des = float(rng.uniform(0.05, 0.5))
    params = CBFParams(delta=float(rng.uniform(0.1, 0.6)), eps=float(rng.uniform(0.01, 0.3)),
                       gamma=float(10 ** rng.uniform(-1, 0.7)), kappa=float(10 ** rng.uniform(0, 3)))
    box = EnvConfig(v_des=v_des, omega_max=float(rng.uniform(0.2, 2.0)),
                    v_min=v_des if draw % 2 == 0 else float(rng.uniform(0, v_des)))
    s = random_states(45, seed=draw, params=params, box=box)
    v_c, w_c = safe_action(s["pose"], s["obstacle"], s["omega_rl"], params, box, "closed_form")
    v_r, w_r = safe_action(s["pose"], s["obstacle"], s["omega_rl"], params, box, "cvxpy")
    h, a_v, a_w = barrier_gradient(s["pose"], s["obstacle"], params)
    margin_c, margin_r = a_v * v_c + a_w * w_c + params.gamma * h, a_v * v_r + a_w * w_r + params.gamma * h
    assert np.all(margin_c >= np.minimum(margin_r, 0) - 1e-9)  # never more violation than the reference
    np.testing.assert_allclose(v_c, v_r, atol=1e-4)
    np.testing.assert_allclose(w_c, w_r, atol=1e-4)


# -- SIGKILL at random moments ---------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("backend_name", BACKENDS)
def test_sigkill_at_random_moments_ends_with_the_same_snapshots(backend_name, tmp_path):
    """Kill a tiny training 12 times at seeded random moments, restarting it each time, then let
    it finish: the snapshots equal an uninterrupted run's. Each kill is drawn among: the moment a
    given snapshot appears, while a snapshot or checkpoint is being written (a ``.tmp`` on disk),
    and a random delay after a snapshot. Prints where each kill landed."""
    data = tiny(backend_name, train={"total_steps": 2000, "eval_every": 100, "checkpoint_every": 200})
    cfg = from_dict(data)
    ref = tmp_path / "ref"
    train_seeds(cfg, "cbf_filter", [5], [ref], progress=False)
    out = tmp_path / "run"
    cmd = train_cmd(config_file(tmp_path, data), out)
    rng = np.random.default_rng(20261213)
    steps = cfg.snapshot_steps()[:-1]

    def writing() -> list[str]:
        return sorted(p.name for p in out.rglob("*.tmp*")) if out.exists() else []

    landed = []
    for _ in range(12):
        todo = [s for s in steps if not snapshot_path(out, s).exists()]
        if not todo:
            break
        kind, step = str(rng.choice(["at_snapshot", "while_writing", "after_delay"])), int(rng.choice(todo[:3]))
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 120
        while proc.poll() is None and time.time() < deadline:
            if kind == "while_writing" and writing() or kind != "while_writing" and snapshot_path(out, step).exists():
                break
            time.sleep(0.0005)
        if kind == "after_delay":
            time.sleep(float(rng.uniform(0.0, 0.5)))
        seen = writing()
        at = max([s for s in cfg.snapshot_steps() if snapshot_path(out, s).exists()], default=0)
        if proc.poll() is not None:
            landed.append(f"{kind}: finished first")
            continue
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        landed.append(f"{kind} ({step}): last snapshot {at}" + (f", writing {seen}" if seen else ""))
    subprocess.run(cmd, check=True, timeout=300, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print(f"\n{backend_name}: {len(landed)} kills:\n  " + "\n  ".join(landed))
    assert sum("finished first" not in k for k in landed) >= 6
    assert same_snapshots(ref, out, cfg.snapshot_steps())


def test_supersede_never_moves_a_folder_being_written(tmp_path):
    """A run lock held by another process (here a child holding it, as a training job does) stops
    supersede before anything moves; the error names the holder (issue 20, item 2)."""
    runs = [tmp_path / "mine" / f"seed{s}" for s in (5, 6)]
    for run in runs:
        run.mkdir(parents=True)
        (run / "done.json").write_text("{}")
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from pathlib import Path; "
                               "from guardrl.run_folder import run_lock\n"
                               f"with run_lock(Path({str(runs[1])!r}), ['holder-job']):\n"
                               "    print('held', flush=True); time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderBusy, match="holder-job"):
            supersede(runs)
        assert all(run.exists() for run in runs) and not (tmp_path / "mine" / "superseded").exists()
        assert main(["supersede", str(tmp_path / "mine"), "--all"]) == 2 and runs[0].exists()
    finally:
        holder.kill()
        holder.wait()
    assert [dst.name for _, dst in supersede(runs)] == ["seed5", "seed6"]  # released: both move


def test_supersede_all_moves_any_run_folder_aside(reference, backend, tmp_path):
    import shutil

    _, ref = reference
    run = tmp_path / "mine" / "seed5"
    shutil.copytree(ref, run)
    assert main(["supersede", str(tmp_path / "mine"), "--all"]) == 0
    assert not run.exists() and (tmp_path / "mine" / "superseded" / "seed5" / "done.json").exists()


# -- a finished run's outputs damaged afterwards (issue 20, item 4) --------------------------------


#: The manifest checks live in guardrl.train and guardrl.run_folder, above the backends: tried on one.
DAMAGE_BACKEND = "vectorized"


@pytest.fixture(scope="module")
def finished_reference(tmp_path_factory):
    cfg = from_dict(tiny(DAMAGE_BACKEND))
    out = tmp_path_factory.mktemp("finished") / "seed5"
    train_seeds(cfg, "cbf_filter", [5], [out], progress=False)
    return cfg, out


@pytest.fixture
def finished(finished_reference, tmp_path):
    """A copy of a finished run (with its done.json manifest) to damage."""
    import shutil

    cfg, ref = finished_reference
    run = tmp_path / "seed5"
    shutil.copytree(ref, run)
    return cfg, run


@pytest.mark.parametrize("damage", ["truncated", pytest.param("zero-filled", marks=pytest.mark.slow),
                                    pytest.param("from another run", marks=pytest.mark.slow)])
def test_a_damaged_snapshot_of_a_finished_run_is_named_by_training_and_evaluation(finished, damage, tmp_path):
    from guardrl.run_folder import DamagedRun

    cfg, run = finished
    snap = snapshot_path(run, cfg.snapshot_steps()[1])
    data = snap.read_bytes()
    if damage == "truncated":
        snap.write_bytes(data[: len(data) // 2])
    elif damage == "zero-filled":
        snap.write_bytes(bytes(len(data)))
    else:  # the same step of another seed: a valid snapshot, but not this run's
        train_seeds(cfg, "cbf_filter", [6], [tmp_path / "seed6"], progress=False)
        snap.write_bytes(snapshot_path(tmp_path / "seed6", cfg.snapshot_steps()[1]).read_bytes())
    with pytest.raises(DamagedRun, match=rf"{snap.name}.*guardrl supersede --all {run.resolve()}"):
        train_seeds(cfg, "cbf_filter", [5], [run], progress=False)  # not "complete, nothing to do"
    with pytest.raises(DamagedRun, match=snap.name):
        evaluate_run(run, cfg, progress=False)
    assert main(["supersede", "--all", str(run)]) == 0 and not run.exists()
    train_seeds(cfg, "cbf_filter", [5], [run], progress=False)  # the way out: re-made ...
    verify_outputs(run)  # ... and intact


def test_a_damaged_training_log_or_run_yaml_is_named(finished):
    from guardrl.run_folder import DamagedRun

    cfg, run = finished
    log = run / "train_log.csv"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:-2]))  # two episodes lost
    with pytest.raises(DamagedRun, match="train_log.csv"):
        train_seeds(cfg, "cbf_filter", [5], [run], progress=False)
    log.write_text("".join(lines))
    (run / "run.yaml").write_text("")
    with pytest.raises(ConfigError, match="run.yaml is empty or not a run's config"):
        evaluate_run(run, cfg, progress=False)


@pytest.mark.parametrize("damage", ["zero-filled", "truncated"])
def test_a_damaged_training_log_is_refused_on_resume(damage, tmp_path, monkeypatch):
    """Mid-run (a checkpoint, no done.json): a zero-filled log once gave a raw KeyError, a truncated one
    silently lost rows; the checkpoint now records how many rows the log held."""
    from guardrl.run_folder import DamagedRun

    cfg = from_dict(tiny(DAMAGE_BACKEND))
    run = tmp_path / "run"
    train_interrupted(cfg, "cbf_filter", [5], [run], monkeypatch, after=600)
    log = run / "train_log.csv"
    lines = log.read_text().splitlines(keepends=True)
    assert len(lines) > 3
    log.write_bytes(bytes(log.stat().st_size) if damage == "zero-filled" else "".join(lines[:-2]).encode())
    with pytest.raises(DamagedRun, match=r"train_log\.csv"):
        train_seeds(cfg, "cbf_filter", [5], [run], progress=False)


def test_a_resume_checks_each_checkpoint_once(tmp_path, monkeypatch):
    """Checking a checkpoint hashes its files (the replay buffer among them): a resume does it once
    per run and pass, not again for the bar, the load and the log."""
    import guardrl.run_folder as ck

    cfg = from_dict(tiny(DAMAGE_BACKEND))
    runs = [tmp_path / "a", tmp_path / "b"]
    train_interrupted(cfg, "cbf_filter", [5, 6], runs, monkeypatch, after=600)
    checked = []
    real = ck._check_manifest
    monkeypatch.setattr(ck, "_check_manifest", lambda folder: checked.append(folder.parent.name) or real(folder))
    train_seeds(cfg, "cbf_filter", [5, 6], runs, progress=False)
    assert sorted(checked) == ["a", "b"]
    verify_outputs(runs[0])


def test_a_deleted_done_json_loses_nothing_else(finished):
    """Snakemake deletes a train job's output (done.json) before it reruns the job, also when the
    job is then refused (issue 20, item 8): the manifest lives apart, so nothing else is lost, and
    the same config re-makes done.json from the checked files."""
    from guardrl.run_folder import OUTPUTS_MANIFEST

    cfg, run = finished
    before = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != "provenance.json"}
    (run / "done.json").unlink()
    other = from_dict({**tiny(DAMAGE_BACKEND), "sac": {**tiny(DAMAGE_BACKEND)["sac"], "gamma": 0.9}})
    with pytest.raises(RunConfigMismatch, match="sac.gamma"):
        train_seeds(other, "cbf_filter", [5], [run], progress=False)
    train_seeds(cfg, "cbf_filter", [5], [run], progress=False)
    after = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != "provenance.json"}
    assert after == before and (run / OUTPUTS_MANIFEST).exists()
    verify_outputs(run)


def test_a_checkpoint_signed_by_someone_who_can_write_the_run_folder_is_not_loaded(tmp_path, monkeypatch, caplog):
    """Issue 45, case 10: overwriting .checkpoint_key with one's own and signing with it was
    accepted; the signing key now needs the user's secret key, outside the run folder."""
    import hashlib
    import hmac

    import guardrl.run_folder as ck

    monkeypatch.setenv("GUARDRL_KEY_FILE", str(tmp_path / "home" / "checkpoint.key"))
    run = tmp_path / "run"
    staging = run / "checkpoint.tmp"
    staging.mkdir(parents=True)
    (staging / "model.zip").write_bytes(b"the run's own")
    ck.replace_dir(staging, run / "checkpoint")
    assert ck.latest_checkpoint(run) == run / "checkpoint"
    assert oct((tmp_path / "home" / "checkpoint.key").stat().st_mode & 0o777) == "0o600"
    forged = run / "checkpoint"
    (forged / "model.zip").write_bytes(b"PK-an-outsiders-pickle")
    files = {"model.zip": {"size": 22, "sha256": hashlib.sha256(b"PK-an-outsiders-pickle").hexdigest()}}
    mine = b"k" * 32
    (run / ck.KEY_FILE).write_bytes(mine)  # the folder's file rewritten, and the manifest signed with it
    sig = hmac.new(mine, json.dumps(files, sort_keys=True).encode(), hashlib.sha256).hexdigest()
    assert ck._signature(mine, files) == sig  # what the old scheme checked
    (forged / "MANIFEST.json").write_text(json.dumps({"files": files, "hmac": sig}))
    with caplog.at_level(logging.WARNING):
        assert ck.latest_checkpoint(run) is None
    assert "not signed with this run folder's key" in caplog.text and (run / "damaged").exists()


@pytest.mark.slow
def test_a_checkpoint_from_outside_the_run_folder_is_never_loaded(tmp_path, monkeypatch, caplog):
    """Issue 20: SB3's model.zip unpickles, so a checkpoint is loaded only if its manifest is signed
    with the run folder's own key: one copied from another run, or a crafted one whose manifest
    an outsider recomputed, is moved aside unread."""
    import hashlib
    import shutil

    from guardrl.run_folder import KEY_FILE

    cfg = from_dict(tiny("sb3"))
    a, b = tmp_path / "a", tmp_path / "b"
    train_interrupted(cfg, "cbf_filter", [5], [a], monkeypatch, after=600)
    train_interrupted(cfg, "cbf_filter", [5], [b], monkeypatch, after=600)
    assert (a / KEY_FILE).read_bytes() != (b / KEY_FILE).read_bytes()
    assert latest_checkpoint(a) is not None
    shutil.rmtree(a / "checkpoint")
    shutil.copytree(b / "checkpoint", a / "checkpoint")  # the same run's config and step, another folder
    with caplog.at_level(logging.WARNING):
        assert latest_checkpoint(a) is None
    assert "not signed with this run folder's key" in caplog.text and (a / "damaged").exists()
    crafted = b / "checkpoint"  # an outsider's model.zip, with a manifest recomputed to match it
    (crafted / "model.zip").write_bytes(b"PK-not-really-a-model")
    files = {p.name: {"size": p.stat().st_size, "sha256": hashlib.sha256(p.read_bytes()).hexdigest()}
             for p in crafted.iterdir() if p.is_file() and p.name != "MANIFEST.json"}
    (crafted / "MANIFEST.json").write_text(json.dumps({"files": files, "hmac": "0" * 64}))
    assert latest_checkpoint(b) is None and (b / "damaged").exists()


@pytest.mark.parametrize("prefix", ["", "/abs/checkout/", "../"])
def test_superseded_folders_go_under_the_scale_however_the_path_is_written(prefix, tmp_path, monkeypatch):
    """Issue 33: with the printed `--all <absolute path>` or `../results/...`, folders went to
    runs/<method>/superseded/seedN, not results/<scale>/superseded/ as the README says."""
    from guardrl.layout import scale_of, superseded

    run = Path(f"{prefix}results/laptop/base/runs/sac/seed3")
    assert superseded(run) == Path(f"{prefix}results/laptop/superseded/base/runs/sac/seed3")
    assert scale_of(run) == "laptop"
    assert superseded(Path("elsewhere/seed3")) == Path("elsewhere/superseded/seed3")
    assert scale_of("elsewhere/seed3") is None
    # end to end through the command, from a folder beside the checkout
    folder = tmp_path / "repo" / "results" / "laptop" / "base" / "runs" / "sac" / "seed3"
    folder.mkdir(parents=True)
    (folder / "run.yaml").write_text("method: sac\nseed: 3\n")
    (tmp_path / "other").mkdir()
    monkeypatch.chdir(tmp_path / "other")
    assert main(["supersede", "--all", "../repo/results/laptop/base/runs/sac/seed3"]) == 0
    assert (tmp_path / "repo" / "results" / "laptop" / "superseded" / "base" / "runs" / "sac" / "seed3").is_dir()


def test_supersede_from_inside_the_run_folder_is_one_line(tmp_path, monkeypatch, caplog):
    """Issue 33: `guardrl supersede --all .` inside a run folder raised a raw OSError."""
    run = tmp_path / "results" / "laptop" / "base" / "runs" / "sac" / "seed0"
    run.mkdir(parents=True)
    (run / "run.yaml").write_text("method: sac\nseed: 0\n")
    monkeypatch.chdir(run)
    with caplog.at_level(logging.ERROR):
        assert main(["supersede", "--all", "."]) == 2
    assert "holds the current folder" in caplog.text and run.exists()
