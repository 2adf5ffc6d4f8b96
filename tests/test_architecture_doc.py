"""docs/architecture.md names files and functions; each must exist (the doc stays true)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
# `path/to/file.py` or `path/to/file.py:Name` or `path/to/file.py:Class.method`, in backticks.
REF = re.compile(r"`([\w./]+\.py)(?::([\w.]+))?`")


def defined(tree: ast.Module, dotted: str) -> bool:
    scope: list[ast.stmt] = tree.body
    for part in dotted.split("."):
        hit = next((n for n in scope if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                       ast.ClassDef)) and n.name == part), None)
        if hit is None:
            return False
        scope = hit.body
    return True


def references(text: str) -> list[tuple[str, str | None]]:
    return [(m.group(1), m.group(2)) for m in REF.finditer(text)]


def test_the_doc_names_many_places():
    refs = references(DOC.read_text())
    assert len(refs) >= 30 and sum(name is not None for _, name in refs) >= 20


def test_every_file_and_function_the_doc_names_exists():
    missing = []
    for path, name in references(DOC.read_text()):
        f = ROOT / path
        if not f.is_file():
            missing.append(path)
        elif name and not defined(ast.parse(f.read_text()), name):
            missing.append(f"{path}:{name}")
    assert not missing, f"docs/architecture.md names what does not exist: {missing}"


def test_the_checker_sees_a_missing_function():
    tree = ast.parse("class A:\n    def b(self): ...\n")
    assert defined(tree, "A.b") and not defined(tree, "A.c") and not defined(tree, "b")
    assert references("`peer/x.py:Y.z` and `a.py`") == [("peer/x.py", "Y.z"), ("a.py", None)]
