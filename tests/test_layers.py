"""The package's layers: every import points down, and none goes round in a circle.

``evogait.paper``, ``evogait.store``, ``evogait.fields`` and ``evogait.cpu`` are the bottom;
then ``sim`` (the body, terrains, rewards, the environment and its measures), ``gait`` (the
paper's reference generator and its optimisers), ``learn`` (SAC, fitness episodes, the reference
update, the trainer) and ``study`` (the grid, evaluation, statistics, claims, plots, pipeline,
report); ``__main__`` on top. Every import counts, deferred and ``TYPE_CHECKING`` ones included.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "evogait"
LAYERS = ("", "sim", "gait", "learn", "study", "__main__")
"""Bottom to top: ``""`` is the package's own modules (``paper``, ``store``, ``fields``,
``cpu``) and its root."""


def module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer(module: str) -> int:
    """The rank of a module of evogait in ``LAYERS``."""
    parts = module.split(".")
    if len(parts) == 1:
        return 0
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else 0


def imports(path: Path, package: Path = PACKAGE) -> set[str]:
    """The evogait modules ``path`` imports anywhere in it. ``from package import module``
    counts as importing the module; a name that a package's ``__init__`` re-exports counts as
    importing the package, which imports the modules of its ``lazy_exports``."""
    modules = {module_name(p, package) for p in package.rglob("*.py")}
    me = module_name(path, package)
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            is_package
            and isinstance(node, ast.Call)
            and getattr(node.func, "id", None) == "lazy_exports"
            and isinstance(node.args[1], ast.Dict)
        ):  # a subpackage's re-exports, imported from their modules when first asked for
            found |= {f"{me}.{key.value}" for key in node.args[1].keys if key is not None}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = me.split(".")[: len(me.split(".")) - node.level + (1 if is_package else 0)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            submodules = {f"{source}.{a.name}" for a in node.names} & modules
            found |= submodules
            if len(submodules) < len(node.names):  # a name defined in the module or package
                found.add(source)
    return {m for m in found if m in modules and m != me}


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    return {module_name(p, package): imports(p, package) for p in package.rglob("*.py")}


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    return sorted(
        f"{a} imports {b}" for a, targets in graph.items() for b in targets if layer(b) > layer(a)
    )


def cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of the graph (its modules in order), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                return path[path.index(n) :] + [n]
            if n not in state and (found := visit(n)):
                return found
        state[m] = 2
        path.pop()
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_every_import_points_down_a_layer():
    assert upward_imports(import_graph()) == []


def test_no_import_cycle():
    assert cycle(import_graph()) is None


def test_the_tree_shows_the_four_layers():
    for name in LAYERS[1:-1]:
        assert (PACKAGE / name / "__init__.py").exists(), name
    flat = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert flat == ["__init__.py", "__main__.py", "cpu.py", "fields.py", "paper.py", "store.py"]


@pytest.mark.parametrize(
    ("planted", "found"),
    [
        ("from evogait.study import plots\n", "evogait.sim.planted imports evogait.study.plots"),
        ("def f():\n    from evogait.learn.trainer import Trainer\n", "imports evogait.learn"),
        (
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..gait import cpg\n",
            "evogait.sim.planted imports evogait.gait.cpg",
        ),
    ],
)
def test_a_planted_upward_import_is_found(tmp_path, planted, found):
    """A copy of the package with one upward import planted in ``sim`` (top-level, deferred or
    for type checking only) fails the layer rule."""
    import shutil

    copy = tmp_path / "evogait"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "sim" / "planted.py").write_text(planted)
    assert any(found in line for line in upward_imports(import_graph(copy)))


def test_a_planted_cycle_is_found(tmp_path):
    import shutil

    copy = tmp_path / "evogait"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "sim" / "a.py").write_text("def f():\n    from evogait.sim import b\n")
    (copy / "sim" / "b.py").write_text("from . import a\n")
    assert cycle(import_graph(copy)) in (
        ["evogait.sim.a", "evogait.sim.b", "evogait.sim.a"],
        ["evogait.sim.b", "evogait.sim.a", "evogait.sim.b"],
    )


def test_a_layers_names_are_found_in_its_modules_when_asked_for():
    import evogait.sim
    from evogait.sim import QuadrupedEnv
    from evogait.sim.env import QuadrupedEnv as home

    assert QuadrupedEnv is home and "QuadrupedEnv" in evogait.sim.__all__
    with pytest.raises(AttributeError, match="'evogait.sim' has no attribute 'Nothing'"):
        evogait.sim.Nothing  # noqa: B018


def test_the_reference_gait_is_imported_without_simulator_or_learner():
    """Importing the CPG, RBFN and reference generator loads neither PyBullet nor torch."""
    import subprocess
    import sys

    script = (
        "import sys; import evogait.gait.reference, evogait.gait.rbfn, evogait.gait.cpg; "
        "print(sorted(m for m in ('pybullet', 'torch') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
