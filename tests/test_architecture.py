"""The package's layers and import rules (docs/architecture.md), checked on the sources.

Layers, bottom to top: the base modules (``errors``, ``validation``), ``geometry``, then ``io`` and
``geodesics`` (beside each other, each on ``geometry``), ``wrinkle``, ``pattern``, ``apps``; ``bench``
may use any of them. A module imports only its own layer and the layers below it; no private name
(``_x``) is imported from another module; a name is imported from the module that defines it
(no re-exports: one home per name); package imports sit at the top of a module, except in
``apps``/``bench`` (a command loads only what it runs) and of the modules kept lazy on purpose
(the numba kernels, and ``.3dm`` support with rhino3dm). No import circles between modules
(imports inside functions count too); a module over 500 lines says why in its docstring, a
function over 80 lines is a documented exception (the lists below name those of other work in
progress, each with its issue).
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
        return "" if node.module == "wrinkle_cq" else node.module[len("wrinkle_cq.") :]
    base = mod.split(".") if mod else []
    if not is_pkg:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports():
    """(file, module, target, names, inside a function) for every package import."""
    out = []
    for f, mod, is_pkg in _modules():
        tree = ast.parse(f.read_text())
        inner = {
            id(n)
            for fn in ast.walk(tree)
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in ast.walk(fn)
        }
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0] == "wrinkle_cq"):
                out.append(
                    (f, mod, _target(mod, is_pkg, node), [a.name for a in node.names], id(node) in inner, node.lineno)
                )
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
    bad = [
        f"{_where(f, line)}: {mod} imports {n} from {target}"
        for f, mod, target, names, _, line in _imports()
        for n in names
        if n.startswith("_") and not n.startswith("__") and target != mod
    ]
    assert not bad, "\n".join(bad)


def _assigned(targets) -> set[str]:
    """The names bound by assignment targets (``a = ...``, ``a, b = ...``)."""
    out = set()
    for t in targets:
        if isinstance(t, ast.Name):
            out.add(t.id)
        elif isinstance(t, (ast.Tuple, ast.List)):
            out |= _assigned(t.elts)
    return out


def _defined(mod: str) -> set[str]:
    tree = ast.parse(MODULE_FILES[mod].read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= _assigned(node.targets)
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
    for f, mod, target, names, _, line in _imports():  # noqa: B007
        if target == "" or target not in MODULE_FILES or MODULE_FILES[target].name == "__init__.py":
            continue
        home = _defined(target)
        bad += [
            f"{_where(f, line)}: {n} is imported from {target}, which does not define it"
            for n in names
            if n not in home and not _submodule(target, n)
        ]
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


# ------------------------------------------------------------------------ no import circles
#
# The graph: an edge from a module to every package module it imports, at the top or inside a
# function alike (a lazy import defers the loading, not the dependency: the two modules still
# cannot be read, tested or moved apart). `from . import x` is an edge to the submodule x; an
# import of a package is an edge to its `__init__`. A circle is a strongly connected set of two
# or more modules. Known circles outside the work of issue 27's geodesics/bench part are listed
# with the issue that removes them; the test passes while every circle found lies inside one of
# them (so the list may only shrink: delete an entry once its circle is gone).

KNOWN_CIRCLES: dict = {  # modules -> the issue that removes the circle (none left)
}


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for _, mod, target, names, _, _ in _imports():
        for name in names:
            used = _submodule(target, name) or target
            if used != mod:
                graph.setdefault(mod, set()).add(used)
    return graph


def _circles(graph: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected sets of two or more modules (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(comp)
    return out


def test_circle_finder_finds_circles():
    """The finder itself, on a made-up graph: a -> b -> c -> a is one circle, d -> a none."""
    found = _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}})
    assert found == [{"a", "b", "c"}]


def test_no_import_circles():
    bad = [", ".join(sorted(c)) for c in _circles(_graph()) if not any(c <= known for known in KNOWN_CIRCLES)]
    assert not bad, "import circles between modules:\n" + "\n".join(bad)


# ------------------------------------------------------------------------ sizes
#
# A module over MODULE_LINES lines states why in its docstring, in a paragraph starting with
# "Size:"; a function (or method) over FUNCTION_LINES lines is a documented exception: a numba
# kernel whose docstring says why, with "Size:", or an entry below (a unit not yet split, with
# the issue that splits it; the lists only shrink: empty since issue 27 split the last ones).

MODULE_LINES, FUNCTION_LINES = 500, 80
LONG_MODULES: dict[str, str] = {}  # module -> why it is listed here and not split or explained yet
LONG_FUNCTIONS: dict[str, str] = {}  # module:qualified name -> why


def _states_size(doc: str | None) -> bool:
    return bool(doc) and any(p.strip().startswith("Size:") for p in doc.split("\n\n"))


def _functions(tree, prefix=""):
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield prefix + node.name, node
            yield from _functions(node, prefix + node.name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")


def test_long_modules_say_why():
    bad = []
    for mod, f in MODULE_FILES.items():
        text = f.read_text()
        n = text.count("\n")
        if n > MODULE_LINES and mod not in LONG_MODULES and not _states_size(ast.get_docstring(ast.parse(text))):
            bad.append(
                f"{f.relative_to(PKG.parent)}: {n} lines, and its docstring does not say why (a 'Size:' paragraph)"
            )
    assert not bad, "\n".join(bad)


def test_long_functions_are_documented_exceptions():
    bad = []
    for mod, f in MODULE_FILES.items():
        for name, node in _functions(ast.parse(f.read_text())):
            n = node.end_lineno - node.lineno + 1
            if (
                n > FUNCTION_LINES
                and f"{mod}:{name}" not in LONG_FUNCTIONS
                and not _states_size(ast.get_docstring(node))
            ):
                bad.append(
                    f"{_where(f, node.lineno)}: {name} is {n} lines (at most {FUNCTION_LINES}, or a documented "
                    "exception)"
                )
    assert not bad, "\n".join(bad)


def test_size_exceptions_name_real_units():
    """Every listed exception names a module / function that exists (a renamed one drops out)."""
    missing = [m for m in LONG_MODULES if m not in MODULE_FILES]
    for key in LONG_FUNCTIONS:
        mod, name = key.split(":")
        if mod not in MODULE_FILES or name not in dict(_functions(ast.parse(MODULE_FILES[mod].read_text()))):
            missing.append(key)
    assert not missing, missing


def test_every_declared_benchmark_loads():
    """The declared registry (bench/__init__.py) names a function of a bench module for every
    benchmark, and every bench module is declared (none is left out of ``python -m wrinkle_cq.bench``)."""
    from wrinkle_cq.bench import BENCHMARKS
    from wrinkle_cq.bench.runner import load

    assert all(callable(load(name)) for name in BENCHMARKS)
    declared = {spec.split(":")[0] for spec in BENCHMARKS.values()}
    assert declared == {f.stem for f in (PKG / "bench").glob("*_bench.py")}


def test_ruff_lint_and_format_are_clean():
    """``ruff check`` and ``ruff format --check`` (the configuration in pyproject.toml, the
    version the test extra pins) find nothing in the repository."""
    import shutil
    import subprocess
    import sys

    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    root = PKG.parent
    for args in (["check", "."], ["format", "--check", "."]):
        r = subprocess.run([ruff, *args], cwd=root, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr


# ------------------------------------------------------------------------ type hints


def _public_functions(namespace, names):
    """``(name, function)`` of the public API: the functions among ``names`` and the public
    methods (defined in the class itself, no leading ``_``) of the classes among them."""
    import inspect

    for n in names:
        o = getattr(namespace, n)
        if inspect.isfunction(o):
            yield n, o
        elif inspect.isclass(o):
            for k, v in vars(o).items():
                if inspect.isfunction(v) and not k.startswith("_"):
                    yield f"{n}.{k}", v


def _unannotated(namespace, names):
    """Names of the public functions lacking an annotation on a parameter (but ``self``/``cls``,
    ``*args`` and ``**kwargs``) or on the return."""
    import inspect

    out = []
    for name, f in _public_functions(namespace, names):
        sig = inspect.signature(f)
        params = [
            p
            for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        ]
        if any(p.annotation is inspect.Parameter.empty for p in params) or sig.return_annotation is sig.empty:
            out.append(name)
    return out


@pytest.mark.quick
def test_annotation_finder_finds_missing_hints():
    """The finder itself, on a made-up namespace: a bare parameter, a missing return and an
    unannotated public method are found; self, ``*args``, ``**kwargs`` and private methods are not required."""
    import types

    def full(a: int, *args, b: str = "x", **kw) -> None: ...

    def bare(a, b: int) -> int: ...

    def no_return(a: int): ...

    class K:
        def good(self, x: float) -> float: ...

        def bad(self, x) -> float: ...

        def _private(self, x): ...

    ns = types.SimpleNamespace(full=full, bare=bare, no_return=no_return, K=K, N=3)
    assert _unannotated(ns, ["full", "bare", "no_return", "K", "N"]) == ["bare", "no_return", "K.bad"]


@pytest.mark.quick
def test_public_api_is_fully_annotated():
    """Every function and public method that ``wrinkle_cq.__all__`` exports has a full annotation
    (issue 27), and every annotation names something its module defines or imports (at the top
    or under ``TYPE_CHECKING``; annotations are never evaluated at import)."""
    import inspect
    import sys

    import wrinkle_cq

    missing = _unannotated(wrinkle_cq, wrinkle_cq.__all__)
    assert not missing, "public API without full type hints:\n" + "\n".join(missing)
    spaces: dict = {}
    unresolved = []
    for name, f in _public_functions(wrinkle_cq, wrinkle_cq.__all__):
        if f.__module__ not in spaces:
            mod = sys.modules[f.__module__]
            ns = dict(vars(mod))
            for node in ast.parse(inspect.getsource(mod)).body:
                if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                    exec(compile(ast.Module(node.body, []), mod.__file__, "exec"), ns)
            spaces[f.__module__] = ns
        for k, a in f.__annotations__.items():
            try:
                eval(a, spaces[f.__module__]) if isinstance(a, str) else a
            except Exception as e:  # any failure to evaluate is the finding
                unresolved.append(f"{name} {k}: {a!r} ({e})")
    assert not unresolved, "annotations that do not resolve:\n" + "\n".join(unresolved)
