"""The layers of DESIGN.md: the pieces other TorchRL projects import pull in neither Hydra nor
matplotlib, and the env knows nothing of the learning code. Above them the house reads
upwards only: metrics -> analysis (files in, figures out) -> evaluation -> training -> cli."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow
@pytest.mark.parametrize(
    ("package", "absent"),
    [
        ("uav_marl.envs", ("hydra", "omegaconf", "matplotlib", "uav_marl.modules")),
        ("uav_marl.modules", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.objectives", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.algorithms", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.metrics", ("hydra", "matplotlib", "uav_marl.evaluation", "uav_marl.training")),
        ("uav_marl.analysis.report", ("uav_marl.evaluation", "uav_marl.training", "uav_marl.cli")),
        ("uav_marl.evaluation", ("uav_marl.training", "uav_marl.cli")),
        ("uav_marl.training", ("uav_marl.cli",)),
    ],
)
def test_importing_a_piece_pulls_in_nothing_it_should_not(package, absent):
    code = (
        f"import sys, {package}; "
        f"found = [m for m in {absent!r} if m in sys.modules]; "
        "assert not found, found"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("module", ["builders.py", "training/checkpoint.py", "training/loop.py"])
def test_the_plumbing_names_no_algorithm(module):
    """Building the env, the loop and the checkpoint treat every algorithm alike: what MAT
    needs of the env (its decoding order) it declares itself (``env_transforms``), and the
    checkpoint saves any transform's generator through ``CarriesGenerator``."""
    source = (Path(__file__).parents[1] / "uav_marl" / module).read_text()
    for name in ("uav_marl.algorithms.mat", "RandomAgentOrder", "ORDER_KEY", "MATConfig"):
        assert name not in source, f"{module} names {name}"


def _package_imports() -> dict[str, set[str]]:
    """Every ``uav_marl`` module and the ``uav_marl`` modules it imports, at the top or inside a
    function (a deferred import is still an edge of the house: it only hides a circle)."""
    import ast

    root = Path(__file__).parents[1] / "uav_marl"
    names = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        names[name] = path
    graph = {}
    for name, path in names.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                # ``from pkg import mod`` names the module ``pkg.mod`` where it is one.
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in names else base
                           for a in node.names]  # fmt: skip
            else:
                continue
            edges |= {t for t in targets if t in names and t != name}
        graph[name] = edges
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (its modules in order, the first repeated), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_package_has_no_import_cycle():
    """No module of ``uav_marl`` imports, through any chain, a module that imports it back
    (the sweep summary and its heatmap once did: ``sweep_heatmap`` took its job helpers from
    ``sweep_summary``, which called ``write_heatmap`` back)."""
    graph = _package_imports()
    assert "uav_marl.analysis.sweep_jobs" in graph["uav_marl.analysis.sweep_heatmap"]
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_circle():
    """The finder itself: a circle of three is found, a chain is not."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
