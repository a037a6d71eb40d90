"""``evogait.cpu``: on an AMD processor MKL picks its kernels by instruction set once evogait is
imported before torch, and keeps its own choice when torch came first or when told to; matrix
products stay right either way; every run's provenance says which kernels computed it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evogait import cpu
from evogait.store import machine, machine_label

_REPORT = """
import json, sys
first = sys.argv[1]
if first == "torch":
    import torch
import evogait
from evogait import cpu
import torch
torch.manual_seed(0)
a, b = torch.randn(256, 256), torch.randn(256, 256)
print(json.dumps({"kernels": cpu.MKL_KERNELS, "a": a.tolist(), "b": b.tolist(),
                  "product": (a @ b).tolist()}))
"""


def _report(first: str, **env: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", _REPORT, first],
        env={**os.environ, "OMP_NUM_THREADS": "1", **env},
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    ("first", "env", "expected_on_amd"),
    [
        ("evogait", {}, "by instruction set (vendor check bypassed)"),
        ("torch", {}, "MKL's default: torch was imported before evogait"),
        ("evogait", {cpu.KEEP_ENV_VAR: "keep"}, f"MKL's default: {cpu.KEEP_ENV_VAR}=keep"),
    ],
)
def test_mkl_kernels_follow_the_processor_and_the_import_order(first, env, expected_on_amd):
    report = _report(first, **env)
    if cpu.cpu_vendor() == "AuthenticAMD":
        assert report["kernels"] == expected_on_amd
    elif not env:
        assert report["kernels"] == f"MKL's default: {cpu.cpu_vendor() or 'unknown'} processor"
    exact = np.asarray(report["a"], np.float64) @ np.asarray(report["b"], np.float64)
    np.testing.assert_allclose(np.asarray(report["product"]), exact, rtol=1e-4, atol=1e-3)


def test_without_a_compiler_mkl_keeps_its_default(tmp_path):
    report = _report(
        "evogait", CC="no-such-compiler", PATH=str(tmp_path), XDG_CACHE_HOME=str(tmp_path)
    )
    if cpu.cpu_vendor() == "AuthenticAMD":
        assert report["kernels"] == "MKL's default: no C compiler to build the shim"


def test_an_unwritable_cache_leaves_mkl_its_default(tmp_path):
    blocked = tmp_path / "a-file"
    blocked.write_text("")  # the cache folder would have to be inside a file
    report = _report("evogait", XDG_CACHE_HOME=str(blocked))
    if cpu.cpu_vendor() == "AuthenticAMD":
        assert report["kernels"].startswith("MKL's default: no room for the shim in ")


def test_the_provenance_records_the_kernels():
    assert machine()["mkl_kernels"] == cpu.MKL_KERNELS
    assert not cpu.MKL_KERNELS.startswith("not decided")  # decided when evogait was imported


def test_the_provenance_names_the_processor_and_its_vector_width():
    """One model name ("AMD EPYC") covers a Zen 2 and a Zen 4, twice as fast: the width tells."""
    flags = cpu.cpu_flags()
    recorded = machine()
    assert recorded["vector_extensions"] == ("avx512" if "avx512f" in flags else "avx2")
    assert machine_label(recorded) == f"{recorded['processor']} ({recorded['vector_extensions']})"
    assert machine_label({"processor": "AMD EPYC", "cpu_count": 2}) == "AMD EPYC"  # older runs
    assert machine_label(None) is None and machine_label({"processor": 3}) is None


def test_the_provenance_names_the_boot_it_ran_in():
    """Times compare within one boot only (``study.scaling.one_boot``)."""
    boot_file = Path("/proc/sys/kernel/random/boot_id")
    expected = boot_file.read_text().strip() if boot_file.exists() else None
    assert machine()["boot_id"] == expected
