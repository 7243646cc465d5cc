"""The package's layers and import rules (docs/architecture.md), checked on the sources.

Layers, bottom to top: the base modules (``errors``, ``validation``), ``geometry``, then ``io`` and
``geodesics`` (beside each other, each on ``geometry``), ``wrinkle``, ``pattern``, ``apps``; ``bench``
may use any of them. A module imports only its own layer and the layers below it; no private name
(``_x``) is imported from another module; a name is imported from the module that defines it
(no re-exports: one home per name); package imports sit at the top of a module, except in
``apps``/``bench`` (a command loads only what it runs) and of the modules kept lazy on purpose
(the numba kernels, and ``.3dm`` support with rhino3dm).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "wrinkle_cq"

BASE = {"errors", "validation"}
ALLOWED = {  # layer -> the layers it may import (besides the base modules)
    "geometry": {"geometry"},
    "io": {"geometry", "io"},
    "geodesics": {"geometry", "geodesics"},
    "wrinkle": {"geometry", "io", "geodesics", "wrinkle"},
    "pattern": {"geometry", "io", "geodesics", "wrinkle", "pattern"},
    "apps": {"geometry", "io", "geodesics", "wrinkle", "pattern", "apps"},
    "bench": {"geometry", "io", "geodesics", "wrinkle", "pattern", "apps", "bench"},
}
LAZY = {"geometry.nurbs_kernels", "geodesics.kernels", "geodesics.compiled", "io.rhino", "io.opennurbs"}


def _modules():
    for f in sorted(PKG.rglob("*.py")):
        parts = list(f.relative_to(PKG).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        yield f, ".".join(parts[:-1] if is_pkg else parts), is_pkg


def _target(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    """The imported module, relative to wrinkle_cq ('' for the package itself)."""
    if node.level == 0:
        return "" if node.module == "wrinkle_cq" else node.module[len("wrinkle_cq."):]
    base = mod.split(".") if mod else []
    if not is_pkg:
        base = base[:-1]
    if node.level > 1:
        base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports():
    """(file, module, target, names, inside a function) for every package import."""
    out = []
    for f, mod, is_pkg in _modules():
        tree = ast.parse(f.read_text())
        inner = {id(n) for fn in ast.walk(tree) if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
                 for n in ast.walk(fn)}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0] == "wrinkle_cq"):
                out.append((f, mod, _target(mod, is_pkg, node), [a.name for a in node.names], id(node) in inner,
                            node.lineno))
    return out


MODULE_FILES = {mod: f for f, mod, _ in _modules()}


def _layer(mod: str) -> str:
    return mod.split(".")[0]


def _where(f, line):
    return f"{f.relative_to(PKG.parent)}:{line}"


def _submodule(target: str, name: str) -> str | None:
    full = f"{target}.{name}" if target else name
    return full if full in MODULE_FILES else None


@pytest.mark.quick
def test_layers_import_only_below():
    bad = []
    for f, mod, target, names, _, line in _imports():
        if _layer(mod) in ("__init__", "__main__") or mod in ("", "__main__"):
            continue  # the package's lazy public names and `python -m wrinkle_cq`
        for name in names:
            used = _submodule(target, name) or target
            layer = _layer(used)
            if used in BASE or (used == "" and name in ("__version__",)):
                continue
            if mod in BASE:
                if used not in BASE:
                    bad.append(f"{_where(f, line)}: the base module {mod} imports {used}")
                continue
            if used == "" and _layer(mod) in ("apps", "bench"):
                continue  # the public API (import wrinkle_cq as wq)
            if layer not in ALLOWED[_layer(mod)]:
                bad.append(f"{_where(f, line)}: {mod} ({_layer(mod)}) imports {used} ({layer})")
    assert not bad, "\n".join(bad)


@pytest.mark.quick
def test_no_private_name_crosses_modules():
    bad = [f"{_where(f, line)}: {mod} imports {n} from {target}"
           for f, mod, target, names, _, line in _imports() for n in names
           if n.startswith("_") and not n.startswith("__") and target != mod]
    assert not bad, "\n".join(bad)


def _defined(mod: str) -> set[str]:
    tree = ast.parse(MODULE_FILES[mod].read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, (ast.If, ast.Try)):  # definitions under a guard
            for sub in ast.walk(node):
                if isinstance(sub, (ast.FunctionDef, ast.ClassDef)):
                    names.add(sub.name)
                elif isinstance(sub, ast.Assign):
                    names |= {t.id for t in sub.targets if isinstance(t, ast.Name)}
    return names


def test_each_name_imported_from_its_home():
    bad = []
    for f, mod, target, names, _, line in _imports():
        if target == "" or target not in MODULE_FILES or MODULE_FILES[target].name == "__init__.py":
            continue
        home = _defined(target)
        bad += [f"{_where(f, line)}: {n} is imported from {target}, which does not define it"
                for n in names if n not in home and not _submodule(target, n)]
    assert not bad, "\n".join(bad)


def test_package_imports_at_the_top():
    bad = []
    for f, mod, target, names, inside, line in _imports():
        if not inside or _layer(mod) in ("apps", "bench"):
            continue
        used = {_submodule(target, n) or target for n in names}
        if used <= LAZY:
            continue
        bad.append(f"{_where(f, line)}: {mod} imports {', '.join(sorted(used))} inside a function")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_every_layer_is_a_package(layer):
    assert (PKG / layer / "__init__.py").is_file()
