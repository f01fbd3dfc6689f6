"""Sizes are a signal, not a gate (STYLE.md): a report of the largest modules and functions.

A module is one concept, however many lines that takes; a long one is a place to look, never a
reason to split it. ``python tests/test_sizes.py`` prints the largest modules and the longest
functions of ``src/morphq``; the tests below only check that the measure itself is right.

A module's size is its number of physical lines (``wc -l``); a function's is the number of lines
of its body after the docstring, from the first statement to the last line (nested functions
and methods are counted on their own as well as in the function holding them)::

    python tests/test_sizes.py          # the 15 largest of each
    python tests/test_sizes.py --top 40 # more rows
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "morphq"


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from the first statement after the docstring to the function's last line."""
    body = node.body
    first = body[0]
    if (
        len(body) > 1
        and isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        first = body[1]
    end = node.end_lineno if node.end_lineno is not None else node.lineno
    return end - first.lineno + 1


def _functions(tree: ast.AST) -> list[tuple[str, int]]:
    """(qualified name, body lines) of every function and method in a module's tree."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                out.append((name, _body_lines(child)))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def measure(src: Path = SRC) -> tuple[dict[str, int], dict[str, int]]:
    """Lines of every module and body lines of every function under ``src``.

    Returns
    -------
    modules : dict
        ``"sub/module.py"`` -> physical lines.
    functions : dict
        ``"sub/module.py:Class.method"`` -> body lines after the docstring.
    """
    modules: dict[str, int] = {}
    functions: dict[str, int] = {}
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src).as_posix()
        text = path.read_text()
        modules[rel] = len(text.splitlines())
        for name, lines in _functions(ast.parse(text)):
            functions[f"{rel}:{name}"] = lines
    return modules, functions


def test_the_measure_skips_the_docstring() -> None:
    tree = ast.parse('def f():\n    """Doc.\n\n    More.\n    """\n    x = 1\n    return x\n')
    assert _functions(tree) == [("f", 2)]
    tree = ast.parse(
        "class C:\n    def m(self):\n        def g():\n            pass\n        g()\n"
    )
    assert _functions(tree) == [("C.m", 3), ("C.m.g", 1)]


def test_the_measure_counts_every_module() -> None:
    modules, functions = measure()
    assert "learn/driver.py" in modules and modules["learn/driver.py"] > 100
    assert "learn/driver.py:learn" in functions


def report(top: int = 15) -> str:
    """The ``top`` largest modules and longest functions, largest first, as text."""
    modules, functions = measure()
    lines: list[str] = []
    for title, table in (
        (f"modules (lines), {len(modules)} in all", modules),
        (f"functions (body lines after the docstring), {len(functions)} in all", functions),
    ):
        rows = sorted(table.items(), key=lambda kv: (-kv[1], kv[0]))[:top]
        lines.append(f"{title}:")
        lines += [f"  {n:5d}  {name}" for name, n in rows]
    return "\n".join(lines)


def test_report_lists_the_largest_first() -> None:
    text = report(3)
    counts = [int(line.split()[0]) for line in text.splitlines()[1:4]]
    assert counts == sorted(counts, reverse=True)


def main(argv: list[str]) -> None:
    """Print the report (``--top N`` rows of each)."""
    top = int(argv[argv.index("--top") + 1]) if "--top" in argv else 15
    print(report(top))


if __name__ == "__main__":
    main(sys.argv[1:])
