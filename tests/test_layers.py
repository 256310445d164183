"""The architecture, enforced on the source: imports point down the layers, and nothing
outside ``sysnav.agents`` reaches past the ``Agent`` protocol into an agent's parts."""

from __future__ import annotations

import ast
from pathlib import Path

import sysnav

ROOT = Path(sysnav.__file__).parent
# Bottom to top. A module may import its own package and any package of a lower layer;
# packages in one layer are peers that do not import each other.
LAYERS = [
    {"errors"},
    {"types", "grid", "embodiments", "vocabulary", "jsonio", "jpeg"},
    {"perception", "reasoning", "sim"},
    {"scene", "control"},
    {"planning"},
    {"agents", "viz"},
    {"eval"},
    {"ros2"},
    {"cli"},
]
LAYER = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}
PROTOCOL = {"name", "reset", "act", "artifacts", "retarget"}


def _package(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py")


def _imported_packages(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "sysnav" and len(parts) > 1:
                out.append((node.lineno, parts[1]))
    return out


def test_every_package_has_a_layer():
    pkgs = {_package(p) for p in ROOT.rglob("*.py")} - {"__init__", "__main__"}
    assert pkgs <= set(LAYER), sorted(pkgs - set(LAYER))


def test_imports_point_down_the_layers():
    offenders = []
    for path in sorted(ROOT.rglob("*.py")):
        pkg = _package(path)
        if pkg not in LAYER:
            continue
        for line, other in _imported_packages(path):
            if other != pkg and other in LAYER and LAYER[other] >= LAYER[pkg]:
                offenders.append(f"{path.relative_to(ROOT)}:{line} ({pkg}) imports {other}")
    assert offenders == []


def _reaches(path: Path) -> list[str]:
    """Attribute uses of an agent beyond the protocol: ``agent.x`` or ``<...>.agent.x``, and
    ``getattr``/``hasattr`` on an agent."""
    out = []
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            v = node.value
            is_agent = (isinstance(v, ast.Name) and v.id == "agent") or \
                (isinstance(v, ast.Attribute) and v.attr == "agent")
            if is_agent and node.attr not in PROTOCOL:
                out.append(f"{path.name}:{node.lineno} agent.{node.attr}")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                node.func.id in ("getattr", "hasattr") and node.args:
            a = node.args[0]
            if (isinstance(a, ast.Name) and a.id == "agent") or \
                    (isinstance(a, ast.Attribute) and a.attr == "agent"):
                out.append(f"{path.name}:{node.lineno} {node.func.id}(agent, ...)")
    return out


def test_nothing_outside_the_agents_package_reaches_into_an_agent():
    files = [p for p in ROOT.rglob("*.py") if _package(p) != "agents"]
    files += sorted((ROOT.parent / "scripts").glob("*.py"))
    offenders = [r for f in files for r in _reaches(f)]
    assert offenders == []


def test_the_reach_check_catches_a_reach(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(run):\n    g = run.agent.builder.graph\n"
                   "    return hasattr(agent, 'builder'), agent.act(None)\n")
    assert _reaches(bad) == ["bad.py:2 agent.builder", "bad.py:3 hasattr(agent, ...)"]
