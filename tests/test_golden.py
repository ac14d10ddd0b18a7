"""Golden bits: short training runs of every backend and method, against hashes committed in
``tests/data/golden.json`` (the evaluation's golden bits are ``tests/data/eval_laptop/published_rows.csv``,
checked character for character by ``test_rollout.py``).

RL turns a changed last bit into a different run, so these fail on any change of arithmetic: a
library's kernel, an operation's order, a CPU that :mod:`guardrl.kernels`'s pin does not hold.
They pass on every x86-64-v3 CPU (docs/reproducibility.md: made on an AMD EPYC, Zen 3), are
skipped, saying why, on a CPU without it, and fail where it has it but the process is not pinned
(``GUARDRL_KERNELS=native``, a user's ``XLA_FLAGS``): a skip there read as a pass.

Where a change of arithmetic is intended:

    .venv/bin/python -m pytest tests/test_golden.py -n 0 -m "slow or not slow" --renew-golden

(the default run checks CBF Decay on each backend, the slow suite the other three methods)
rewrites ``tests/data/golden.json`` (commit it with the change; ``-k`` renews only what it selects),
and the published runs are re-made (docs/reproducibility.md), whose snapshots and evaluation
rows then replace those in ``tests/data/eval_laptop/``.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
from pathlib import Path

import pytest

from conftest import tiny
from guardrl.backends import BACKENDS
from guardrl.config_loader import from_dict
from guardrl.kernels import ISA, cpu_supports_isa, pin
from guardrl.config import PAPER_METHODS
from guardrl.train import train_seeds

GOLDEN = Path(__file__).parent / "data" / "golden.json"
SEEDS = (0, 1)
#: The golden runs' settings beside :data:`conftest.TINY`: 40-step episodes and a wider CBF zone, so
#: that the CBF acts early and the four methods' bits differ (issue 45: with TINY alone SB3's seed 1
#: never met the zone, and its four methods hashed alike at every step).
GOLDEN_SETTINGS = {"env": {"max_steps": 40}, "cbf": {"eps": 0.15}}

# Skipped only where the pin cannot hold (a CPU without x86-64-v3): where it can but this process is
# not pinned (GUARDRL_KERNELS=native, a user's XLA_FLAGS, NumPy loaded first), the check fails.
pytestmark = pytest.mark.skipif(not cpu_supports_isa(), reason=f"kernels not pinned: {pin()['reason']}")


@pytest.fixture(autouse=True)
def _pinned():
    assert pin()["pinned"], (f"this CPU runs {ISA} but this process is not pinned ({pin()['reason']}): "
                             "the golden bits cannot be checked here")


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _check(renew_golden: bool, key: str, got: dict[str, str]) -> None:
    """``got`` against the golden file's ``key``; with ``--renew-golden``, write it there instead."""
    if renew_golden:
        with open(GOLDEN.with_suffix(".lock"), "w") as lock:  # xdist workers renew one file
            fcntl.flock(lock, fcntl.LOCK_EX)
            golden = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
            golden[key] = got
            GOLDEN.write_text(json.dumps(dict(sorted(golden.items())), indent=1) + "\n")
        return
    golden = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    assert key in golden, f"no golden bits for {key}: renew them (this module's docstring)"
    differing = sorted(k for k in golden[key].keys() | got.keys() if golden[key].get(k) != got.get(k))
    assert not differing, (f"{key}: {len(differing)} of {len(got)} artefacts differ from {GOLDEN.name} "
                           f"(first: {differing[0]}): the arithmetic changed, or this CPU breaks the pin. "
                           "Intended? Renew them (this module's docstring) and re-make the published runs.")


@pytest.mark.parametrize("method", [m if m == "cbf_decay" else pytest.param(m, marks=pytest.mark.slow) for m in PAPER_METHODS])
@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_training_bits(backend, method, tmp_path, renew_golden):
    """Two seeds, 1,000 steps (950 updates), tiny networks: every snapshot and the training log."""
    cfg = from_dict(tiny(backend, **GOLDEN_SETTINGS))
    outs = [tmp_path / f"seed{s}" for s in SEEDS]
    train_seeds(cfg, method, list(SEEDS), outs, progress=False)
    got = {}
    for seed, out in zip(SEEDS, outs):
        for snap in sorted((out / "snapshots").glob("*.pt")):
            got[f"seed{seed}/{snap.name}"] = _digest(snap.read_bytes())
        got[f"seed{seed}/train_log.csv"] = _digest((out / "train_log.csv").read_bytes())
    assert len(got) == len(SEEDS) * (len(cfg.snapshot_steps()) + 1)
    _check(renew_golden, f"train/{backend}/{method}", got)



@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_the_golden_runs_tell_the_methods_apart(backend):
    """Each seed's log and last three snapshots differ between every two methods: a golden entry
    that two methods share cannot catch a change to one of them. (Where a seed meets the CBF's
    zone only after 400 steps, its first snapshots agree: jax's seed 0.)"""
    golden = json.loads(GOLDEN.read_text())
    for seed in SEEDS:
        for artefact in ("train_log.csv", "step_000000600.pt", "step_000000800.pt", "step_000001000.pt"):
            hashes = [golden[f"train/{backend}/{m}"][f"seed{seed}/{artefact}"] for m in PAPER_METHODS]
            assert len(set(hashes)) == len(PAPER_METHODS), (backend, seed, artefact)
