"""guardrl.kernels: every library held to x86-64-v3 as it loads, set by the project, recorded, refused nowhere."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from guardrl import kernels

V3 = frozenset({"avx", "avx2", "fma", "bmi1", "bmi2", "f16c", "movbe", "abm", "sse4_2"})
needs_v3 = pytest.mark.skipif(not kernels.cpu_supports_isa(), reason="this CPU lacks x86-64-v3: nothing is pinned")


def _python(code: str, **env: str) -> str:
    """Run ``code`` in a fresh interpreter whose environment has none of the pin's variables (plus ``env``)."""
    clean = {k: v for k, v in os.environ.items() if k not in (*kernels.PINNED_ENV, "XLA_FLAGS", "GUARDRL_KERNELS")}
    return subprocess.run([sys.executable, "-c", code], env={**clean, **env}, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_the_isa_check_reads_the_cpu_flags():
    assert kernels.cpu_supports_isa(V3, "x86_64")
    assert not kernels.cpu_supports_isa(V3 - {"avx2"}, "x86_64")
    assert not kernels.cpu_supports_isa(V3 - {"fma"}, "x86_64")
    assert not kernels.cpu_supports_isa(V3, "aarch64")


def test_xla_flags_are_merged_with_the_users_and_the_pins_win():
    merged = kernels.merged_xla_flags("--xla_dump_to=/tmp/d --xla_cpu_max_isa=AVX512 intra_op_parallelism_threads=1")
    words = merged.split()
    assert "--xla_dump_to=/tmp/d" in words  # the user's own flag is kept
    assert "--xla_cpu_max_isa=AVX2" in words and "--xla_cpu_max_isa=AVX512" not in words
    assert "intra_op_parallelism_threads=1" not in words  # not an XLA flag: dropped
    assert set(kernels.XLA_PINNED_FLAGS) <= set(words)
    assert kernels.merged_xla_flags(merged) == merged  # idempotent


@needs_v3
def test_this_process_is_pinned_and_numpy_and_torch_run_the_pinned_paths():
    """The tests import guardrl first (conftest.py): NumPy dispatches nothing past X86_V3, ATen runs AVX2."""
    import numpy._core._multiarray_umath as umath
    import torch

    s = kernels.state()
    assert s["pinned"], s["reason"]
    assert all(os.environ[k] == v for k, v in kernels.PINNED_ENV.items())
    on = {k for k, v in umath.__cpu_features__.items() if v}
    # NumPy 2 dispatches by target group (X86_V4, AVX512_SKX, AVX512_ICL, AVX512_SPR): with the pin
    # every group past X86_V3 is off. On an AVX-512 CPU (AMD Zen 4, seen here) the single feature
    # flags (AVX512F, ...) still read as present, but no kernel dispatches on them alone.
    assert not on & {"X86_V4", "AVX512_SKX", "AVX512_ICL", "AVX512_SPR"}
    assert torch.backends.cpu.get_cpu_capability() == "AVX2"


@needs_v3
def test_a_fresh_process_is_pinned_by_importing_guardrl():
    out = json.loads(_python("import guardrl, json; from guardrl import kernels; print(json.dumps(kernels.state()))"))
    assert out["pinned"] and out["env"]["MKL_CBWR"] == "COMPATIBLE"
    assert "--xla_cpu_max_isa=AVX2" in out["env"]["XLA_FLAGS"].split()


@needs_v3
def test_a_users_numpy_disable_list_gives_way_to_the_pin():
    """NumPy refuses NPY_DISABLE_CPU_FEATURES beside NPY_ENABLE_CPU_FEATURES: the pin drops the first."""
    out = _python("import guardrl, numpy, os; from guardrl import kernels; "
                  "print(kernels.state()['pinned'], os.environ.get('NPY_DISABLE_CPU_FEATURES'))",
                  NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD")
    assert out == "True None"


@needs_v3
def test_numpy_loaded_before_guardrl_is_reported_not_pinned():
    out = json.loads(_python("import numpy, json, guardrl; from guardrl import kernels; "
                             "print(json.dumps(kernels.state()))"))
    assert not out["pinned"]
    assert "numpy" in out["reason"] and "bits not promised" in out["reason"]


def test_a_cpu_without_the_isa_is_told_bits_not_promised(monkeypatch):
    monkeypatch.setattr(kernels, "_status", {})
    monkeypatch.setattr(kernels, "cpu_supports_isa", lambda *a: False)
    monkeypatch.delenv("GUARDRL_KERNELS", raising=False)
    s = kernels.pin()
    assert not s["pinned"] and "lacks" in s["reason"] and "bits not promised" in s["reason"]


def test_native_turns_the_pin_off_and_says_so():
    out = json.loads(_python("import guardrl, json; from guardrl import kernels; print(json.dumps(kernels.state()))",
                             GUARDRL_KERNELS="native"))
    assert not out["pinned"] and "GUARDRL_KERNELS=native" in out["reason"]
    assert out["env"]["MKL_CBWR"] is None


@needs_v3
def test_xla_runs_no_library_fusion_whose_kernels_pick_the_cpu():
    """Pinned, every dot is XLA's own (capped by max_isa); native, YNNPACK takes them and picks its
    kernels at run time (AVX-512 where there is one)."""
    code = ("import guardrl, jax, jax.numpy as jnp\n"
            "f = jax.jit(lambda x, w: jnp.tanh(x @ w).sum())\n"
            "x = jnp.ones((256, 64), jnp.float32)\n"
            "print('__ynn_fusion' in f.lower(x, x.T).compile().as_text())")
    assert _python(code) == "False"
    assert _python(code, GUARDRL_KERNELS="native") == "True"


@needs_v3
def test_torch_matmuls_take_mkls_branch_of_every_vendor():
    """MKL_CBWR reaches torch's matmuls: COMPATIBLE's bits are not MKL's own choice on this CPU."""
    code = ("import guardrl, hashlib, torch\n"
            "torch.set_num_threads(1); g = torch.Generator().manual_seed(0)\n"
            "x, w = torch.randn(256, 69, generator=g), torch.randn(64, 69, generator=g)\n"
            "print(hashlib.sha256(torch.nn.functional.linear(x, w).numpy().tobytes()).hexdigest())")
    assert _python(code) != _python(code, GUARDRL_KERNELS="native")


def test_a_runs_provenance_records_the_kernels(tmp_path):
    from guardrl.run_folder import open_run

    out = open_run(tmp_path / "run", {"train": {"seed": 0}})
    (start,) = json.loads((out / "provenance.json").read_text())
    assert start["kernels"] == kernels.state()
    assert start["kernels"]["cpu"] and start["kernels"]["isa"] == kernels.ISA


_STATE = "import guardrl, json; from guardrl import kernels; print(json.dumps(kernels.state()))"


@needs_v3
@pytest.mark.parametrize("flag", ["--xla_cpu_enable_fast_math=true", "--xla_backend_optimization_level=0"])
def test_a_users_xla_flag_that_may_change_numbers_is_not_called_pinned(flag):
    """Issue 45, case 4: a flag beside the pin is kept, and the process says it is not pinned, naming it."""
    out = json.loads(_python(_STATE, XLA_FLAGS=flag))
    assert not out["pinned"] and flag in out["reason"] and "bits not promised" in out["reason"]
    assert flag in out["env"]["XLA_FLAGS"].split()


@needs_v3
def test_a_dump_flag_changes_no_number_and_stays_pinned():
    out = json.loads(_python(_STATE, XLA_FLAGS="--xla_dump_to=/tmp/guardrl-dump"))
    assert out["pinned"], out["reason"]


@pytest.mark.parametrize("value", ["off", "NATIVE", "avx2"])
def test_an_unknown_kernels_choice_is_refused_naming_it(value):
    """Issue 45, case 12: GUARDRL_KERNELS=off (or NATIVE) no longer stays pinned without a word."""
    with pytest.raises(subprocess.CalledProcessError) as err:
        _python("import guardrl", GUARDRL_KERNELS=value)
    assert f"GUARDRL_KERNELS={value!r}" in err.value.stderr and "pinned, native" in err.value.stderr


@needs_v3
def test_the_pinned_choice_spelled_out_is_pinned():
    assert json.loads(_python(_STATE, GUARDRL_KERNELS="pinned"))["pinned"]


@needs_v3
def test_an_xla_backend_started_before_guardrl_is_reported_not_pinned():
    """Issue 45, case 12: jax computed before guardrl set XLA_FLAGS: its backend runs without the pin."""
    started = json.loads(_python("import jax, json; jax.numpy.ones(2).block_until_ready()\n" + _STATE.replace("; ", "\n"),
                                 **kernels.PINNED_ENV))
    assert not started["pinned"] and "jax" in started["reason"]
    imported = json.loads(_python("import jax, json\n" + _STATE.replace("; ", "\n"), **kernels.PINNED_ENV))
    assert imported["pinned"], imported["reason"]  # imported, not started: XLA reads the flags later


@needs_v3
def test_a_resume_with_other_kernels_is_refused(tmp_path, monkeypatch):
    """Issue 45, case 5: a pinned run resumed with GUARDRL_KERNELS=native ended "complete" with
    snapshots that matched neither run; a resume with the run's own kernels goes on."""
    from guardrl.run_folder import RunConfigMismatch, open_run

    out = open_run(tmp_path / "run", {"train": {"seed": 0}})
    open_run(out, {"train": {"seed": 0}})  # the same kernels: a second start
    monkeypatch.setattr(kernels, "_status", {"pinned": False, "reason": "GUARDRL_KERNELS=native: the libraries' own"})
    with pytest.raises(RunConfigMismatch, match=r"was trained with kernels pinned, and this process's are not pinned "
                                                r"\(GUARDRL_KERNELS=native.*mix two kernels' bits"):
        open_run(out, {"train": {"seed": 0}})
    assert len(json.loads((out / "provenance.json").read_text())) == 2  # the refused start is not recorded
