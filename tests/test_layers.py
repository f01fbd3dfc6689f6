"""The layers of the package import one way only (docs/architecture.md).

Every ``import`` of a ``morphq`` module anywhere in ``src/morphq`` (at module level, inside
functions, under ``TYPE_CHECKING``) is an arrow from the importing layer to the imported one;
each layer may import only the layers below it:

    _validate, _version, _lapack, _output  <-  aero, grid  <-  learn  <-  airfoil  <-  experiment
        <-  integrations, plotting  <-  commands, cli

``learn`` never imports ``aero``, ``airfoil`` or ``experiment``; ``aero`` and ``grid`` import
nothing of morphq but ``_validate`` (and ``_lapack``, numba's BLAS without ``scipy.linalg``;
``_output``, the one output writer, above ``_validate`` only).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "morphq"

BASE = {"_validate", "_version", "_lapack", "_output"}
ALLOWED: dict[str, set[str]] = {
    "_validate": set(),
    "_output": {"_validate"},
    "_version": set(),
    "_lapack": set(),
    "aero": BASE | {"aero"},
    "grid": BASE | {"grid"},
    "learn": BASE | {"grid", "learn"},
    "airfoil": BASE | {"aero", "grid", "learn", "airfoil"},
    "experiment": BASE | {"aero", "grid", "learn", "airfoil", "experiment"},
    "integrations": BASE | {"aero", "grid", "learn", "airfoil", "experiment", "integrations"},
    "plotting": BASE | {"aero", "grid", "learn", "airfoil", "experiment", "plotting"},
}
#: the top: the package's lazy __init__, the command line; they may import anything
TOP = {"__init__", "__main__", "cli", "commands", "configs"}


def _layer(parts: tuple[str, ...]) -> str:
    """Layer of the module ``morphq.<parts>`` (``parts`` empty: the package itself)."""
    if not parts:
        return "__init__"
    return parts[0]


def _module_parts(path: Path) -> tuple[str, ...]:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts
    return parts[:-1] if parts[-1] == "__init__" and len(parts) > 1 else parts


def _imports(path: Path) -> list[tuple[int, tuple[str, ...]]]:
    """(line, imported morphq module parts) of every import in the file."""
    package = _module_parts(path)
    if path.name != "__init__.py":
        package = package[:-1]
    return _imports_of(path.read_text(), package)


def _imports_of(source: str, package: tuple[str, ...]) -> list[tuple[int, tuple[str, ...]]]:
    """(line, imported morphq module parts) of every import in a module of ``package``."""
    tree = ast.parse(source)
    out: list[tuple[int, tuple[str, ...]]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "morphq" or alias.name.startswith("morphq."):
                    out.append((node.lineno, tuple(alias.name.split(".")[1:])))
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the package
                base = package[: len(package) - (node.level - 1)]
                mod = (*base, *(node.module.split(".") if node.module else ()))
            elif node.module and (node.module == "morphq" or node.module.startswith("morphq.")):
                mod = tuple(node.module.split(".")[1:])
            else:
                continue
            if mod:
                out.append((node.lineno, mod))
            else:  # from morphq import x: x may be a subpackage
                out.extend((node.lineno, (alias.name,)) for alias in node.names)
    return out


def _violations() -> list[str]:
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        parts = _module_parts(path)
        layer = _layer(parts) if parts != ("__init__",) else "__init__"
        if layer in TOP:
            continue
        allowed = ALLOWED[layer]
        for line, target in _imports(path):
            to = _layer(target) if target else "__init__"
            if to == "__version__":
                to = "__init__"
            if to not in allowed:
                rel = path.relative_to(SRC.parent)
                bad.append(f"{rel}:{line}: {layer} imports {'.'.join(('morphq', *target))}")
    return bad


def test_every_layer_imports_only_the_layers_below_it() -> None:
    bad = _violations()
    assert not bad, "imports against the layer rule:\n" + "\n".join(bad)


def test_every_module_belongs_to_a_layer() -> None:
    layers = {_layer(_module_parts(p)) for p in SRC.rglob("*.py")}
    assert layers <= set(ALLOWED) | TOP, layers - set(ALLOWED) - TOP


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from morphq.aero import make_model", ("aero",)),
        (
            "def f():\n    from morphq.experiment.config import load_config",
            ("experiment", "config"),
        ),
        ("if TYPE_CHECKING:\n    import morphq.airfoil.problem", ("airfoil", "problem")),
        ("from morphq import __version__", ("__version__",)),
        ("from ..aero import model", ("aero",)),
        ("from . import records", ("learn",)),
    ],
)
def test_the_parser_sees_every_kind_of_import(source: str, expected: tuple[str, ...]) -> None:
    found = [mod for _, mod in _imports_of(source, ("learn",))]
    assert found == [expected]


def test_a_wrong_arrow_is_caught() -> None:
    assert "learn" not in ALLOWED["aero"] and "experiment" not in ALLOWED["learn"]
    assert {"aero", "airfoil", "experiment"}.isdisjoint(ALLOWED["learn"])


# ----------------------------------------------------------------------------- import circles


def _module_graph() -> dict[str, set[str]]:
    """Module -> the modules it imports, anywhere in it (package ``__init__``s left out).

    ``from morphq.a import b`` points at ``a.b`` when that is a module, else at ``a``.
    """
    modules = {".".join(_module_parts(p)): p for p in SRC.rglob("*.py") if p.name != "__init__.py"}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = _module_parts(path)[:-1]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name.removeprefix("morphq.") for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = ".".join(package[: len(package) - (node.level - 1)])
                    mod = ".".join(x for x in (base, node.module or "") if x)
                elif node.module and node.module.startswith("morphq."):
                    mod = node.module.removeprefix("morphq.")
                else:
                    continue
                targets = [
                    f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names
                ]
            edges.update(t for t in targets if t in modules and t != name)
        graph[name] = edges
    return graph


def _circles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_itself_through_others() -> None:
    """No import circle, counting imports inside functions and under ``TYPE_CHECKING``."""
    circles = [sorted(c) for c in _circles(_module_graph())]
    assert not circles, f"import circles: {circles}"


def test_a_circle_is_caught() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _circles(graph) == [frozenset({"a", "b", "c"})]
    assert _circles({"a": {"b"}, "b": set()}) == []
    assert "learn.records" in _module_graph()["learn.controller"]


# ----------------------------------------------------------------------------- re-exports

#: The one module that lists another module's names in ``__all__``: ``integrations/gym.py``
#: is the Gymnasium face (importing it registers the ids; its names are the public API of the
#: gym_* family).
KNOWN_REEXPORTS = {"integrations.gym"}


def _reexports(source: str) -> list[str]:
    """Names of a module's ``__all__`` that an import of a morphq module binds."""
    tree = ast.parse(source)
    listed: list[str] = []
    for node in tree.body:
        if (
            isinstance(node, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)
            and isinstance(node.value, ast.List | ast.Tuple)
        ):
            listed = [str(e.value) for e in node.value.elts if isinstance(e, ast.Constant)]
    imported = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        and (node.level or (node.module or "").startswith("morphq"))
        for alias in node.names
    }
    return [name for name in listed if name in imported]


