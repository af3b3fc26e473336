"""The package's layers as a rule: each module imports only from the layers below its own, no imports run
in a circle, and the torch-free layers never load torch, not even through another module.

Every import counts, wherever it stands: at the top, inside a function, or under ``TYPE_CHECKING``. An
import inside a function still makes the two modules depend on each other, and one that only annotates
still makes a reader of the one read the other.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "minimm"

#: The layers, from the bottom up, each with the layers it may import besides its own. ``version`` is the
#: package's ``__init__`` (its ``__version__``), and ``errors`` the error classes (:mod:`minimm.errors`),
#: which any layer may read (:data:`EVERYWHERE`); both import nothing of minimm. ``kernels`` is the instruction-set
#: pin, which must run before torch loads and so imports nothing. ``toy`` is the place of a
#: torch-free tabular world: the paper's facts and nothing else.
BELOW: dict[str, set[str]] = {
    "version": set(),
    "errors": set(),
    "kernels": set(),
    "paper": set(),
    "kinds": {"paper"},
    "envs": set(),
    "config": {"paper", "kinds"},
    "presets": {"paper", "kinds", "config"},
    "toy": {"paper"},
    "core": {"paper", "kinds"},
    "agent": {"paper", "kinds", "config", "envs", "core"},
    "run": {"paper", "kinds", "config", "presets", "envs", "core", "agent"},
    "analysis": {"paper", "kinds", "config", "presets", "run"},
    "grid": {"kernels", "paper", "kinds", "config", "presets", "envs", "core", "agent", "run", "analysis"},
    "visual": {"paper", "kinds", "config", "presets", "envs", "core", "agent", "run", "analysis"},
    "top": {
        "kernels",
        "paper",
        "kinds",
        "config",
        "presets",
        "envs",
        "toy",
        "core",
        "agent",
        "run",
        "analysis",
        "grid",
        "visual",
    },
}

#: The layers every layer may import: they import nothing of minimm (not even each other).
EVERYWHERE = {"version", "errors"}

#: Layers that never load torch, directly or through what they import (``minimm table`` and ``minimm plot``
#: run on the analysis alone).
TORCH_FREE = {"version", "errors", "kernels", "kinds", "config", "presets", "toy", "analysis"}

#: Modules of no folder, by the layer they stand in.
SINGLE = {
    "minimm": "version",
    "minimm.errors": "errors",
    "minimm.kernels": "kernels",
    "minimm.kinds": "kinds",
    "minimm.config": "config",
    "minimm.presets": "presets",
    "minimm.envs": "envs",
    "minimm.toy": "toy",
    "minimm.bandits": "toy",
    "minimm.toy_families": "toy",
    "minimm.cli": "top",
    "minimm.book": "top",
    "minimm.figures": "top",
    "minimm.__main__": "top",
}


def layer_of(module: str) -> str:
    """The layer of a module of the package: its folder (``minimm.core.ddpg`` → ``core``) or its own name."""
    if module in SINGLE:
        return SINGLE[module]
    folder = module.split(".")[1]
    if folder not in BELOW or module.count(".") < 2 and not (PACKAGE / folder).is_dir():
        raise KeyError(f"{module}: in no layer; place it in a folder of BELOW (tests/test_layers.py)")
    return folder


def package_sources() -> dict[str, str]:
    """Every module of the package by its dotted name, with its source."""
    sources = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        sources[name] = path.read_text(encoding="utf-8")
    return sources


def imports(module: str, source: str, known: set[str]) -> tuple[set[str], bool]:
    """The package's modules that ``module`` imports anywhere in ``source``, and whether it imports torch."""
    found: set[str] = set()
    torch = False
    package = (
        module if module in known and (PACKAGE / Path(*module.split(".")[1:])).is_dir() else module.rpartition(".")[0]
    )
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # a relative import, resolved against this module's package
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # ``from minimm.paper import facts`` imports the module minimm.paper.facts
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for name in names:
            torch |= name == "torch" or name.startswith("torch.")
            if name == "minimm" or name.startswith("minimm."):
                # the longest known module the name is, or lies in (``minimm.run.records.RunRecords``)
                while name not in known and "." in name:
                    name = name.rpartition(".")[0]
                if name != module:
                    found.add(name)
    return found, torch


def graph(sources: dict[str, str]) -> tuple[dict[str, set[str]], set[str]]:
    """Every module's imports of the package, and the modules that import torch themselves."""
    known = set(sources)
    edges, torch = {}, set()
    for module, source in sources.items():
        edges[module], uses_torch = imports(module, source, known)
        if uses_torch:
            torch.add(module)
    return edges, torch


