"""One instruction set for every numerical library: the same bits on any x86-64-v3 CPU.

RL turns the last bit of a matrix product into a different run, and every library guardrl
computes with picks its kernels by the CPU it finds (AVX-512 on most Intel Xeons, AVX2 on AMD's
Zen 3, other cache blockings, MKL's vendor branches). :func:`pin` holds each of them to the code
path that every x86-64-v3 CPU (AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE: Intel since Haswell, AMD
since Zen) runs the same way, by environment variables the libraries read when they load:

========================== ============================================ ==========================
library (code path)        setting                                      why
========================== ============================================ ==========================
XLA (jax backend)          ``--xla_cpu_max_isa=AVX2``,                  LLVM's codegen capped at
                           ``--xla_cpu_prefer_vector_width=256``        AVX2, 8 floats a vector
XLA                        ``--xla_cpu_enable_platform_dependent_math`` "faster code at the expense
                           ``=false``                                   of consistent results
                                                                        across CPUs" (its help)
XLA's library fusions      ``--xla_cpu_experimental_{ynn,xnn,onednn}``  YNNPACK took every dot and
                           ``_fusion_type=`` (none)                     picks its kernels at run
                                                                        time, past ``max_isa``
XLA                        ``--xla_cpu_multi_thread_eigen=false``       one thread per dot
MKL (torch's matmuls)      ``MKL_CBWR=COMPATIBLE``                      MKL's only branch that is
                                                                        the same on Intel and other
                                                                        vendors (AVX2 is "for Intel
                                                                        processors only": on AMD it
                                                                        silently means AUTO)
torch's own kernels        ``ATEN_CPU_CAPABILITY=avx2``                 ATen's AVX-512 kernels off
oneDNN (torch, XLA)        ``ONEDNN_MAX_CPU_ISA=AVX2``                  oneDNN's JIT capped
OpenBLAS (NumPy, SciPy)    ``OPENBLAS_CORETYPE=Haswell``                one kernel and blocking
NumPy's SIMD dispatch      ``NPY_ENABLE_CPU_FEATURES=X86_V3``           no X86_V4/AVX512_* loops
========================== ============================================ ==========================

NumPy 2.4 dispatches on feature groups (``X86_V3``, ``X86_V4``, ``AVX512_ICL``, ...): disabling
``AVX512F`` by name leaves its ``X86_V4`` loops on, so the pin names what stays on instead.

The settings take effect only in a process whose libraries load after them, so guardrl sets them
when it is imported (``guardrl/__init__.py`` calls :func:`pin` before anything else): the CLI,
every workflow job (the Snakefile imports guardrl, and its jobs inherit the environment), the
tests (``conftest.py``) and the benchmarks all compute pinned. A process that loaded NumPy or
torch unpinned before importing guardrl is not pinned: :func:`state` says so, it is recorded in
every run's provenance, and training logs a warning. A CPU without x86-64-v3 (or not x86-64)
gets nothing set and the stated "bits not promised". ``GUARDRL_KERNELS=native`` turns the pin
off (the libraries' own choice; the throughput benchmark's "native" rows); ``pinned`` (or unset)
keeps it, and any other value is refused when guardrl loads, naming it.

A user's own ``XLA_FLAGS`` are kept beside the pin's, but only the flags that cannot change a
number (:data:`XLA_NEUTRAL_PREFIXES`: dumps and the host device count) leave the bits promised;
any other (``--xla_cpu_enable_fast_math=true``, an optimisation level) makes the process "not
pinned", with the flag named. jax loaded before guardrl with other ``XLA_FLAGS`` reads "not
pinned" too, as NumPy and torch do, once its backend has started (XLA reads the flags then).
"""

from __future__ import annotations

import logging
import os
import platform
import sys
from typing import Any

__all__ = ["ISA", "KERNEL_CHOICES", "PINNED_ENV", "XLA_NEUTRAL_PREFIXES", "XLA_PINNED_FLAGS", "cpu_supports_isa",
           "foreign_xla_flags", "merged_xla_flags", "pin", "pinned_here", "state", "warn_if_unpinned"]

log = logging.getLogger(__name__)

#: The instruction set every library is held to.
ISA = "x86-64-v3 (AVX2 + FMA)"
#: The CPU flags (``/proc/cpuinfo``) x86-64-v3 needs (``abm`` is LZCNT's).
_V3_FLAGS = frozenset({"avx", "avx2", "fma", "bmi1", "bmi2", "f16c", "movbe", "abm"})
#: XLA's CPU flags of the pin, each ``--name=value`` (merged into any ``XLA_FLAGS`` already set).
XLA_PINNED_FLAGS: tuple[str, ...] = (
    "--xla_cpu_max_isa=AVX2",
    "--xla_cpu_prefer_vector_width=256",
    "--xla_cpu_enable_platform_dependent_math=false",
    "--xla_cpu_experimental_ynn_fusion_type=",
    "--xla_cpu_experimental_xnn_fusion_type=",
    "--xla_cpu_experimental_onednn_fusion_type=",
    "--xla_cpu_multi_thread_eigen=false",
)
#: A user's XLA flags that change no number (kept with the bits promised): by name prefix.
XLA_NEUTRAL_PREFIXES: tuple[str, ...] = ("--xla_dump", "--xla_force_host_platform_device_count")
#: Every other library's variable and its pinned value.
PINNED_ENV: dict[str, str] = {
    "MKL_CBWR": "COMPATIBLE",
    "ATEN_CPU_CAPABILITY": "avx2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "OPENBLAS_CORETYPE": "Haswell",
    "NPY_ENABLE_CPU_FEATURES": "X86_V3",
}
#: The variables each library reads when it loads: loaded before :func:`pin` with others, not pinned.
_READ_AT_LOAD = {
    "numpy": ("NPY_ENABLE_CPU_FEATURES", "OPENBLAS_CORETYPE"),
    "scipy": ("OPENBLAS_CORETYPE",),
    "torch": ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA"),
    "jax": ("XLA_FLAGS",),
}
_OFF = "GUARDRL_KERNELS"
#: The values of ``GUARDRL_KERNELS`` (unset reads as "pinned").
KERNEL_CHOICES = ("pinned", "native")