def test_a_name_is_exported_by_the_module_that_defines_it() -> None:
    """Outside the package ``__init__``s, ``__all__`` lists only names the module defines:
    callers import a name from its own module, not through another."""
    found = {}
    for path in sorted(SRC.rglob("*.py")):
        name = ".".join(_module_parts(path))
        if path.name != "__init__.py" and name not in KNOWN_REEXPORTS:
            names = _reexports(path.read_text())
            if names:
                found[name] = names
    assert not found, f"re-exported names: {found}"


def test_a_reexport_is_caught() -> None:
    source = 'from morphq.grid.box import check_box\n__all__ = ["check_box", "f"]\ndef f(): ...\n'
    assert _reexports(source) == ["check_box"]


def _defined_at_top(path: Path) -> set[str]:
    """Names a package ``__init__`` binds itself at its top level (not those it forwards)."""
    names: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return names


def test_the_library_imports_names_from_their_modules_not_through_a_package() -> None:
    """The package ``__init__``s load their public names lazily for users (``morphq.aero.
    make_model``); the library itself imports each name from its defining module, so that no
    call inside morphq goes through those forwarders."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "__init__.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith("morphq"):
                continue
            package = SRC.parent.joinpath(*(node.module or "").split("."))
            if not (package / "__init__.py").is_file():
                continue
            own = _defined_at_top(package / "__init__.py")
            for alias in node.names:
                if alias.name in own:
                    continue
                is_module = (package / f"{alias.name}.py").is_file() or (
                    package / alias.name / "__init__.py"
                ).is_file()
                if not is_module:
                    found.append(
                        f"{path.relative_to(SRC)}:{node.lineno} {node.module}.{alias.name}"
                    )
    assert not found, found