def circle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import circle (its modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for target in sorted(edges.get(module, ())):
            if state.get(target) == 1:
                return path[path.index(target) :] + [target]
            if target not in state and (found := visit(target)):
                return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(edges):
        if module not in state and (found := visit(module)):
            return found
    return None


def violations(sources: dict[str, str]) -> list[str]:
    """Every breach of the rules, one line each (empty: the package keeps its layers)."""
    edges, torch = graph(sources)
    found = []
    for module, targets in sorted(edges.items()):
        layer = layer_of(module)
        for target in sorted(targets):
            allowed = BELOW[layer] | {layer} | (EVERYWHERE if layer not in EVERYWHERE else set())
            if layer_of(target) not in allowed:
                found.append(f"{module} ({layer}) imports {target} ({layer_of(target)}), a layer above its own")
    if (loop := circle(edges)) is not None:
        found.append("import circle: " + " → ".join(loop))
    for module in sorted(edges):
        if layer_of(module) not in TORCH_FREE:
            continue
        seen, todo = set(), [module]
        while todo:
            current = todo.pop()
            if current in seen:
                continue
            seen.add(current)
            if current in torch:
                via = "" if current == module else f" through {current}"
                found.append(f"{module} ({layer_of(module)}) loads torch{via}")
                break
            todo.extend(edges[current])
    return found


def test_the_package_keeps_its_layers():
    assert violations(package_sources()) == []


def test_every_module_stands_in_a_layer():
    for module in package_sources():
        layer_of(module)


def test_the_reference_agent_stands_on_the_paper_and_the_core_alone():
    """The teaching anchor reads in one sitting: the paper's formulas, the settings, the environments and the
    core, nothing of the population agent beside it."""
    edges, _ = graph(package_sources())
    assert {layer_of(m) for m in edges["minimm.agent.reference"]} <= {"paper", "kinds", "config", "envs", "core"}


@pytest.mark.parametrize(
    "planted, says",
    [
        # the core reaching up into the trainer
        (
            {"minimm.core.update": "from minimm.run.trainer import Trainer\n"},
            "minimm.core.update (core) imports minimm.run.trainer",
        ),
        # the same, hidden inside a function
        (
            {"minimm.paper.facts": "def f():\n    from minimm.core.networks import Params\n"},
            "minimm.paper.facts (paper) imports",
        ),
        # the same, under TYPE_CHECKING and as a relative import
        (
            {"minimm.config": "if TYPE_CHECKING:\n    from .core.motivations import MOTIVATIONS\n"},
            "minimm.config (config) imports minimm.core.motivations",
        ),
        # the core reading the configuration (it takes its own settings objects)
        (
            {"minimm.core.motivations": "from minimm.config import Config\n"},
            "minimm.core.motivations (core) imports minimm.config",
        ),
        # the error classes reading anything of the package, even the version
        ({"minimm.errors": "from minimm.config import Config\n"}, "minimm.errors (errors) imports minimm.config"),
        ({"minimm.errors": "from minimm import __version__\n"}, "minimm.errors (errors) imports minimm (version)"),
        # the kinds' table loading a kind's class
        ({"minimm.kinds": "from minimm.core.rnd import RandomNetworkDistillation\n"}, "minimm.kinds (kinds) imports"),
        # two modules of one layer importing each other
        ({"minimm.core.networks": "import minimm.core.update\n"}, "import circle: "),
        # torch in the analysis, directly and through the store
        ({"minimm.analysis.statistics": "import torch\n"}, "minimm.analysis.statistics (analysis) loads torch"),
        ({"minimm.analysis.scores": "from minimm.run.store import RunStore\n"}, "loads torch through minimm.run.store"),
    ],
)
def test_a_planted_import_breaks_the_rules(planted, says):
    sources = package_sources()
    for module, line in planted.items():
        sources[module] = sources[module] + "\n" + line
    found = violations(sources)
    assert any(says in v for v in found), found


def run_python(code: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_the_analysis_and_the_settings_load_without_torch():
    code = (
        "import sys, minimm.analysis, minimm.analysis.scores, minimm.analysis.claims, minimm.analysis.plots, "
        "minimm.analysis.statistics, minimm.config, minimm.errors, minimm.run.records\n"
        "assert 'torch' not in sys.modules, 'torch was loaded'"
    )
    done = run_python(code)
    assert done.returncode == 0, done.stderr


def test_minimm_table_and_plot_run_without_torch(tmp_path):
    records = {
        k: [1.0, 2.0, 3.0]
        for k in (
            "test_return",
            "test_length",
            "train_return",
            "train_length",
            "intrinsic_return",
            "updates",
            "wall_time",
        )
    }
    for seed in (0, 1):
        for agent in ("baseline", "gated"):
            config = {"env": "mountaincar", "agent": agent, "seed": seed, "episodes": 3}
            (tmp_path / f"mountaincar-{agent}-seed{seed}.json").write_text(
                json.dumps(
                    {"format": "minimm.run", "format_version": 1, "config": config, "records": records, "meta": {}}
                )
            )
    code = (
        f"import sys\nfrom minimm.cli import main\n"
        f"assert main(['table', {str(tmp_path)!r}]) == 0\n"
        f"assert main(['plot', {str(tmp_path)!r}]) == 0\n"
        f"assert 'torch' not in sys.modules, 'torch was loaded'"
    )
    done = run_python(code)
    assert done.returncode == 0, done.stderr + done.stdout
    assert "mountaincar" in done.stdout and (tmp_path / "curves.png").is_file()
