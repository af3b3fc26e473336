"""One portable instruction set for every process whose float32 bits the project commits or compares.

PyTorch does not compute the same float32 bits on every x86-64 CPU: ATen, MKL, oneDNN and inductor's
generated C++ each pick their kernels for the CPU they find (AVX2, AVX-512, AMX), and kernels of different
vector widths add the terms of a sum in different orders. A grid resumed on another CPU, or a test of the
committed records run on a student's AVX-512 laptop, then parts ways within its first episode. Pinning
every one of those libraries to AVX2, which every x86-64 CPU of the last decade runs, gives the same bits
on every Intel CPU with AVX2, AVX-512 ones included. On a CPU whose best kernels are AVX2 the pin changes
nothing.

MKL honours its AVX2 branch (``MKL_CBWR=AVX2``) on Intel CPUs only: on any other (an AMD EPYC or Ryzen) it
runs its ``AUTO`` branch, its own choice for that CPU, and ignores ``MKL_ENABLE_INSTRUCTIONS``, as its
documentation says ("On non-Intel CPUs, only the MKL_CBWR_AUTO and MKL_CBWR_COMPATIBLE options are
supported"). There the matmuls' bits differ from an Intel CPU's whatever the variables say; the only
branch MKL runs alike on both is ``COMPATIBLE`` (SSE2), which costs about twice the matmuls' time. A
process can ask which branch is in effect (:func:`mkl_branch`); sessions record it, and the tests that
compare committed bits run only where it is AVX2.

The pin is a set of environment variables, read by each library when it first computes. Importing
``minimm`` as a library never sets them: :func:`apply` is called where minimm starts a process of its
own (the ``minimm`` command, a grid's workers, Ray's) and by the test configuration. ``--native-kernels``
(or ``apply(native=True)``) leaves the libraries to their own choice, where no bits are compared (whether that is
faster depends on the CPU: ``benchmarks/kernels.py`` measures it).

Inductor's compiled code is cached on disk under a key that holds the graph, its inputs, inductor's
settings and the torch version, but not the vector instruction set it generated the code for, so a graph
compiled natively on an AVX-512 CPU would be served as it is to a pinned run. Each setting therefore
compiles into its own cache directory (:func:`cache_dir`).

This module is torch-free: it must run before torch is imported.
"""

from __future__ import annotations

import getpass
import os
import platform
import tempfile
from collections.abc import Iterator, MutableMapping
from contextlib import contextmanager
from pathlib import Path

#: The portable setting, each variable with the library that reads it (from the libraries' documentation):
#: ``ATEN_CPU_CAPABILITY`` caps the kernels of ATen's CPU dispatch (PyTorch's own operators) and the vector
#: width of the C++ that inductor generates; ``MKL_ENABLE_INSTRUCTIONS`` caps the instruction set of MKL's
#: BLAS (the matmuls); ``MKL_CBWR`` is MKL's conditional numerical reproducibility, which fixes its code path
#: and reduction order to the AVX2 branch; ``ONEDNN_MAX_CPU_ISA`` caps oneDNN's JIT kernels.
PORTABLE: dict[str, str] = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "MKL_CBWR": "AVX2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
}

#: The name of the portable setting, as sessions record it and as the committed bits are keyed.
PORTABLE_NAME = "portable-avx2"

#: The variable that says which setting a process runs (and keeps :func:`apply` idempotent in children).
SETTING_VARIABLE = "MINIMM_KERNELS"

#: The variables a session records (``experiment.json``): what sets the bits besides ATen's capability.
RECORDED = tuple(PORTABLE)


def cpu_flags() -> set[str]:
    """The CPU's feature flags as Linux reports them (``avx2``, ``avx512f``, …); empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return set()


def supports_portable() -> bool:
    """Whether this CPU runs the portable kernels: an x86-64 with AVX2 and FMA. Elsewhere (ARM, an old x86)
    the committed bits cannot be computed, and the tests that compare them are skipped."""
    if platform.machine().lower() not in {"x86_64", "amd64"}:
        return False
    flags = cpu_flags()
    return not flags or {"avx2", "fma"} <= flags  # no /proc/cpuinfo (macOS, Windows): ATen reports it later


#: ATen's capabilities from the best down, each with the CPU flags it needs (ATen's ``cpu_capability``).
CAPABILITIES: tuple[tuple[str, frozenset[str]], ...] = (
    ("AVX512", frozenset({"avx512f", "avx512bw", "avx512vl", "avx512dq"})),
    ("AVX2", frozenset({"avx2", "fma"})),
)


def capability(environ: MutableMapping[str, str] | None = None) -> str:
    """The capability ATen's kernels run under ``environ``'s ``ATEN_CPU_CAPABILITY`` on this CPU, as
    ``torch.backends.cpu.get_cpu_capability()`` reports it in such a process (``AVX512``, ``AVX2`` or
    ``DEFAULT``): the best the CPU has, capped by the variable."""
    env = os.environ if environ is None else environ
    flags = cpu_flags()
    available = [name for name, needs in CAPABILITIES if needs <= flags] + ["DEFAULT"]
    cap = env.get("ATEN_CPU_CAPABILITY", "").upper()
    names = [name for name, _ in CAPABILITIES] + ["DEFAULT"]
    if cap in names:
        available = [name for name in available if names.index(name) >= names.index(cap)]
    return available[0]


#: MKL's conditional-numerical-reproducibility branches, by the value ``mkl_cbwr_get`` returns (MKL's
#: ``MKL_CBWR_*`` named constants).
MKL_BRANCHES: dict[int, str] = {
    0: "OFF",
    1: "OFF",
    2: "AUTO",
    3: "COMPATIBLE",
    4: "SSE2",
    8: "SSE4_2",
    9: "AVX",
    10: "AVX2",
    12: "AVX512",
    14: "AVX512_E1",
}


def cpu_vendor() -> str:
    """The CPU's vendor as Linux reports it (``GenuineIntel``, ``AuthenticAMD``, …); empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    for line in text.splitlines():
        if line.startswith("vendor_id"):
            return line.partition(":")[2].strip()
    return ""