_status: dict[str, Any] = {}


def _cpu_flags() -> frozenset[str]:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_supports_isa(flags: frozenset[str] | None = None, machine: str | None = None) -> bool:
    """Whether this CPU (or the given ``/proc/cpuinfo`` flags and machine) runs x86-64-v3."""
    machine = machine if machine is not None else platform.machine()
    flags = flags if flags is not None else _cpu_flags()
    return machine in ("x86_64", "AMD64") and _V3_FLAGS <= flags


def _pinned_name(flag: str) -> bool:
    """Whether ``flag`` (``--name=value``) sets a flag the pin sets."""
    return flag.split("=", 1)[0] in {f.split("=", 1)[0] for f in XLA_PINNED_FLAGS}


def merged_xla_flags(current: str) -> str:
    """``current`` XLA flags with the pinned ones in place of any that set the same flag."""
    kept = [w for w in current.split() if not _pinned_name(w) and w.startswith("--")]
    return " ".join(kept + list(XLA_PINNED_FLAGS))


def foreign_xla_flags(current: str) -> list[str]:
    """The flags of ``current`` (``XLA_FLAGS``) that the pin neither sets nor knows to change no number."""
    return [w for w in current.split() if w.startswith("--") and not _pinned_name(w)
            and not w.startswith(XLA_NEUTRAL_PREFIXES)]


def _xla_started() -> bool:
    """Whether jax has started a backend (XLA reads ``XLA_FLAGS`` then, not at ``import jax``); True if unknown."""
    bridge = sys.modules.get("jax._src.xla_bridge")
    backends = getattr(bridge, "_backends", None)
    return not isinstance(backends, dict) or bool(backends)


def pin() -> dict[str, Any]:
    """Set the pinned variables in ``os.environ`` (for this process and every child); idempotent.

    Returns :func:`state`'s dict. Sets nothing where the CPU lacks x86-64-v3 or where
    ``GUARDRL_KERNELS=native``; raises ``ValueError`` for any value of it but those of
    :data:`KERNEL_CHOICES`.
    """
    if _status:
        return state()
    choice = os.environ.get(_OFF)
    if choice not in (None, "", *KERNEL_CHOICES):
        raise ValueError(f"{_OFF}={choice!r}: it must be one of {', '.join(KERNEL_CHOICES)} (or unset, pinned)")
    early = sorted(m for m in _READ_AT_LOAD if m in sys.modules)
    if choice == "native":
        _status.update(pinned=False, reason=f"{_OFF}=native: the libraries' own kernels, bits not promised")
    elif not cpu_supports_isa():
        _status.update(pinned=False, reason=f"this CPU ({_cpu_model()}, {platform.machine()}) lacks {ISA}: "
                                            "the libraries' own kernels, bits not promised")
    else:
        before = {k: os.environ.get(k) for k in (*PINNED_ENV, "XLA_FLAGS")}
        os.environ.update(PINNED_ENV)
        # NumPy refuses to start with both of its variables set: the pin says what stays on.
        os.environ.pop("NPY_DISABLE_CPU_FEATURES", None)
        os.environ["XLA_FLAGS"] = merged_xla_flags(os.environ.get("XLA_FLAGS", ""))
        # Loaded before the pin: its kernels were chosen already, unless the environment had the pin.
        stale = [m for m in early if any(before[k] != os.environ[k] for k in _READ_AT_LOAD[m])
                 and (m != "jax" or _xla_started())]
        foreign = foreign_xla_flags(os.environ["XLA_FLAGS"])
        if foreign:
            _status.update(pinned=False, reason=f"XLA_FLAGS sets {' '.join(foreign)} beside the pin (it may change "
                                                "XLA's numbers): bits not promised")
        elif stale:
            _status.update(pinned=False, reason=f"{', '.join(stale)} loaded before guardrl set the kernels "
                                                "(import guardrl first): bits not promised")
        else:
            _status.update(pinned=True, reason=f"every library held to {ISA}")
    return state()


def pinned_here() -> bool:
    """Whether this process computes with the pinned kernels."""
    return bool(pin()["pinned"])


def state() -> dict[str, Any]:
    """What provenance records: pinned or not and why, the ISA, the CPU, the variables in force."""
    return {
        "pinned": bool(_status.get("pinned")),
        "reason": _status.get("reason", "pin() not called"),
        "isa": ISA,
        "cpu": _cpu_model(),
        "machine": platform.machine(),
        "env": {k: os.environ.get(k) for k in (*PINNED_ENV, "XLA_FLAGS")},
    }


def warn_if_unpinned(what: str) -> None:
    """Log a warning that ``what``'s bits are not promised on another CPU, where this process is not pinned."""
    s = pin()
    if not s["pinned"]:
        log.warning("%s: %s", what, s["reason"])
