"""The hand-written stub ``quadctl/_core.pyi`` describes exactly what the extension exports."""

from __future__ import annotations

import ast
from pathlib import Path

import quadctl
from quadctl import _core

STUB = Path(quadctl.__file__).with_name("_core.pyi")


def _stub_names() -> set[str]:
    tree = ast.parse(STUB.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def test_stub_matches_the_extension():
    exported = {n for n in dir(_core) if not n.startswith("__") or n == "__version__"}
    stubbed = {n for n in _stub_names() if not n.startswith("_") or n in ("_debug_panic", "__version__")}
    assert stubbed == exported


def test_package_is_typed():
    assert Path(quadctl.__file__).with_name("py.typed").exists()
