"""The honesty rule, enforced on the import graph: agent code never reaches the world's truth.

Agent packages (perception, scene, reasoning, planning, control) may not import the simulator
or the evaluation harness, directly or through each other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import sysnav

AGENT = ("perception", "scene", "reasoning", "planning", "control", "agents")
TRUTH = ("sysnav.sim", "sysnav.eval")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_agent_packages_do_not_import_truth():
    root = Path(sysnav.__file__).parent
    files = [p for pkg in AGENT for p in (root / pkg).rglob("*.py") if (root / pkg).exists()]
    assert len(files) >= 15
    offenders = {}
    for f in files:
        bad = sorted(m for m in _imports(f) if m.startswith(TRUTH))
        if bad:
            offenders[str(f.relative_to(root))] = bad
    assert offenders == {}


def test_agent_code_reaches_only_agent_and_shared_modules():
    """Transitively safe: anything an agent module imports from sysnav is itself agent code or
    one of the shared data modules, none of which import truth."""
    root = Path(sysnav.__file__).parent
    shared = {"sysnav", "sysnav.types", "sysnav.grid", "sysnav.errors", "sysnav.embodiments",
              "sysnav.jsonio", "sysnav.vocabulary", "sysnav.jpeg"}
    allowed = tuple(f"sysnav.{p}" for p in AGENT)
    for pkg in AGENT:
        for f in (root / pkg).rglob("*.py"):
            for m in _imports(f):
                if m.startswith("sysnav"):
                    assert m in shared or m.startswith(allowed), f"{f.name} imports {m}"
    for mod in shared - {"sysnav"}:
        path = root / (mod.split(".", 1)[1] + ".py")
        assert not any(m.startswith(TRUTH) for m in _imports(path)), mod


def test_the_simulator_reads_words_through_the_shared_vocabulary_not_the_agent():
    """The simulator sits beside the agent, not above it: the words both use (categories,
    synonyms, confusable pairs) come from ``sysnav.vocabulary``, which imports nothing of
    sysnav, so neither side can reach into the other through them."""
    root = Path(sysnav.__file__).parent
    agent = tuple(f"sysnav.{p}" for p in AGENT)
    offenders = {str(f.relative_to(root)): sorted(m for m in _imports(f) if m.startswith(agent))
                 for f in (root / "sim").rglob("*.py")}
    assert {k: v for k, v in offenders.items() if v} == {}
    assert not any(m.startswith("sysnav") for m in _imports(root / "vocabulary.py"))
