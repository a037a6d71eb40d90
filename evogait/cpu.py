"""MKL's kernels on AMD processors. torch's CPU build does its matrix products with MKL, which
asks ``mkl_serv_intel_cpu_true()`` whether the processor is Intel's and, where it is not, takes
slower code paths than the processor's instruction sets allow: on a Zen 2 EPYC the 256³ sgemm of
a SAC update runs at about 75 GFLOP/s, and at about 95 with MKL's AVX2 kernels (``make bench``,
``mkl``). A shared object that defines that function to answer yes, loaded into the global
symbol scope before torch, makes MKL choose its kernels by the instruction sets alone.

``bypass_mkl_vendor_check`` does that once per process, from ``evogait/__init__``; it compiles
the object with the C compiler into the user's cache the first time. It does nothing on Intel
processors, without a C compiler, once torch is imported, or with
``EVOGAIT_MKL_VENDOR_CHECK=keep``; ``MKL_KERNELS`` says which happened, and every run's
provenance records it (``store.machine``). The kernels differ in rounding only, as those of two
processor models do.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

KEEP_ENV_VAR = "EVOGAIT_MKL_VENDOR_CHECK"
"""Set to ``keep`` to leave MKL's vendor check as it is."""
SHIM_SOURCE = "int mkl_serv_intel_cpu_true(void) { return 1; }\n"
SHIM_NAME = "mkl_intel_cpu_true.so"

MKL_KERNELS = "not decided (evogait.cpu.bypass_mkl_vendor_check has not run)"
"""What ``bypass_mkl_vendor_check`` did in this process: "by instruction set (vendor check
bypassed)" or "MKL's default: <why>"."""


def cpuinfo_field(name: str) -> str | None:
    """The first value of ``name`` in ``/proc/cpuinfo`` (``model name``, ``flags``, …), None
    where unknown."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(name):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_vendor() -> str | None:
    """The processor's vendor id (``GenuineIntel``, ``AuthenticAMD``), None where unknown."""
    return cpuinfo_field("vendor_id")


def cpu_flags() -> set[str]:
    """The processor's instruction-set flags (``avx2``, ``avx512f``, …), empty where unknown."""
    return set((cpuinfo_field("flags") or "").split())


def vector_extensions() -> str:
    """``avx512`` or ``avx2`` (the latter for anything narrower too): the vector width that picks
    numpy's and MKL's kernels, so results differ in rounding between the two (numpy also tells
    AVX-512's generations apart: an AMX Xeon and a Zen 5 EPYC round differently), and a Zen 4
    EPYC (``avx512``) trains about twice as fast as a Zen 2 (``avx2``) of the same model name."""
    return "avx512" if "avx512f" in cpu_flags() else "avx2"


def _cache_folder() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "evogait"


def _compiled_shim() -> Path | str:
    """The shared object, compiled once into the cache (atomically), or why it is not there."""
    target = _cache_folder() / SHIM_NAME
    if target.exists():
        return target
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        return "no C compiler to build the shim"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{SHIM_NAME}.", suffix=".tmp")
    except OSError as e:
        return f"no room for the shim in {target.parent} ({e})"
    os.close(fd)
    try:
        done = subprocess.run(
            [compiler, "-shared", "-fPIC", "-O2", "-x", "c", "-", "-o", tmp],
            input=SHIM_SOURCE,
            text=True,
            capture_output=True,
        )
        if done.returncode != 0:
            return f"{compiler} could not build the shim ({done.stderr.strip()[:200]})"
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def bypass_mkl_vendor_check() -> str:
    """Make MKL pick its kernels by instruction set on an AMD processor (module docstring);
    returns and records in ``MKL_KERNELS`` what it did. Idempotent."""
    global MKL_KERNELS
    if not MKL_KERNELS.startswith("not decided"):
        return MKL_KERNELS
    vendor = cpu_vendor()
    if os.environ.get(KEEP_ENV_VAR) == "keep":
        why = f"{KEEP_ENV_VAR}=keep"
    elif vendor != "AuthenticAMD":
        why = f"{vendor or 'unknown'} processor"
    elif "torch" in sys.modules:
        why = "torch was imported before evogait"
    elif isinstance(shim := _compiled_shim(), str):
        why = shim
    else:
        try:
            ctypes.CDLL(str(shim), mode=ctypes.RTLD_GLOBAL)
        except OSError as e:
            why = f"the shim {shim} did not load ({e})"
        else:
            MKL_KERNELS = "by instruction set (vendor check bypassed)"
            return MKL_KERNELS
    MKL_KERNELS = f"MKL's default: {why}"
    return MKL_KERNELS
