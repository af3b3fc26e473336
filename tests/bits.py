"""Which committed bits this machine can compute: the tests that compare records to the last bit need the
portable kernels (:mod:`minimm.kernels`, set by ``conftest.py``) in effect, which an Intel x86-64 CPU with
AVX2 has. Elsewhere they are skipped with one line saying why; every other test runs: on ARM or an old x86
(no AVX2) and on a non-Intel x86-64 such as an AMD EPYC, where MKL runs its own ``AUTO`` branch instead of
the AVX2 one the bits were computed with."""

from __future__ import annotations

import os

from minimm import kernels

kernels.apply()  # as conftest.py does, for a script that imports this first (test_records_unchanged --write)

import pytest  # noqa: E402
import torch  # noqa: E402

#: The capability the committed bits were computed with, and whether this process runs it.
PORTABLE_CAPABILITY = "AVX2"
MKL_BRANCH = kernels.mkl_branch()
RUNS_PORTABLE = (
    torch.backends.cpu.get_cpu_capability() == PORTABLE_CAPABILITY
    and os.environ.get(kernels.SETTING_VARIABLE) == kernels.PORTABLE_NAME
    and MKL_BRANCH in (PORTABLE_CAPABILITY, None)
)

needs_portable_bits = pytest.mark.skipif(
    not RUNS_PORTABLE,
    reason=f"the committed bits are those of the portable {PORTABLE_CAPABILITY} kernels, which this process does "
    f"not run (ATen {torch.backends.cpu.get_cpu_capability()}, MKL branch {MKL_BRANCH}, "
    f"{kernels.SETTING_VARIABLE}={os.environ.get(kernels.SETTING_VARIABLE)}, {kernels.cpu_vendor() or 'CPU'}): "
    "a CPU without AVX2 cannot compute them, and MKL runs its AVX2 branch on Intel CPUs only",
)
