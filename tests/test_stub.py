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


def test_stub_names_every_controller_of_the_core():
    """``_ControllerName`` lists exactly the names the core accepts, in its order."""
    tree = ast.parse(STUB.read_text())
    (alias,) = [
        node.value
        for node in tree.body
        if isinstance(node, ast.Assign)
        and [t.id for t in node.targets if isinstance(t, ast.Name)] == ["_ControllerName"]
    ]
    assert isinstance(alias, ast.Subscript) and ast.unparse(alias.value) == "Literal"
    names = [elt.value for elt in alias.slice.elts]
    assert names == _core.controller_names() == list(quadctl.CONTROLLERS)
    assert "se3" in names


def test_package_is_typed():
    assert Path(quadctl.__file__).with_name("py.typed").exists()
