"""A module that defines the same top-level function twice silently keeps the later one: on
2026-12-22 a second ``_channel_case`` in test_core_physics.py replaced the Poiseuille tests'
builder and three tests failed only in CI. This check finds such shadowing before a run."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _redefined(path):
    seen, twice = set(), []
    for node in ast.parse(path.read_text(), filename=str(path)).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            if node.name in seen:
                twice.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
            seen.add(node.name)
    return twice


def test_no_module_defines_a_top_level_name_twice():
    files = sorted((ROOT / "src").rglob("*.py")) + sorted((ROOT / "tests").rglob("*.py")) \
        + sorted((ROOT / "benchmarks").rglob("*.py")) + sorted((ROOT / "validation").rglob("*.py"))
    assert files
    twice = [hit for f in files for hit in _redefined(f)]
    assert not twice, "redefined at top level: " + ", ".join(twice)