def mkl_branch() -> str | None:
    """The branch MKL's matmuls run in this process (``AVX2`` where the pin took effect, ``AUTO`` on a
    non-Intel CPU whatever ``MKL_CBWR`` says, ``OFF`` without a branch), or ``None`` where PyTorch carries
    no MKL whose branch can be read. It asks the MKL linked into PyTorch's library, which reads its
    variables on that first call, without importing torch; in a process whose torch is loaded it is the
    same library, so the answer is the branch torch computes with."""
    import ctypes
    import importlib.util

    spec = importlib.util.find_spec("torch")
    if spec is None or spec.origin is None:
        return None
    library = Path(spec.origin).parent / "lib" / "libtorch_cpu.so"  # MKL is linked into it (Linux wheels)
    try:
        get = ctypes.CDLL(str(library)).mkl_serv_cbwr_get
    except (AttributeError, OSError):
        return None
    get.argtypes, get.restype = [ctypes.c_int], ctypes.c_int
    value = get(1)  # MKL_CBWR_BRANCH
    return MKL_BRANCHES.get(value, str(value))


def setting_name(native: bool) -> str:
    """``portable-avx2``, or ``native`` for the libraries' own choice."""
    return "native" if native else PORTABLE_NAME


def cache_dir(native: bool, environ: MutableMapping[str, str] | None = None) -> str:
    """Inductor's cache directory for a setting: one sub-folder per setting of the user's
    ``TORCHINDUCTOR_CACHE_DIR`` (or of inductor's default, ``<tmp>/torchinductor_<user>``), so that pinned
    and native compiled code are never mixed."""
    env = os.environ if environ is None else environ
    base = env.get("TORCHINDUCTOR_CACHE_DIR")
    if base and env.get(SETTING_VARIABLE):  # already a setting's folder: its siblings are the other settings'
        base = os.path.dirname(base.rstrip(os.sep))
    if not base:
        try:
            user = getpass.getuser()
        except (KeyError, OSError):  # no user name (a container's uid): inductor's own fallback
            user = f"uid_{os.getuid()}" if hasattr(os, "getuid") else "unknown_user"
        base = os.path.join(tempfile.gettempdir(), f"torchinductor_{user}")
    return os.path.join(base, f"minimm-{setting_name(native)}")


def apply(native: bool = False, environ: MutableMapping[str, str] | None = None) -> str:
    """Set up this process's kernels, portable unless ``native``, before torch computes anything; the
    processes it starts inherit them. Returns the setting's name.

    Portable sets :data:`PORTABLE`; native leaves the libraries their own choice (and drops the pin only
    where minimm set it, in a process started by a pinned one). Either way the setting's own inductor
    cache and its name (:data:`SETTING_VARIABLE`). It must run before torch's first computation: ATen, MKL
    and oneDNN read their variables once, at their first kernel; a session records what took effect."""
    env = os.environ if environ is None else environ
    name = setting_name(native)
    if env.get(SETTING_VARIABLE) == name:
        return name
    directory = cache_dir(native, env)
    if native and env.get(SETTING_VARIABLE) == PORTABLE_NAME:
        for variable in PORTABLE:
            env.pop(variable, None)
    if not native:
        env.update(PORTABLE)
    env["TORCHINDUCTOR_CACHE_DIR"] = directory
    env[SETTING_VARIABLE] = name
    return name


def variables(native: bool = False) -> dict[str, str]:
    """The variables a process started from this one needs for a setting (those that :func:`apply` would
    set or change here): for a launcher that passes an environment, as Ray's ``runtime_env`` does."""
    env = dict(os.environ)
    apply(native, env)
    return {k: v for k, v in env.items() if os.environ.get(k) != v}


@contextmanager
def use(native: bool = False) -> Iterator[str]:
    """The setting in this process's environment inside the block, as it was after it: the processes
    started inside it run with the setting, and so does this one's torch if it first computes inside it
    (the ``minimm`` command); a torch that has computed before keeps the kernels it has."""
    saved = dict(os.environ)
    try:
        yield apply(native)
    finally:
        os.environ.clear()
        os.environ.update(saved)
